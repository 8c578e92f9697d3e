#pragma once
// Timestamped pose sequences for evaluation, and the trajectory file formats users bring:
// TUM (`t tx ty tz qx qy qz qw`, seconds), EuRoC CSV (integer ns, scalar-first quaternion,
// header line) and KITTI (12 numbers per line = first three rows of T_world_cam, with the
// times in a separate file). See docs/eval.md.
//
// Poses are kept as full 4x4 matrices (not quaternions) so KITTI's slightly non-orthonormal
// rotations are used exactly as written, which is what evo does; that matters for matching
// its numbers to 6 significant digits.
#include <Eigen/Geometry>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/trajectory.h"

namespace serdp::eval {

struct PoseTrack {
  std::vector<double> stamps;                                                         // seconds, one per pose
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> poses;  // world_from_cam
  // False when the file carried no time (KITTI without a times file): stamps are then the
  // pose index, and evaluation matches poses by index.
  bool has_stamps = true;

  size_t size() const { return poses.size(); }
  bool empty() const { return poses.empty(); }
  void Add(double t, const Eigen::Isometry3d& pose);
  Eigen::Vector3d Position(size_t i) const { return poses[i].translation(); }
  // Keeps poses at the given indices (in that order, repeats allowed).
  PoseTrack Subset(const std::vector<size_t>& ids) const;

  static PoseTrack FromTrajectory(const Trajectory& traj);
  Trajectory ToTrajectory() const;
};

enum class TrajectoryFormat { kAuto, kTum, kEuroc, kKitti };

// "auto", "tum", "euroc", "kitti" (case-sensitive); throws InvalidArgument otherwise.
TrajectoryFormat ParseTrajectoryFormat(const std::string& name);
std::string ToString(TrajectoryFormat format);

// Looks at the extension and the first data line: a line with commas and >= 8 fields (or a
// `#timestamp` header) is EuRoC, 12 whitespace-separated numbers KITTI, 8 TUM.
// Throws FormatError when none fits, IoError when unreadable.
TrajectoryFormat DetectTrajectoryFormat(const std::filesystem::path& path);

// EuRoC CSV: `#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z[,...]`; extra columns (velocity,
// biases of the ground-truth files) are ignored. Timestamps ns -> seconds.
PoseTrack ReadEurocTrajectory(const std::filesystem::path& path);
void WriteEurocTrajectory(const std::filesystem::path& path, const PoseTrack& track);

// KITTI poses; times_path (one time in seconds per line) is optional. Without it the pose
// index is used as time and has_stamps is false.
PoseTrack ReadKittiTrajectory(const std::filesystem::path& path,
                              const std::optional<std::filesystem::path>& times_path = std::nullopt);
// Writes the poses; when times_path is given the stamps go there ("%.9f" seconds per line).
void WriteKittiTrajectory(const std::filesystem::path& path, const PoseTrack& track,
                          const std::optional<std::filesystem::path>& times_path = std::nullopt);

// The times file a KITTI pose file implies: `<stem>_times.txt` beside it, else `times.txt`
// in the same folder; nullopt when neither exists.
std::optional<std::filesystem::path> FindKittiTimes(const std::filesystem::path& poses_path);

struct ReadOptions {
  TrajectoryFormat format = TrajectoryFormat::kAuto;
  // KITTI only: explicit times file; when empty FindKittiTimes() is tried.
  std::optional<std::filesystem::path> kitti_times;
};

// Reads any supported format (TUM through core::ReadTumTrajectory).
PoseTrack ReadPoseTrack(const std::filesystem::path& path, const ReadOptions& options = {});

}  // namespace serdp::eval
