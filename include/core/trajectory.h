#pragma once
// Stamped poses and the TUM trajectory format (`t tx ty tz qx qy qz qw`, seconds).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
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

// Reads TUM; '#' comments and blank lines are skipped; a malformed line throws
// FormatError naming the file and line.
Trajectory ReadTumTrajectory(const std::filesystem::path& path);
// Nine significant decimals for time, full double precision for poses.
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& traj);

}  // namespace serdp
