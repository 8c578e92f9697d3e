#include "lsdslam/options.h"

#include <opencv2/core.hpp>

#include <cmath>
#include <set>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::lsdslam {

// One entry per scalar field: X(name).
// clang-format reflows this list differently on every run.
// clang-format off
#define LSDSLAM_OPTION_FIELDS(X) \
  X(min_use_grad) X(camera_pixel_noise2) X(gradient_reference_width) X(tracking_coarsest_level) X(tracking_finest_level) \
  X(convergence_eps) X(step_size_min) X(lambda_initial) X(lambda_success_fac) X(lambda_fail_fac) \
  X(huber_d) X(max_diff_constant) X(max_diff_grad_mult) X(min_good_per_all) \
  X(min_good_per_good_bad) X(min_abs_good_per_all) X(use_affine_lighting) X(use_motion_model) \
  X(tracking_occluded_margin) X(tracking_occluded_both_sides) X(tracking_right_baseline) \
  X(kf_dist_weight) X(kf_usage_weight) X(min_num_mapped) X(initialization_phase_count) \
  X(do_kf_reactivation) X(relocalization_th) X(reactivation_max_pose_diff) X(rescale_mean_idepth) \
  X(max_var) X(var_random_init_initial) X(var_gt_init_initial) X(succ_var_inc_fac) \
  X(fail_var_inc_fac) X(validity_counter_max) X(validity_counter_max_variable) \
  X(validity_counter_inc) X(validity_counter_dec) X(validity_counter_initial_observe) \
  X(val_sum_min_for_create) X(val_sum_min_for_keep) X(val_sum_min_for_unblacklist) X(min_blacklist) \
  X(min_depth) X(max_epl_length_crop) X(min_epl_length_crop) X(gradient_sample_dist) \
  X(sample_point_to_border) X(max_error_stereo) X(min_distance_error_stereo) X(stereo_epl_var_fac) X(temporal_var_fac_measured) \
  X(min_epl_grad_squared) X(min_epl_length_squared) X(min_epl_angle_squared) \
  X(depth_smoothing_factor) X(diff_fac_smoothing) X(diff_fac_observe) X(diff_fac_prop_merge) \
  X(diff_fac_inconsistent) X(use_subpixel_stereo) X(allow_negative_idepths) X(random_seed) \
  X(do_slam) X(max_loop_closure_candidates) X(loop_closure_strictness) X(close_candidate_dist2) \
  X(constraint_search_level_coarse) X(constraint_search_level_fine) X(constraint_window) \
  X(constraint_window_first) X(constraint_window_se3) X(constraint_window_reciprocal) \
  X(constraint_window_health_weight) X(constraint_window_add) X(log_constraint_attempts) X(opt_iterations_per_run) \
  X(opt_min_change) X(final_opt_iterations) X(pose_graph_scale_fixed) X(threaded) X(parallel_loops) \
  X(mapping_queue_capacity) X(block_until_mapped) X(realtime_worker_nice) X(realtime_boost_overdue_frames) X(realtime_mapping_threads) X(realtime_min_num_mapped) X(relocalization_candidates_per_frame) \
  X(relocalization_max_jump_keyframes) X(relocalization_far_residual_factor) \
  X(cloud_scaled_depth_var_th) X(cloud_abs_depth_var_th) X(cloud_min_near_support) \
  X(cloud_cut_first_n_kf) X(cloud_voxel_size) X(test_mapping_delay_ms) X(test_mapping_delay_from_s) \
  X(test_mapping_delay_to_s) X(health_max_frame_gap) X(health_max_keyframe_overdue_s) X(health_min_inlier_share) \
  X(health_min_depth_coverage) X(health_max_residual) X(health_max_depth_ratio_error) \
  X(health_min_segment_frames) X(health_degraded_edge_weight) X(health_min_depth_check_share)
// clang-format on

namespace {

template <typename T>
void ReadField(const cv::FileNode& n, T* v) {
  if constexpr (std::is_same_v<T, bool>) {
    int i = *v ? 1 : 0;
    n >> i;
    *v = i != 0;
  } else if constexpr (std::is_same_v<T, unsigned>) {
    int i = static_cast<int>(*v);
    n >> i;
    *v = static_cast<unsigned>(i);
  } else {
    n >> *v;
  }
}
template <typename T>
void WriteField(cv::FileStorage& fs, const char* name, const T& v) {
  if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, unsigned>) {
    fs << name << static_cast<int>(v);
  } else {
    fs << name << v;
  }
}

}  // namespace

void Options::Validate() const {
  auto check = [](bool ok, const char* what) { SERDP_CHECK_ARG(ok, "lsdslam options: ", what); };
  check(min_use_grad >= 0, "min_use_grad must be >= 0");
  check(camera_pixel_noise2 > 0, "camera_pixel_noise2 must be > 0");
  check(gradient_reference_width >= 0, "gradient_reference_width must be >= 0");
  check(tracking_occluded_margin >= 0 && std::isfinite(tracking_occluded_margin),
        "tracking_occluded_margin must be >= 0");
  check(tracking_right_baseline >= 0 && std::isfinite(tracking_right_baseline), "tracking_right_baseline must be >= 0");
  check(tracking_finest_level >= 0 && tracking_coarsest_level < kPyramidLevels &&
            tracking_finest_level <= tracking_coarsest_level,
        "need 0 <= tracking_finest_level <= tracking_coarsest_level < 5");
  for (int it : max_iterations) check(it >= 0, "max_iterations must be >= 0");
  check(convergence_eps > 0 && convergence_eps <= 1, "convergence_eps must be in (0, 1]");
  check(step_size_min >= 0, "step_size_min must be >= 0");
  check(lambda_initial >= 0 && lambda_success_fac > 0 && lambda_success_fac < 1 && lambda_fail_fac > 1,
        "need lambda_initial >= 0, 0 < lambda_success_fac < 1, lambda_fail_fac > 1");
  check(huber_d > 0, "huber_d must be > 0");
  check(max_diff_constant > 0 && max_diff_grad_mult >= 0, "max_diff_constant > 0, max_diff_grad_mult >= 0");
  check(min_good_per_all >= 0 && min_good_per_all <= 1 && min_good_per_good_bad >= 0 && min_good_per_good_bad <= 1 &&
            min_abs_good_per_all >= 0 && min_abs_good_per_all <= 1,
        "tracking quality ratios must be in [0, 1]");
  check(kf_dist_weight >= 0 && kf_usage_weight >= 0, "keyframe weights must be >= 0");
  check(min_num_mapped >= 0 && initialization_phase_count >= 0, "counts must be >= 0");
  check(relocalization_th > 0 && relocalization_th <= 1, "relocalization_th must be in (0, 1]");
  check(reactivation_max_pose_diff > 0, "reactivation_max_pose_diff must be > 0");
  check(max_var > 0 && var_random_init_initial > 0 && var_gt_init_initial > 0, "variances must be > 0");
  check(succ_var_inc_fac >= 1 && fail_var_inc_fac >= 1, "variance inflation factors must be >= 1");
  check(validity_counter_max >= 0 && validity_counter_max_variable >= 0 && validity_counter_inc >= 0 &&
            validity_counter_dec >= 0 && validity_counter_initial_observe >= 0,
        "validity counters must be >= 0");
  check(min_depth > 0, "min_depth must be > 0");
  check(min_epl_length_crop > 0 && max_epl_length_crop >= min_epl_length_crop && max_epl_length_crop <= 60,
        "need 0 < min_epl_length_crop <= max_epl_length_crop <= 60");
  check(gradient_sample_dist > 0 && sample_point_to_border >= 3,
        "gradient_sample_dist > 0, sample_point_to_border >= 3");
  check(max_error_stereo > 0 && min_distance_error_stereo >= 1, "max_error_stereo > 0, min_distance_error_stereo >= 1");
  check(stereo_epl_var_fac > 0, "stereo_epl_var_fac must be > 0");
  check(temporal_var_fac_measured >= 0 && std::isfinite(temporal_var_fac_measured),
        "temporal_var_fac_measured must be >= 0");
  check(depth_smoothing_factor > 0, "depth_smoothing_factor must be > 0");
  check(max_loop_closure_candidates >= 0 && loop_closure_strictness > 0 && close_candidate_dist2 > 0,
        "loop-closure parameters must be positive");
  check(constraint_search_level_fine >= 0 && constraint_search_level_coarse < kPyramidLevels &&
            constraint_search_level_fine <= constraint_search_level_coarse,
        "need 0 <= constraint_search_level_fine <= constraint_search_level_coarse < 5");
  check(constraint_window >= 0 && constraint_window_first >= 1,
        "constraint_window must be >= 0 and constraint_window_first >= 1");
  check(opt_iterations_per_run > 0 && final_opt_iterations >= 0 && opt_min_change > 0, "optimisation settings");
  check(mapping_queue_capacity > 0, "mapping_queue_capacity must be > 0");
  check(realtime_worker_nice >= 0 && realtime_worker_nice <= 19, "realtime_worker_nice must be in 0..19");
  check(realtime_boost_overdue_frames >= 0, "realtime_boost_overdue_frames must be >= 0");
  check(realtime_mapping_threads >= 0 && realtime_min_num_mapped >= 0,
        "realtime_mapping_threads and realtime_min_num_mapped must be >= 0");
  check(test_mapping_delay_ms >= 0, "test_mapping_delay_ms must be >= 0");
  check(health_min_inlier_share >= 0 && health_min_inlier_share <= 1 && health_min_depth_coverage >= 0 &&
            health_max_residual > 0 && health_max_depth_ratio_error > 0 && health_min_segment_frames >= 1 &&
            health_max_frame_gap >= 0 && health_max_keyframe_overdue_s > 0 && health_degraded_edge_weight > 0 &&
            health_degraded_edge_weight <= 1 && health_min_depth_check_share >= 0 && health_min_depth_check_share <= 1,
        "health thresholds: inlier share in [0, 1], coverage >= 0, residual and ratio error > 0, segment >= 1, "
        "degraded edge weight in (0, 1], depth check share in [0, 1]");
  check(relocalization_candidates_per_frame > 0, "relocalization_candidates_per_frame must be > 0");
  check(relocalization_max_jump_keyframes > 0 && relocalization_far_residual_factor > 0,
        "relocalization_max_jump_keyframes and relocalization_far_residual_factor must be > 0");
  check(cloud_min_near_support >= 0 && cloud_min_near_support <= 8, "cloud_min_near_support must be in [0, 8]");
  check(cloud_cut_first_n_kf >= 0 && cloud_voxel_size >= 0, "cloud settings must be >= 0");
}

Options ScaledToWidth(const Options& options, int width) {
  Options o = options;
  if (options.gradient_reference_width > 0 && width > 0) {
    const float k = static_cast<float>(options.gradient_reference_width) / static_cast<float>(width);
    o.min_use_grad = options.min_use_grad * k;
    o.min_epl_grad_squared = options.min_epl_grad_squared * k * k;
  }
  return o;
}

Options LoadOptions(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path))
    throw IoError(serdp::detail::Concat("lsdslam options file not found: ", path.string()));
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError(serdp::detail::Concat("cannot parse lsdslam options ", path.string(), ": ", e.err));
  }
  if (!fs.isOpened()) throw IoError(serdp::detail::Concat("cannot open lsdslam options file ", path.string()));
  Options o;
  std::set<std::string> known{"max_iterations"};
#define LSDSLAM_READ(name) \
  known.insert(#name);     \
  if (!fs[#name].empty()) ReadField(fs[#name], &o.name);
  LSDSLAM_OPTION_FIELDS(LSDSLAM_READ)
#undef LSDSLAM_READ
  const cv::FileNode its = fs["max_iterations"];
  if (!its.empty()) {
    if (!its.isSeq() || its.size() != kPyramidLevels)
      throw FormatError(
          serdp::detail::Concat(path.string(), ": max_iterations must be a sequence of ", kPyramidLevels, " ints"));
    for (int i = 0; i < kPyramidLevels; ++i) o.max_iterations[i] = static_cast<int>(its[i]);
  }
  for (const auto& node : fs.root())
    if (!known.count(node.name()))
      throw FormatError(serdp::detail::Concat(path.string(), ": unknown option '", node.name(), "'"));
  o.Validate();
  return o;
}

void SaveOptions(const std::filesystem::path& path, const Options& o) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw CantCreateError(serdp::detail::Concat("cannot write lsdslam options file ", path.string()));
#define LSDSLAM_WRITE(name) WriteField(fs, #name, o.name);
  LSDSLAM_OPTION_FIELDS(LSDSLAM_WRITE)
#undef LSDSLAM_WRITE
  fs << "max_iterations"
     << "[";
  for (int it : o.max_iterations) fs << it;
  fs << "]";
}

}  // namespace serdp::lsdslam
