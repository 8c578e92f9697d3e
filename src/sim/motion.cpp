#include "sim/motion.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace serdp::sim {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Minimum-jerk profile: zero velocity and acceleration at both ends.
double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10 - 15 * s + 6 * s * s);
}
}  // namespace

void GantryOptions::Validate() const {
  SERDP_CHECK_ARG(arm_radius > 0 && arm_radius < 10, "gantry arm_radius must be in (0, 10) m, got ", arm_radius);
  SERDP_CHECK_ARG(duration > 0, "gantry duration must be > 0 s, got ", duration);
  SERDP_CHECK_ARG(head_pitch_deg > -89 && head_pitch_deg < 89, "gantry head_pitch_deg must be in (-89, 89), got ",
                  head_pitch_deg);
  SERDP_CHECK_ARG(slide_direction.norm() > 1e-9, "gantry slide_direction must be non-zero");
  SERDP_CHECK_ARG(wobble_deg >= 0 && wobble_deg < 10 && wobble_m >= 0 && wobble_m < 0.1,
                  "gantry wobble must be small (deg < 10, m < 0.1)");
}

GantryOptions OrbitGantry(double duration_s, double sweep_deg, GantryOptions base) {
  SERDP_CHECK_ARG(duration_s > 0, "gantry orbit duration must be > 0 s, got ", duration_s);
  base.duration = duration_s;
  const double sweep = sweep_deg > 0 ? sweep_deg : std::min(kMaxArmSweepDeg, kMaxArmRateDegPerS * duration_s);
  base.arm_yaw_end_deg = base.arm_yaw_start_deg + sweep;
  base.head_yaw_sweep_deg *= std::min(1.0, duration_s / kHeadSweepReferenceS);
  return base;
}

GantryOptions StaticGantry(double duration_s, GantryOptions base) {
  SERDP_CHECK_ARG(duration_s > 0, "gantry duration must be > 0 s, got ", duration_s);
  base.duration = duration_s;
  base.arm_yaw_end_deg = base.arm_yaw_start_deg;
  base.head_yaw_sweep_deg = 0;
  return base;
}

Eigen::Matrix3d LookRotation(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

GantryMotion::GantryMotion(const GantryOptions& options) : options_(options) { options_.Validate(); }

Eigen::Isometry3d GantryMotion::WorldFromHead(double t) const {
  const GantryOptions& o = options_;
  const double s = MinJerk(t / o.duration);
  const double arm = (o.arm_yaw_start_deg + s * (o.arm_yaw_end_deg - o.arm_yaw_start_deg)) * kDeg;
  const double slide = o.slide_start + s * (o.slide_end - o.slide_start);
  const Eigen::Vector2d pivot = o.pivot + slide * o.slide_direction.normalized();
  const Eigen::Vector2d radial(std::cos(arm), std::sin(arm));
  const Eigen::Vector2d cam_xy = pivot + o.arm_radius * radial;
  // Head yaw relative to the arm (0 = facing the pivot), with a slow sweep.
  const double yaw = (o.head_yaw_deg + o.head_yaw_sweep_deg * std::sin(2 * 3.14159265358979323846 * s)) * kDeg;
  const Eigen::Vector2d inward = -radial;
  const Eigen::Vector2d h(std::cos(yaw) * inward.x() - std::sin(yaw) * inward.y(),
                          std::sin(yaw) * inward.x() + std::cos(yaw) * inward.y());
  const double pitch = o.head_pitch_deg * kDeg;
  const Eigen::Vector3d fwd(h.x() * std::cos(pitch), h.y() * std::cos(pitch), -std::sin(pitch));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = LookRotation(fwd);
  pose.translation() = Eigen::Vector3d(cam_xy.x(), cam_xy.y(), o.head_height);
  if (o.wobble_deg > 0 || o.wobble_m > 0) {
    const double w = 2 * 3.14159265358979323846 * o.wobble_hz * t;
    const Eigen::Vector3d aa(std::sin(w), std::sin(1.37 * w + 1), std::sin(0.71 * w + 2));
    pose.linear() = pose.linear() * Eigen::AngleAxisd(o.wobble_deg * kDeg * aa.norm() / std::sqrt(3.0),
                                                      aa.norm() > 1e-12 ? aa.normalized() : Eigen::Vector3d::UnitX())
                                        .toRotationMatrix();
    pose.translation() += o.wobble_m * Eigen::Vector3d(std::sin(1.13 * w), std::sin(0.87 * w + 0.5), std::sin(w + 1.5));
  }
  return pose;
}

TrajectoryMotion::TrajectoryMotion(Trajectory trajectory) : traj_(std::move(trajectory)) {
  SERDP_CHECK_ARG(!traj_.empty(), "trajectory is empty");
  std::stable_sort(traj_.begin(), traj_.end(), [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });
  const double t0 = traj_.front().t;
  for (StampedPose& p : traj_) {
    p.t -= t0;
    p.q.normalize();
  }
}

double TrajectoryMotion::Duration() const { return traj_.back().t; }

Eigen::Isometry3d TrajectoryMotion::WorldFromHead(double t) const {
  if (t <= traj_.front().t) return traj_.front().Pose();
  if (t >= traj_.back().t) return traj_.back().Pose();
  const auto it =
      std::upper_bound(traj_.begin(), traj_.end(), t, [](double v, const StampedPose& p) { return v < p.t; });
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double dt = b.t - a.t;
  const double u = dt > 0 ? (t - a.t) / dt : 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = a.q.slerp(u, b.q).toRotationMatrix();
  pose.translation() = a.p + u * (b.p - a.p);
  return pose;
}

}  // namespace serdp::sim
