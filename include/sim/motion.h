#pragma once
// Sensor-head motion: the gantry of the report's chapter 3.3 (pivoting radial arm, head yaw
// relative to the arm, fixed head pitch, optional linear slide) or a TUM trajectory.
// Poses are world_from_head, where the head frame is the left camera frame (x right, y down,
// z forward).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>

#include "core/trajectory.h"

namespace serdp::sim {

struct GantryOptions {
  Eigen::Vector2d pivot{0.1, 0.1};  // pivot axis position in world XY [m] (tank centre)
  double head_height = 0.55;        // left-camera height above world z = 0 [m]
  double arm_radius = 0.75;         // pivot axis to camera centre [m]
  double arm_yaw_start_deg = -110;  // arm angle about +Z (0 = arm along +X) at t = 0
  double arm_yaw_end_deg = 10;      // ... at t = duration
  double head_yaw_deg = 0;          // head yaw relative to the arm; 0 = looking at the pivot axis
  double head_yaw_sweep_deg = 8;    // amplitude of a slow head-yaw sweep (one period per run)
  double head_pitch_deg = 40;       // fixed pitch, down from horizontal
  double slide_start = 0;           // pivot position along slide_direction at t = 0 [m]
  double slide_end = 0;             // ... at t = duration
  Eigen::Vector2d slide_direction{1, 0};
  double duration = 10;   // seconds; motion starts and stops smoothly (minimum jerk)
  double wobble_deg = 0;  // optional small attitude wobble amplitude [deg]
  double wobble_m = 0;    // optional small position wobble amplitude [m]
  double wobble_hz = 0.8;
  void Validate() const;
};

// The tank gantry's limits (a hand-driven gantry, ~6 mm/frame at 30 fps): the arm sweeps at most
// kMaxArmSweepDeg, at up to kMaxArmRateDegPerS; the head-yaw sweep is slowed the same way below
// a kHeadSweepReferenceS run. serdp_sim's orbit and the recorder's simulated head both use them.
inline constexpr double kMaxArmSweepDeg = 120;
inline constexpr double kMaxArmRateDegPerS = 15;
inline constexpr double kHeadSweepReferenceS = 10;

// The gantry orbit of a run lasting duration_s (> 0) seconds, from `base`'s start pose: the arm
// sweeps sweep_deg when > 0 (e.g. 360 for a survey), otherwise the most the limits allow,
// min(kMaxArmSweepDeg, kMaxArmRateDegPerS * duration_s).
GantryOptions OrbitGantry(double duration_s, double sweep_deg = 0, GantryOptions base = {});
// The orbit's start pose held for duration_s seconds (no arm or head sweep).
GantryOptions StaticGantry(double duration_s, GantryOptions base = {});

class Motion {
 public:
  virtual ~Motion() = default;
  // Pose of the head (left camera) at time t seconds from the start of the run.
  virtual Eigen::Isometry3d WorldFromHead(double t) const = 0;
  // Length of the motion (seconds); poses are held constant outside [0, Duration()].
  virtual double Duration() const = 0;
};

class GantryMotion final : public Motion {
 public:
  explicit GantryMotion(const GantryOptions& options);
  Eigen::Isometry3d WorldFromHead(double t) const override;
  double Duration() const override { return options_.duration; }
  const GantryOptions& options() const { return options_; }

 private:
  GantryOptions options_;
};

// One pose held for ever (single renders, a static head).
class FixedMotion final : public Motion {
 public:
  explicit FixedMotion(const Eigen::Isometry3d& world_from_head) : pose_(world_from_head) {}
  Eigen::Isometry3d WorldFromHead(double) const override { return pose_; }
  double Duration() const override { return 1; }

 private:
  Eigen::Isometry3d pose_;
};

// Interpolates a TUM trajectory (linear position, slerp rotation); times are shifted so the
// first pose is at t = 0.
class TrajectoryMotion final : public Motion {
 public:
  explicit TrajectoryMotion(Trajectory trajectory);
  Eigen::Isometry3d WorldFromHead(double t) const override;
  double Duration() const override;

 private:
  Trajectory traj_;
};

// Camera orientation looking along `forward` with the image x axis horizontal (world Z up).
Eigen::Matrix3d LookRotation(const Eigen::Vector3d& forward);

}  // namespace serdp::sim
