#pragma once
// The LSD-SLAM system: tracking (caller thread), mapping, constraint search and
// optimisation. Sequential mode (options.threaded = false) runs every stage inside
// TrackFrame() in a fixed order, so the same input gives the same output. Threaded mode runs
// the mapping on its own thread behind a bounded queue (core/bounded_queue.h); offline
// (options.block_until_mapped, the default) it gives the sequential result whatever the machine
// load; real time (block_until_mapped = false) tracks every frame and the mapping takes the
// newest tracked one(s) when it gets to them (the others are counted in frames_not_mapped), as
// upstream. What waits for what: docs/lsdslam.md, "Threading contract".
//
// Ownership: the caller owns tracking state; the mapping thread alone owns the DepthMap;
// keyframes, the pose graph and the trajectory are shared under mutexes (see docs/lsdslam.md).
#include <opencv2/core/mat.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "lsdslam/camera.h"
#include "lsdslam/depth_map.h"
#include "lsdslam/frame.h"
#include "lsdslam/health.h"
#include "lsdslam/lie.h"
#include "lsdslam/options.h"
#include "lsdslam/point_cloud.h"
#include "lsdslam/pose_graph.h"

namespace serdp::lsdslam {

struct FrameInput {
  double timestamp = 0;  // seconds
  cv::Mat image;         // CV_8UC1 or CV_32FC1, rectified/undistorted, camera size
  cv::Mat right;         // optional second image (kept on the Frame for extensions)
  // Optional inverse-depth measurements in this frame (e.g. static stereo). For the very first
  // frame they initialise the first keyframe instead of the random initialisation.
  std::shared_ptr<const DepthMeasurementImage> measurements;
  // Or (real time) a function that makes them: called on the mapping thread only if the
  // mapping uses the frame (Frame::measure). Ignored when `measurements` is set.
  std::function<std::shared_ptr<const DepthMeasurementImage>()> measure = nullptr;
  // Optional images for the tracking alone (Frame::tracking_image; the right view's with
  // Options::tracking_right_baseline); empty = the tracking uses `image` / `right`.
  cv::Mat tracking_image = cv::Mat(), right_tracking = cv::Mat();
};

struct KeyframePose {
  int keyframe_id = -1;  // index in creation order
  int frame_id = -1;
  double timestamp = 0;
  Sim3 world_from_kf;
};

// A keyframe's inverse-depth map (level 0, the keyframe's camera, keyframe units: multiply
// depths by pose.world_from_kf.scale() for world units) with its pose in the graph now.
struct KeyframeDepthMap {
  KeyframePose pose;
  PinholeCamera camera;
  std::shared_ptr<const DepthLevels> depth;
};

// One keyframe pair the constraint search looked at (a diagnosis log, GetConstraintAttempts):
// `to` = the new keyframe, `from` = the candidate; an accepted pair is the edge from -> to.
// Kept only with Options::log_constraint_attempts. Every aligned pair is logged; pairs failing
// the closeness test only within 8 keyframes along the parent chain (the log grows with the
// keyframes, not their square).
struct ConstraintAttempt {
  enum class Outcome {
    kNotClose,    // failed the closeness test (close_candidate_dist2, field of view)
    kNotTested,   // beyond max_loop_closure_candidates
    kConnected,   // a non-odometry edge already links the pair
    kDiverged,    // one of the two alignments diverged
    kFewInliers,  // good / (good + bad) < 0.5 in one direction
    kReciprocal,  // the two directions disagree (ReciprocalMahalanobis)
    kAccepted,    // edge added
    kMeasured     // window pair aligned, not added (constraint_window_add off)
  } outcome = Outcome::kNotClose;
  int from = -1, to = -1;
  int span = 0;          // keyframes between them along `to`'s parent chain (0: not on it)
  bool window = false;   // a keyframe-window pair (Options::constraint_window)
  double closeness = 0;  // (|t| mean idepth kf_dist_weight)^2, against close_candidate_dist2
  double angle = 0;      // rad, against the field of view
  float good_ab = 0, good_ba = 0;
  double reciprocal = 0;                    // Mahalanobis norm; the bound is 6000 x strictness
  Sim3 from_from_to;                        // the from -> to alignment (identity when not aligned)
  Matrix7d information = Matrix7d::Zero();  // as added to the graph (health weight included)
};
const char* ToString(ConstraintAttempt::Outcome o);

struct TrackedFrameEvent {
  int frame_id = -1;
  double timestamp = 0;
  int keyframe_id = -1;
  SE3 world_from_frame;
  bool good = false, lost = false;
  float good_per_good_bad = 0, point_usage = 0;
};

struct KeyframeEvent {
  enum class Kind { kCreated, kUpdated, kReactivated, kFinalized } kind = Kind::kCreated;
  KeyframePose pose;
  int num_valid_points = 0;
};

// Callbacks arrive on the thread that produced the event (tracking: caller; keyframes:
// mapping; graph: optimisation). Keep them short; they must not call back into the system.
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void OnTrackedFrame(const TrackedFrameEvent&) {}
  virtual void OnKeyframe(const KeyframeEvent&) {}
  virtual void OnGraphUpdated(const std::vector<KeyframePose>&) {}
};

// Hooks on the mapping thread for depth sources (lsdslam/stereo): called after a new keyframe's
// depth was propagated/initialised, and after each tracked frame was fused into the keyframe.
class MappingExtension {
 public:
  virtual ~MappingExtension() = default;
  virtual void OnNewKeyframe(DepthMap&, const Frame&) {}
  virtual void OnFrameMapped(DepthMap&, const MappingFrame&) {}
};

struct TimingStats {
  double tracking_ms = 0, mapping_ms = 0, keyframe_create_ms = 0, keyframe_finalize_ms = 0, constraint_search_ms = 0,
         optimization_ms = 0;  // wall-clock means per call
  double frame_build_ms = 0;   // pyramid + gradients per input frame (before tracking)
  // CPU time of the calling / mapping thread per call: the load-independent cost on a shared machine.
  double tracking_cpu_ms = 0, mapping_cpu_ms = 0;
  int tracked_frames = 0, mapping_updates = 0, keyframes_created = 0, keyframes_reactivated = 0,
      constraint_searches = 0, optimizations = 0, constraints_added = 0, frames_lost = 0, relocalizations = 0,
      frames_not_mapped = 0;  // tracked, never mapped: real time, the mapping took a newer frame (0 offline)
  int frames_dropped = 0;     // dropped before tracking: 0 (real time tracks every frame; kept for sums)
  int frames_remapped = 0;    // real time: tracked on a keyframe left meanwhile, mapped re-expressed
  // Real time: times the mapping thread ran at the caller's priority for an overdue keyframe
  // (Options::realtime_boost_overdue_frames); denied: the process may not lower a nice value.
  int mapping_boosts = 0;
  bool mapping_boost_denied = false;
  // Totals (ms): the caller waiting for the mapping before tracking a frame (offline), and the
  // mapping thread waiting for a tracked frame.
  double tracking_wait_ms = 0, mapping_wait_ms = 0;
  std::string Summary() const;
};

class SlamSystem {
 public:
  SlamSystem(const PinholeCamera& camera, const Options& options, Observer* observer = nullptr);
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  void AddMappingExtension(MappingExtension* extension);  // before the first frame
  // Tracks one frame (and in sequential mode maps it). Timestamps must increase. Real-time
  // mode: never waits for the mapping; the mapping may skip the frame (frames_not_mapped).
  void TrackFrame(const FrameInput& input);
  // The caller skipped n input frames (e.g. real-time pacing: the frame was already stale). They
  // count toward the next tracked frame's dropped_before, so the health judges a gap the caller
  // made ("frame gap"); not counted in frames_dropped.
  void NoteSkippedFrames(int n);
  // Drains the queues, finalises the current keyframe, runs the final optimisation and
  // joins the threads. Idempotent; TrackFrame may not be called afterwards.
  void Finish();

  // Every tracked frame, world-from-camera with current keyframe poses (lost frames skipped).
  Trajectory GetTrajectory() const;
  std::vector<KeyframePose> GetKeyframePoses() const;
  // Keyframes that have a depth map (all but a failed initialisation), in creation order.
  std::vector<KeyframeDepthMap> GetKeyframeDepthMaps() const;
  std::vector<PoseGraphEdge> GetGraphEdges() const;
  std::vector<ConstraintAttempt> GetConstraintAttempts() const;
  // Keyframe clouds merged in the world frame, variance-filtered and voxel-downsampled.
  PointCloud GetPointCloud() const;
  TimingStats timing() const;
  // Tracking health of every frame so far (lost ones included) and its summary.
  std::vector<FrameHealth> GetFrameHealth() const;
  std::vector<KeyframeHealth> GetKeyframeHealth() const;
  HealthReport GetHealth() const;
  const Options& options() const;
  bool tracking_lost() const;
  int num_keyframes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::lsdslam
