#pragma once
// Every LSD-SLAM parameter in one validated struct. Defaults are those of
// docs/lsdslam.md (taken from upstream settings.cpp unless noted). Inverse depths and their
// variances are in units of the keyframe's mean inverse depth in mono mode (rescaled to 1),
// and in m^-1 when rescale_mean_idepth is off (stereo): near 1 m the two coincide.
#include <array>
#include <filesystem>
#include <string>

namespace serdp::lsdslam {

inline constexpr int kPyramidLevels = 5;

struct Options {
  // --- Frame / pixel selection
  float min_use_grad = 5.f;          // min 3x3-max gradient magnitude for a depth hypothesis
  float camera_pixel_noise2 = 16.f;  // sigma_I^2 (intensity units^2)
  // > 0: the gradient thresholds (min_use_grad, min_epl_grad_squared) are given for an image
  // this many pixels wide; a depth map of a W px wide image uses min_use_grad x ref / W and
  // min_epl_grad_squared x (ref / W)^2 (ScaledToWidth). An edge blurred in proportion to the
  // width (the stereo tracking blur) has a gradient per pixel that falls as 1 / W: with fixed
  // thresholds fewer of its pixels got a depth, and at 960x720 and 1280x960 the depth-pixel share
  // fell under min_good_per_all and tracking was lost on the cad scene (docs/lsdslam.md, "Sixth
  // pass on cad"). 0 = as given at any width (upstream). The stereo defaults use 320.
  int gradient_reference_width = 0;

  // --- Tracking (SE(3) direct alignment)
  int tracking_coarsest_level = 3;  // upstream zeroes the iterations of level 4
  int tracking_finest_level = 1;    // level 0 is never tracked upstream
  std::array<int, kPyramidLevels> max_iterations{5, 20, 50, 100, 100};
  double convergence_eps = 0.999;  // stop when error / last_error > eps
  double step_size_min = 1e-8;     // stop when |step|^2 <= this
  double lambda_initial = 0.0, lambda_success_fac = 0.5, lambda_fail_fac = 2.0;
  float huber_d = 3.f;  // SE(3) uses huber_d / 2 on the normalised residual
  float max_diff_constant = 40.f * 40.f, max_diff_grad_mult = 0.5f * 0.5f;  // "good pixel" test
  float min_good_per_all = 0.04f, min_good_per_good_bad = 0.5f, min_abs_good_per_all = 0.01f;
  bool use_affine_lighting = false;  // settings.cpp says true, ROS .cfg false; we follow the .cfg
  bool use_motion_model = false;     // initial guess = last tracked pose
  // Tracking reference points on the far side of a depth edge (a valid neighbour within 2 px
  // whose inverse depth exceeds this one by this fraction and 3 sigma) are not used: their
  // appearance belongs to the occluding edge, which moves with the nearer surface, and on
  // scenes whose only texture is silhouettes they pulled translation into rotation
  // (docs/lsdslam.md, cad scene). 0 = off (upstream).
  float tracking_occluded_margin = 0.f;
  // With the margin: also drop the near side of such an edge (a neighbour farther by the margin
  // and 3 sigma). Both sides of a silhouette move unlike their depth says (docs/lsdslam.md, the
  // cad scene's third diagnosis). Off by default.
  bool tracking_occluded_both_sides = false;
  // > 0: SE(3) tracking also aligns the keyframe points with the frame's second view
  // (Frame::right_view, a rectified right image with the same intrinsics whose camera sits at
  // x = +this in the frame's camera, in map units): both photometric residuals in one system, so
  // every frame gets a metric parallax constraint on translation. 0 = left image only (upstream).
  float tracking_right_baseline = 0.f;

  // --- Keyframes
  float kf_dist_weight = 4.f, kf_usage_weight = 3.f;  // settings.cpp values
  int min_num_mapped = 5;                             // mapping updates before a switch
  int initialization_phase_count = 5;                 // keyframes before loss detection is strict
  bool do_kf_reactivation = true;
  float relocalization_th = 0.7f;           // good ratio for re-activation / relocalisation
  float reactivation_max_pose_diff = 0.2f;  // allowed |tracked - predicted| (keyframe units)
  bool rescale_mean_idepth = true;          // mono: new keyframes rescaled to mean idepth 1

  // --- Depth map
  float max_var = 0.25f, var_random_init_initial = 0.125f, var_gt_init_initial = 1e-4f;
  float succ_var_inc_fac = 1.01f, fail_var_inc_fac = 1.1f;
  int validity_counter_max = 5, validity_counter_max_variable = 250, validity_counter_inc = 5, validity_counter_dec = 5,
      validity_counter_initial_observe = 5;
  int val_sum_min_for_create = 30, val_sum_min_for_keep = 24, val_sum_min_for_unblacklist = 100;
  int min_blacklist = -1;
  float min_depth = 0.05f;  // search limit: idepth <= 1 / min_depth
  float max_epl_length_crop = 30.f, min_epl_length_crop = 3.f;
  float gradient_sample_dist = 1.f, sample_point_to_border = 7.f;
  float max_error_stereo = 1300.f, min_distance_error_stereo = 1.5f;
  float stereo_epl_var_fac = 2.f;
  // Stereo: the variance of a temporal (line-stereo) observation is multiplied by this on
  // pixels that carry a static-stereo measurement (DepthMap::FuseMeasurement); 0 = no temporal
  // update there. Temporal stereo reads the tracked pose, so where the metric measurement
  // exists it can only pull the depth towards that pose's error (docs/lsdslam.md, cad). 1 = as
  // upstream.
  float temporal_var_fac_measured = 1.f;
  float min_epl_grad_squared = 4.f, min_epl_length_squared = 1.f, min_epl_angle_squared = 0.09f;
  float depth_smoothing_factor = 1.f;  // regularisation distance variance = (0.075 f)^2
  float diff_fac_smoothing = 1.f, diff_fac_observe = 1.f, diff_fac_prop_merge = 1.f, diff_fac_inconsistent = 1.f;
  bool use_subpixel_stereo = true, allow_negative_idepths = true;
  unsigned random_seed = 1;  // random initialisation (deterministic)

  // --- Global mapping
  bool do_slam = true;  // constraint search + pose-graph optimisation
  int max_loop_closure_candidates = 10;
  float loop_closure_strictness = 1.5f;
  float close_candidate_dist2 = 15.f;  // (dist * mean idepth)^2 * kf_dist_weight^2 < this
  int constraint_search_level_coarse = 3, constraint_search_level_fine = 1;
  // Keyframe window (docs/lsdslam.md, "Fifth pass on cad"): each finalised keyframe is also
  // aligned with the keyframes constraint_window_first..constraint_window back along its parent
  // chain, whatever the closeness test says (the linearised form of a windowed pose bundle
  // adjustment with fixed depths). 0 = off (upstream). Measured on cad, not a default.
  int constraint_window = 0;
  int constraint_window_first = 2;           // 1 = the parent too
  bool constraint_window_se3 = false;        // TrackSE3 on the tracking levels, not TrackSim3
  bool constraint_window_reciprocal = true;  // an edge must pass the reciprocal test
  // x health_degraded_edge_weight when an odometry edge of the chain it spans was downweighted
  bool constraint_window_health_weight = true;
  bool constraint_window_add = true;  // false: aligned and logged (GetConstraintAttempts) only
  // Keep every pair the constraint search looked at for GetConstraintAttempts (a diagnosis log:
  // ~10 kB per keyframe, kept for the whole run, so off unless a harness asks for it).
  bool log_constraint_attempts = false;
  int opt_iterations_per_run = 5;  // Ceres iterations per chunk
  double opt_min_change = 0.02;    // stop chunks when the largest pose change is below
  int final_opt_iterations = 50;
  bool pose_graph_scale_fixed = false;  // SE(3) graph (stereo); Sim(3) when false (mono)

  // --- Threads / point cloud
  bool threaded = true;             // false: deterministic sequential mode in the caller
  bool parallel_loops = true;       // TBB row-parallel depth-map loops (deterministic)
  int mapping_queue_capacity = 50;  // tracked frames waiting for the mapping thread
  // Threaded mode contract (docs/lsdslam.md). true (offline, the default): every frame is
  // tracked only after the mapping has integrated every earlier frame, and the constraint
  // search and optimisation of a finalised keyframe run before the next keyframe is made, on
  // the mapping thread: the result equals the sequential mode's; threads only overlap the
  // caller's work (frame build, image reading, stereo) with the mapping. false (real time):
  // tracking never waits; each mapping iteration takes the newest tracked frame(s) and skips
  // the older ones (frames_not_mapped), as upstream; constraint search and optimisation run on
  // their own threads.
  bool block_until_mapped = true;
  // Real time: the mapping, constraint-search and optimisation threads run at this nice value
  // above the caller's (0 = same), and the mapping's row loops on its own thread only
  // (realtime_mapping_threads), so tracking, which must finish each frame within its period,
  // gets a core whenever it needs one; the mapping takes the rest.
  int realtime_worker_nice = 5;
  // Real time: while a new keyframe has been due on the tracked keyframe for more than this many
  // frames, the mapping thread runs at the caller's nice (the keyframe switch first), back to
  // realtime_worker_nice once it is made. Needs the right to lower a nice value (CAP_SYS_NICE or
  // RLIMIT_NICE); without it the priority stays put. 0 = off.
  int realtime_boost_overdue_frames = 8;
  int realtime_mapping_threads = 1;  // TBB concurrency of the mapping thread's loops (0 = TBB's)
  // Real time: keyframe selection waits for this many mapping updates of the keyframe
  // (min_num_mapped otherwise). The mapping takes a few frames per second there, and a stereo
  // keyframe starts from static stereo: waiting for 5 updates left tracking on a keyframe it
  // had moved far from whenever the mapping was slow.
  int realtime_min_num_mapped = 1;
  // Test hook (a starved mapper): extra sleep per mapping job of a frame stamped in [from, to] s.
  int test_mapping_delay_ms = 0;
  double test_mapping_delay_from_s = 0, test_mapping_delay_to_s = 1e30;
  int relocalization_candidates_per_frame = 8;
  // A relocalisation is accepted only where the camera can have got to: within this many
  // median keyframe spacings of the last tracked pose, or twice the distance it covers at its
  // last speed over the time lost, whichever is more. Tracking from the identity guess
  // converges on a far keyframe too (measured: 0.94 m off, reported ok, under load).
  float relocalization_max_jump_keyframes = 3.f;
  // ... unless its residual is within this factor of the run's median tracked residual (a
  // kidnapped camera that really is back at an old keyframe matches as well as tracking does).
  float relocalization_far_residual_factor = 1.3f;
  float cloud_scaled_depth_var_th = -3.f, cloud_abs_depth_var_th = -1.f;  // log10 thresholds
  int cloud_min_near_support = 7;
  int cloud_cut_first_n_kf = 0;     // upstream viewer skips 5
  float cloud_voxel_size = 0.005f;  // world units (m for stereo)

  // --- Tracking health (lsdslam/health.h): a frame is "degraded" when its inlier share (good /
  // (good + bad) residuals) or the keyframe's depth coverage falls below these, its mean
  // normalised residual exceeds health_max_residual, or its keyframe's depth check (propagated
  // vs measured inverse depth, stereo) is off by more than health_max_depth_ratio_error.
  float health_min_inlier_share = 0.75f, health_min_depth_coverage = 0.01f, health_max_residual = 3.f;
  float health_max_depth_ratio_error = 0.05f;
  // ... or that check covers less than this share of the depth carried over to the keyframe
  // (the rest is temporal stereo, which follows a wrong tracked motion; docs/lsdslam.md).
  float health_min_depth_check_share = 0.125f;
  int health_min_segment_frames = 3;  // shorter degraded runs are counted, not flagged
  int health_max_frame_gap = 2;       // real time: more frames dropped just before = degraded
  // Degraded: a keyframe overdue for more than min_num_mapped + 1 frames and this long (s).
  float health_max_keyframe_overdue_s = 1.f;
  // Information factor of a pose-graph edge measured by a degraded frame (own criterion,
  // relocalised, on a keyframe made from one, or a keyframe whose depth check fails): a loop
  // closure then moves the degraded stretch, not the confident keyframes before it.
  float health_degraded_edge_weight = 0.01f;

  // Throws serdp::InvalidArgument naming the first offending field.
  void Validate() const;
};

// OpenCV FileStorage YAML: one key per field (the names above). Missing keys keep their
// default; unknown keys are rejected (FormatError) so typos do not pass silently.
Options LoadOptions(const std::filesystem::path& path);
void SaveOptions(const std::filesystem::path& path, const Options& options);

// The options a depth map of a `width` px wide image works with: the gradient thresholds scaled
// by gradient_reference_width / width (see there); unchanged when gradient_reference_width is 0.
Options ScaledToWidth(const Options& options, int width);

}  // namespace serdp::lsdslam
