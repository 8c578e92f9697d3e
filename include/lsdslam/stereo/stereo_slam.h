#pragma once
// Metric stereo LSD-SLAM: rectifies each pair, matches it (serdp's semi-dense matcher) and
// feeds the left image to lsdslam::SlamSystem together with the static-stereo inverse depth
// as a *measurement* (sigma_rho = sigma_d / (f B), inflated by low confidence). The core fuses
// it through the same per-pixel EKF as its temporal stereo: it seeds the first keyframe (metric
// from frame 1), is fused into every new keyframe after propagation and, on frames that carry
// it, into the current keyframe. Nothing is overwritten. Stereo mode also fixes the keyframe
// scale (SE(3) pose graph, no mean-inverse-depth rescaling); see docs/stereo.md.
//
// Poses and points are reported for the *original* (unrectified) left camera, world frame =
// the first frame's left camera.
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/trajectory.h"
#include "lsdslam/options.h"
#include "lsdslam/point_cloud.h"
#include "lsdslam/slam_system.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/rectifier.h"
#include "lsdslam/stereo/sgm.h"
#include "lsdslam/stereo/two_view_init.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::lsdslam::stereo {

struct StereoSlamOptions {
  // Core options. In stereo mode rescale_mean_idepth is forced off and
  // pose_graph_scale_fixed on (a metric map has no scale freedom).
  Options slam = DefaultStereoSlamOptions();
  // Rectified output size; 0 = the calibration size rounded down to a multiple of 16 (the
  // pyramid needs 5 exact halvings).
  RectifierOptions rectifier;
  // matcher.max_disparity 0 (the default here) = from min_depth_m: the search covers every
  // depth from min_depth_m to infinity, ceil(f B / min_depth_m) px on the rectified pair, at
  // any resolution and baseline. A value > 0 is used as given (and may cut close objects off:
  // DisparityStats tells).
  MatcherOptions matcher = AutoRangeMatcher();
  // The measurement the map fuses: serdp's dense SGM matcher (dense_matcher, issue 16 item 2:
  // more accurate than OpenCV SGBM_3WAY at >= half the pixels, with a per-pixel sigma) or the
  // semi-dense gradient-pixel matcher above. Both use the range resolved into
  // matcher.max_disparity; sgm.max_disparity is ignored. Dense by default: on the sim orbits it
  // halved the SE(3) ATE (docs/stereo.md, "Which matcher the map trusts").
  bool dense_matcher = true;
  // Dense matches are fused only where the left image's 3x3 maximum gradient reaches this
  // (grey levels / px, as lsdslam min_use_grad); 0 = every match.
  double dense_min_gradient = 0;
  SgmOptions sgm;
  double min_depth_m = 0.25;
  double sigma_d_px = 0.5;       // disparity noise of a fully confident match
  double min_confidence = 0.05;  // floor of the confidence used to inflate the variance
  // Static stereo on tracked frames: every N-th frame carries the measurement (fused into the
  // current keyframe by the EKF). 0 = keyframes only (computed on the mapping thread when a
  // frame becomes a keyframe). Keyframes and frame 0 always get it.
  int stereo_every_n_frames = 1;
  // Illumination normalisation of the image the tracker and the temporal stereo see:
  // left / GaussianBlur(left, sigma) (local-mean division). The sensor head carries its own
  // lights, so the smooth shading on the scene changes as the head moves; direct tracking reads
  // that change as motion (measured on the simulated orbit with ground-truth depth: odometry
  // 4.5 % too long, docs/stereo.md). Dividing by the local mean removes multiplicative
  // shading that is smooth over the window. sigma in pixels of the rectified image per 320 px
  // of width (scaled with the image); 0 = off. The matcher always sees the plain images.
  double illumination_sigma_px = 4.0;
  // The local mean computed on a k x k-reduced image (box mean down, Gaussian of the remaining
  // sigma, bilinear up): 1 = exact; 2 at 640x480 takes ~1/6 of the exact blur's CPU, the mean
  // within 0.3 % of the exact one (docs/lsdslam.md, "Tracking path cost"). 1, 2 or 4; image
  // sizes not divisible by k use 1. Offline and sequential runs use illumination_mean_downsample,
  // real time (slam.threaded, not block_until_mapped) realtime_illumination_mean_downsample.
  int illumination_mean_downsample = 1;
  int realtime_illumination_mean_downsample = 2;
  // Stereo only: Gaussian pre-blur of the tracking image (sigma px per 320 px of width, before
  // the normalisation; 0 = off; mono ignores it). With the stereo defaults'
  // occluded margin (both sides) 1 px cut the cad scene's SE(3) ATE 19.3 -> 7.1 mm (0.7 or 1.4 px: worse) and cost the
  // tank orbit 0.84 -> 1.11 mm, bound 7.5 (docs/lsdslam.md, "Scenes unlike ours").
  double tracking_blur_px = 1.0;
  // The blurred image also feeds the mapping (depth refinement, pixel selection, point-cloud
  // intensities, the keyframe extension): the Frame has one pyramid. false = the tracking alone
  // sees the blur (a second pyramid) and the mapping the unblurred normalised image: denser maps
  // (fusion demo vision IoU 0.708 -> 0.725) but the cad scene 7.1 -> 20.1 mm, which needs the
  // blurred pixel selection and depth refinement (docs/lsdslam.md, "Fifth pass").
  bool tracking_blur_maps = true;
  // Stereo only: track every frame against its rectified right image as well as its left one
  // (slam.tracking_right_baseline = the rectified baseline): the keyframe points are projected
  // into both, the photometric residuals solved together, so translation is constrained by the
  // 2-view parallax of each frame, not only by the motion since the keyframe.
  bool tracking_right_view = false;
  // > 0: tracking stops at the finest pyramid level narrower than 2 x this (640 px: level 1,
  // 320 px: level 0), or at slam.tracking_finest_level if that is coarser; 0 (default) = slam's
  // level as given. 320 at 640x480 cut the tracking CPU 3.5x at the same orbit accuracy, but the
  // EuRoC stationary test's still-camera motion rose 2.6 -> 3.2 mm (bound 3), so it is opt-in
  // (docs/stereo.md, "SLAM throughput").
  int tracking_max_width_px = 0;
  // Real time (slam.threaded, not block_until_mapped) with tracking_max_width_px 0: this
  // instead (320: 640x480 tracks down to level 1, 320x240 every level); 0 = every level.
  // Tracking runs on every frame beside the mapping, and at level 0 it alone took ~30 of the
  // 66 ms per frame two cores have at 30 fps (docs/stereo.md, "SLAM throughput").
  int realtime_tracking_max_width_px = 320;
  // Monocular: left image only, no measurements, Sim(3) graph and mean-idepth rescaling.
  bool mono = false;
  // Mono only: seed the first keyframe from the first pair's static stereo instead of the
  // random initialisation (every later depth is monocular; the right images are not used again).
  bool mono_stereo_init = false;
  // Mono only, without mono_stereo_init: how the first keyframe's depth is made (docs/lsdslam.md,
  // "Mono under head lights"). Scale stays arbitrary in every case.
  //  kRandom: upstream's random inverse depth, refined as the camera moves.
  //  kTwoView: the first frames are buffered until one has enough parallax to frame 0
  //    (TwoViewInitializer: essential matrix, then the pair rectified and matched densely);
  //    that depth seeds frame 0 and the buffered frames are tracked from there.
  //  kBootstrap: a throw-away random-init pass over the first frames until the camera has
  //    moved mono_bootstrap_baseline x the first keyframe's mean depth (estimated); then the
  //    depth of its keyframe mono_bootstrap_keyframe (0 = the first; -1 = the last finalised,
  //    warped back to frame 0 through its pass-1 pose) seeds frame 0 and the whole sequence is
  //    tracked again.
  // Both buffer at most mono_init_max_frames frames; kTwoView falls back to kRandom when no
  // pair passes by then. Offline only: real time (slam.block_until_mapped off) uses kRandom.
  enum class MonoInit { kRandom, kTwoView, kBootstrap };
  MonoInit mono_init = MonoInit::kTwoView;
  int mono_init_max_frames = 150;
  double mono_bootstrap_baseline = 0.2;
  int mono_bootstrap_keyframe = 0;
  TwoViewInitOptions two_view;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml

  static Options DefaultStereoSlamOptions();
  static MatcherOptions AutoRangeMatcher();
};

// The disparity search over the run: the range used, and how often the best match sat on its
// last two disparities (the true one probably beyond: objects closer than min_depth_m).
struct DisparityStats {
  int max_disparity = 0;   // search d in [0, max_disparity)
  double min_depth_m = 0;  // the depth that max_disparity reaches (f B / max_disparity)
  bool clamped = false;    // the image is too narrow for the min_depth_m asked for
  size_t searched = 0, at_limit = 0;
  double AtLimitShare() const { return searched ? static_cast<double>(at_limit) / static_cast<double>(searched) : 0; }
  static constexpr double kWarnShare = 0.01;
  // {"max_px", "min_depth_m", "clamped", "searched", "at_limit", "at_limit_share"}
  std::string Json() const;
  // Empty when the share at the limit is <= kWarnShare; else one line saying what to do.
  std::string Warning() const;
};

struct StereoTiming {
  double rectify_ms = 0, stereo_ms = 0;  // means per frame (stereo: frames that ran the matcher)
  double normalise_ms = 0;               // illumination normalisation + tracking blur, mean per frame
  int frames = 0, stereo_frames = 0;
  // Per processed frame, ProcessFrame's entry to its pose (rectify, match, track, and any wait
  // for the mapping): median and 99th percentile.
  double latency_p50_ms = 0, latency_p99_ms = 0;
  // Mono initialisation (kTwoView / kBootstrap): frames buffered before the system started
  // (tracked after it), the frame paired with frame 0 (-1: none, random fallback), wall time.
  int init_frames = 0, init_pair_frame = -1;
  double init_ms = 0;  // includes tracking the buffered frames once the system starts
  TimingStats slam;    // the system that gave the outputs (not a bootstrap pass)
};

class StereoSlam {
 public:
  // Throws InvalidArgument for bad options or calibration.
  StereoSlam(const StereoCalibration& calibration, const StereoSlamOptions& options, Observer* observer = nullptr);
  ~StereoSlam();
  StereoSlam(const StereoSlam&) = delete;
  StereoSlam& operator=(const StereoSlam&) = delete;

  // Raw (distorted) pair as recorded, 8-bit grey or BGR of the calibration size; `right` may
  // be empty in mono mode. Timestamps (seconds) must increase. Real-time mode
  // (slam.block_until_mapped off): every frame is tracked; its static stereo is matched later,
  // on the mapping thread, and only if the mapping uses the frame.
  void ProcessFrame(double timestamp, const cv::Mat& left, const cv::Mat& right);
  // The caller skipped n frames of the input (SlamSystem::NoteSkippedFrames): the health's
  // frame-gap rule sees them.
  void NoteSkippedFrames(int n);
  void Finish();

  // Every tracked frame (lost frames skipped), original left camera, world = first left camera.
  Trajectory GetTrajectory() const;
  Trajectory GetKeyframeTrajectory() const;
  // Keyframe Sim(3) scales (1 in stereo mode unless something is wrong).
  std::vector<double> GetKeyframeScales() const;
  PointCloud GetPointCloud() const;  // world frame as above
  // Keyframe inverse-depth maps (level 0, metric in stereo mode) in the rectified left camera;
  // world_from_camera is that camera's pose in the world above (first original left camera).
  struct KeyframeDepth {
    double timestamp = 0;
    Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
    PinholeCamera camera;
    std::shared_ptr<const DepthLevels> depth;  // idepth[0], var[0]: inverse depth and its variance
  };
  std::vector<KeyframeDepth> GetKeyframeDepthMaps() const;
  // The pose graph's edges and the constraint search's log (SlamSystem), in the rectified left
  // camera (geometry().R_left rotates the original camera into it); keyframe ids index
  // GetKeyframeTrajectory().
  std::vector<PoseGraphEdge> GetGraphEdges() const;
  std::vector<ConstraintAttempt> GetConstraintAttempts() const;
  StereoTiming timing() const;
  // lsd_slam_cli's stats.json members about the run (comma-separated `"key": value` pairs, no
  // braces): mono_init, frames_tracked, keyframe scales, losses, frames_not_mapped, waits,
  // `health` (as given), disparity, timing_ms (wall means; *_cpu: thread CPU), latency_ms.
  std::string StatsJson(const HealthReport& health) const;
  DisparityStats disparity_stats() const;
  // Tracking health (lsdslam/health.h): per frame, and the summary with its verdict.
  std::vector<FrameHealth> GetFrameHealth() const;
  HealthReport GetHealth() const;
  const RectifiedGeometry& geometry() const;
  const StereoSlamOptions& options() const;
  // The inverse-depth measurement of a rectified pair (what ProcessFrame feeds the core).
  DepthMeasurementImage Measure(const cv::Mat& left_rect, const cv::Mat& right_rect) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::lsdslam::stereo
