#pragma once
// Tracking health: per-frame tracking quality and a per-keyframe depth (scale) check,
// summarised into ok / degraded / lost segments with a verdict. A wrong trajectory must not be
// reported as fine: the signals are those that move when the map is starved or the scale
// drifts (docs/lsdslam.md, "Tracking health").
#include <cmath>
#include <string>
#include <vector>

#include "lsdslam/options.h"

namespace serdp::lsdslam {

struct FrameHealth {
  int frame_id = -1, keyframe_id = -1;
  double timestamp = 0;
  bool lost = false;
  float residual = NAN;        // mean normalised |r| at the finest tracked level
  float inlier_share = NAN;    // good / (good + bad) residuals at the finest level
  float point_usage = NAN;     // visible fraction of the keyframe's points
  float depth_coverage = NAN;  // keyframe pixels with depth at the finest tracked level / all
  int dropped_before = 0;      // real time: frames the caller skipped just before this one
  bool relocalized = false;    // the frame that ended a loss (tracked on an old keyframe)
  // Frames (this one included) and seconds since keyframe selection first found a new keyframe
  // due on this frame's keyframe (0 when none is due). Sequentially the mapping makes it within
  // min_num_mapped + 1 frames; a starved real-time mapping leaves tracking on a keyframe it has
  // moved away from for much longer.
  int keyframe_overdue_frames = 0;
  float keyframe_overdue_s = 0;
};

// At a new keyframe with a depth measurement (stereo): the inverse depth propagated from the
// previous keyframe by the tracked motion, divided by the fresh measurement, median over the
// pixels that have both. 1 when tracked motion and stereo agree on the scale; a run whose
// motion is 35 % too short shows up here long before any ground truth is at hand.
struct KeyframeHealth {
  int keyframe_id = -1, frame_id = -1;
  double timestamp = 0;
  float depth_ratio = NAN;  // NaN: no measurement (mono, or stereo on keyframes only)
  int depth_ratio_points = 0;
  // The share of the depth carried over from the parent keyframe that the fresh measurement
  // covers (the pixels the ratio above is taken on). Low: the carried-over depth is mostly
  // temporal (monocular) stereo, whose scale follows the tracked motion, and the check above
  // cannot see a wrong motion. It describes the parent's final depth map as much as this one's.
  float depth_check_share = NAN;
  int parent = -1;
  std::vector<int> linked;  // keyframes with a pose-graph edge to this one (odometry or loop)
};

enum class HealthVerdict { kOk, kDegraded, kLost };
const char* ToString(HealthVerdict v);

struct HealthSegment {
  HealthVerdict verdict = HealthVerdict::kDegraded;
  int first_frame = -1, last_frame = -1;  // frame ids, inclusive
  double t0 = 0, t1 = 0;
  std::string reason;  // the criterion that failed on most of its frames
};

struct HealthReport {
  HealthVerdict verdict = HealthVerdict::kOk;
  int frames = 0, frames_ok = 0, frames_degraded = 0, frames_lost = 0;
  std::vector<HealthSegment> segments;  // degraded runs >= health_min_segment_frames, every lost run
  // One per frame given to AssessHealth, in its order: what a consumer (fusion, the tests)
  // trusts. Not in Json().
  std::vector<HealthVerdict> frame_verdicts;
  // Keyframe depth check (NaN when no keyframe had one).
  int depth_checked_keyframes = 0, depth_bad_keyframes = 0, depth_weak_keyframes = 0;
  double depth_ratio_median = NAN, depth_ratio_min = NAN, depth_ratio_max = NAN;
  double depth_check_share_median = NAN, depth_check_share_min = NAN;
  // Means over tracked frames.
  double mean_residual = NAN, mean_inlier_share = NAN, mean_depth_coverage = NAN;

  std::string Json() const;     // one JSON object (stats.json "health")
  std::string Warning() const;  // one line for stderr; empty when the verdict is ok
};

// The criteria a tracked frame fails on its own (inlier share, residual, depth coverage, frame
// gap): the first that fails, or nullptr. Tracking uses it too, to weight the frame's pose-graph
// edge (Options::health_degraded_edge_weight).
const char* FrameCriterion(const FrameHealth& f, const Options& options);
// A keyframe depth check off by more than health_max_depth_ratio_error (NaN: not checked).
bool DepthRatioBad(float depth_ratio, const Options& options);
// A keyframe depth check on less than health_min_depth_check_share of the carried-over depth.
bool DepthCheckWeak(float depth_check_share, const Options& options);

// One CSV line per frame (header first): the FrameHealth fields and the frame's verdict.
std::string FrameHealthCsv(const std::vector<FrameHealth>& frames, const HealthReport& report);

// A frame is degraded when a criterion fails on it, or when the keyframe it was tracked against
// was made from a frame on which one failed: that keyframe's pose and depth carry the bad
// frame's error into every frame tracked against it (measured: the worst poses after a starved
// mapper's stretch). Only one level: the next keyframe is judged by its own frame. A
// relocalised frame, and the frames after it tracked on the same keyframe, are degraded until a
// new keyframe is made: the relocalisation is a claim nothing has confirmed yet. After a
// degraded or lost segment, every later frame is degraded too unless the pose graph links a
// keyframe made after the segment to one made before it (a loop back, or a short segment the
// keyframe chain spans): otherwise the segment's drift stays in all that follows.
HealthReport AssessHealth(const std::vector<FrameHealth>& frames, const std::vector<KeyframeHealth>& keyframes,
                          const Options& options);

}  // namespace serdp::lsdslam
