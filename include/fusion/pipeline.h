#pragma once
// Sonar (+ vision) occupancy fusion on a whole data set, what `serdp_fuse INPUT -o DIR` runs:
// a serdp_sim data set folder, a .mov recorded by serdp_recorder, or a ROS recording (.mcap
// with ROS 2 messages, ROS 1 .bag) with cameras and a sonar topic. Poses come from a TUM
// trajectory of the left camera or, without one, from the stereo SLAM run on the input's
// stereo frames; each ping's pose is the camera pose interpolated at the ping time x the
// camera-to-sonar extrinsic. See docs/fusion.md.
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "fusion/scale_check.h"
#include "fusion/sonar_fusion.h"
#include "fusion/surface.h"
#include "fusion/visual_fusion.h"
#include "fusion/voxel_grid.h"
#include "input/input.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::fusion {

struct PipelineOptions {
  // Left-camera trajectory (TUM, world_from_left, seconds on the input's clock); unset = run
  // the stereo SLAM (serdp::lsdslam::stereo) for poses.
  std::optional<std::filesystem::path> poses;
  // Unset = the file beside the input: DIR/sonar_extrinsic.yaml, DIR/calibration.yaml for a
  // data set folder, X.sonar_extrinsic.yaml, X.calibration.yaml for X.mov / X.mcap / X.bag;
  // else what the input carries (the .mov's serdp_calibration tag; an MCAP's serdp metadata,
  // else its tf_static and camera_info topics; a bag's tf_static and camera_info).
  std::optional<std::filesystem::path> extrinsic, calibration;
  input::RosTopics topics;  // ROS recordings: the topics to read (empty = docs/ros.md defaults)
  // True surface to evaluate against (PLY points, e.g. serdp_sim's scene.ply); unset = the data
  // set's scene.ply (a .mov has none).
  std::optional<std::filesystem::path> scene;
  VoxelGridOptions grid;
  AcousticOptions acoustic;
  VisualOptions visual;
  bool vision = true;  // false: sonar only (the SLAM still runs for poses when needed)
  bool sonar = true;   // false: vision only (for comparisons)
  int max_frames = 0;  // stereo frames read (0 = all)
  // Without a SLAM (poses given) every depth_every-th frame gives a depth map; with the SLAM
  // the keyframes do.
  int depth_every = 5;
  // With the stereo SLAM: its keyframe inverse-depth maps (the stereo measurement refined by
  // the frames tracked on the keyframe, semi-dense). false, or poses from a file: the stereo
  // measurement of the pair at the keyframe's time.
  bool slam_keyframe_depth = true;
  // Explicit frame times (s) for the depth maps, overriding both (e.g. a previous run's keyframes).
  std::vector<double> depth_times;
  // Stereo density of clear water: quality = min(1, density / this) weighs the visual update
  // (the turbidity signal); frames the SLAM lost get quality 0.
  double clear_density = 0.08;
  // Working volume; unset = the 2..98 % box of the pings' strongest returns (one per beam, at
  // elevation 0), grown by bounds_margin (covers the elevation spread and the water in front),
  // clipped to what the sonar's fans reach along the poses (PipelineStats::bounds_source).
  std::optional<Eigen::AlignedBox3d> bounds;
  double bounds_margin = 0.15;  // m
  double max_volume_m3 = 12.0;  // guard against a runaway automatic box
  double max_pose_gap = 0.2;    // s; pings farther than this outside the trajectory are skipped (counted)
  // The grid may grow to every block of the working volume: refused before fusing when that
  // could exceed this (serdp_fuse --max-memory-mb), e.g. a 1 mm voxel over a few m^3.
  double max_memory_mb = 4096;
  // Diagnostics: count the sonar's shadowed voxels (PipelineResult::shadow_log, voxels.csv).
  bool log_sonar_shadow = false;
  // Called as the work advances: stage "slam" / "vision" (stereo frames) or "sonar" (pings),
  // items done, items in the stage (-1 = unknown). For a progress bar; never required.
  std::function<void(const char* stage, int64_t done, int64_t total)> progress;
  // Stop requested (serdp_fuse on SIGINT/SIGTERM): the current stage ends at the next frame or
  // ping, later stages are skipped, and RunPipeline returns what was fused so far with
  // stats.interrupted set.
  std::stop_token stop;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct PipelineStats {
  std::string input_kind;               // "sim", "mov", "mcap" or "bag"
  std::string pose_source;              // "file", "stereo_slam"
  bool aligned_to_groundtruth = false;  // SLAM world anchored to the ground truth's first pose
  int64_t frames = 0, keyframes = 0, depth_maps_fused = 0, depth_maps_skipped = 0;
  int64_t depth_maps_from_slam = 0;  // of depth_maps_fused: SLAM keyframe maps (the rest: stereo measurements)
  int64_t pings = 0, pings_fused = 0, pings_without_pose = 0, pings_unparsable = 0;
  double seconds_slam = 0, seconds_sonar = 0, seconds_vision = 0;
  double slam_ate_m = -1;  // RMSE of SLAM positions vs ground truth (after anchoring), -1 = unknown
  // With the stereo SLAM's poses and the sonar: its map against the sonar's ranges (scale_check.h).
  std::optional<ScaleCheck> scale_check;
  Eigen::AlignedBox3d bounds;  // empty when stopped before it was known
  // "given" (PipelineOptions::bounds) or "auto": the strongest returns' 2..98 % box grown by
  // bounds_margin, clipped to the sonar's fans along the poses out to bounds_reach_m.
  std::string bounds_source;
  double bounds_reach_m = 0;   // auto: 98th percentile of the strongest returns' range + margin
  bool interrupted = false;    // options.stop ended the run early
  std::string interrupted_in;  // the stage it ended in: "slam", "bounds", "vision", "sonar"
};

struct PipelineResult {
  VoxelGrid grid;
  PipelineStats stats;
  Trajectory trajectory;                      // the left-camera poses used (world frame of the model)
  std::vector<double> depth_times;            // frames whose depth entered (keyframes with the SLAM)
  std::optional<Trajectory> groundtruth;      // when the input has one
  std::vector<Eigen::Vector3d> true_surface;  // scene.ply samples when the input has them
  int64_t wall_epoch_ns = 0;                  // the input's (Input::WallEpochNs), 0 when it has none
  std::optional<ShadowLog> shadow_log;        // PipelineOptions::log_sonar_shadow (the last sonar pass)
};

// Throws IoError (missing input or side file), FormatError (malformed data), InvalidArgument.
PipelineResult RunPipeline(const std::filesystem::path& input, const PipelineOptions& options);

// The sonar scale check (scale_check.h) on a finished SLAM run, what lsd_slam_cli runs after
// it: the input's pings (the same ping loop and side-file rules as RunPipeline) against the
// SLAM's map, each ping at the SLAM pose interpolated at its time x the camera-to-sonar
// extrinsic. Offline work on the result, after the run also in real-time mode.
struct SonarCheckOptions {
  ScaleCheckOptions check;
  AcousticOptions acoustic;   // the returns' detection: serdp_fuse's defaults
  double max_pose_gap = 0.2;  // s; pings farther than this outside the trajectory are skipped
  input::RosTopics topics;    // ROS recordings: the topics to read (empty = docs/ros.md defaults)
  // Unset = the extrinsic beside the input or carried by it (PipelineOptions::extrinsic).
  std::optional<std::filesystem::path> extrinsic;
  std::stop_token stop;  // stop requested: the check ends at the next ping (its result so far)
};

struct SonarCheckResult {
  std::optional<ScaleCheck> check;  // unset: not run
  // Why it did not run although the input has pings (no extrinsic, no map points); "" when it
  // ran or when the input has no sonar (nothing to check against).
  std::string skipped;
};

// slam_poses: world_from_left (seconds on the input's clock), world_points: the SLAM's map in
// that world. Throws IoError (input or given extrinsic missing), FormatError (malformed data).
SonarCheckResult CheckScaleAgainstSonar(const std::filesystem::path& input, const Trajectory& slam_poses,
                                        const std::vector<Eigen::Vector3f>& world_points,
                                        const SonarCheckOptions& options = {});

// x y z of every vertex of a binary little-endian or ASCII PLY (other properties skipped).
std::vector<Eigen::Vector3d> ReadPlyVertices(const std::filesystem::path& path);

}  // namespace serdp::fusion
