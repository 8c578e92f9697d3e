#include "core/trajectory.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp {

Eigen::Isometry3d StampedPose::Pose() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = p;
  return T;
}

StampedPose StampedPose::From(double t, const Eigen::Isometry3d& T) {
  StampedPose s;
  s.t = t;
  s.q = Eigen::Quaterniond(T.rotation()).normalized();
  s.p = T.translation();
  return s;
}

std::optional<Eigen::Isometry3d> InterpolatePose(const Trajectory& traj, double t, double max_extrapolation) {
  if (traj.empty()) return std::nullopt;
  if (t <= traj.front().t) {
    if (traj.front().t - t > max_extrapolation) return std::nullopt;
    return traj.front().Pose();
  }
  if (t >= traj.back().t) {
    if (t - traj.back().t > max_extrapolation) return std::nullopt;
    return traj.back().Pose();
  }
  auto it = std::lower_bound(traj.begin(), traj.end(), t, [](const StampedPose& s, double v) { return s.t < v; });
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double span = b.t - a.t;
  const double u = span > 0 ? (t - a.t) / span : 0.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = a.q.normalized().slerp(u, b.q.normalized()).toRotationMatrix();
  T.translation() = (1 - u) * a.p + u * b.p;
  return T;
}

Trajectory ReadTumTrajectory(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open trajectory " + path.string());
  Trajectory out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream is(line);
    StampedPose s;
    double qx, qy, qz, qw;
    if (!(is >> s.t >> s.p.x() >> s.p.y() >> s.p.z() >> qx >> qy >> qz >> qw))
      throw FormatError(path.string() + ":" + std::to_string(lineno) + ": expected 8 numbers 't tx ty tz qx qy qz qw'");
    s.q = Eigen::Quaterniond(qw, qx, qy, qz);
    if (s.q.norm() < 1e-9) throw FormatError(path.string() + ":" + std::to_string(lineno) + ": zero quaternion");
    s.q.normalize();
    out.push_back(s);
  }
  return out;
}

void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& traj) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw CantCreateError("cannot write trajectory " + path.string());
  std::fprintf(f, "# timestamp tx ty tz qx qy qz qw\n");
  for (const auto& s : traj) {
    std::fprintf(f, "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", s.t, s.p.x(), s.p.y(), s.p.z(), s.q.x(), s.q.y(),
                 s.q.z(), s.q.w());
  }
  if (std::fclose(f) != 0) throw WriteError("write failed: " + path.string());
}

}  // namespace serdp
