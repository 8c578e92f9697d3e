#pragma once
// Stamped poses and the TUM trajectory format (`t tx ty tz qx qy qz qw`, seconds).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <filesystem>
#include <optional>
#include <vector>

namespace serdp {

// World-from-camera pose at time t (seconds).
struct StampedPose {
  double t = 0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();

  Eigen::Isometry3d Pose() const;
  static StampedPose From(double t, const Eigen::Isometry3d& world_from_cam);
};

using Trajectory = std::vector<StampedPose>;

// Pose at time t by linear interpolation of position and slerp of rotation between the two
// neighbouring samples (traj sorted by time). std::nullopt when t lies outside the trajectory
// by more than max_extrapolation seconds (then the nearest end pose is used within it).
std::optional<Eigen::Isometry3d> InterpolatePose(const Trajectory& traj, double t, double max_extrapolation = 0.0);

// Reads TUM; '#' comments and blank lines are skipped; a malformed line throws
// FormatError naming the file and line.
Trajectory ReadTumTrajectory(const std::filesystem::path& path);
// Nine significant decimals for time, full double precision for poses.
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& traj);

}  // namespace serdp
