#pragma once
// Sparse metric stereo features of a rectified pair (corners matched along the row, so each one
// is a 3D point in the left camera) and the relative SE(3) between two such sets, built as a
// keyframe-to-keyframe constraint for the cad scene (issue 16 item 3). Harness code, not in the library: on
// cad these relative poses are worse than the direct tracking's and short as well
// (docs/lsdslam.md, "Third pass on cad"; harness tests/stereo/cad_features_test.cpp).
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

#include "lsdslam/lie.h"

namespace serdp::lsdslam::stereo {

struct StereoFeatureOptions {
  int max_corners = 400;
  double corner_quality = 0.01;   // cv::goodFeaturesToTrack qualityLevel
  double min_distance_px = 4;     // between corners, per 320 px of width
  double corner_window_px = 4;    // cv::cornerSubPix half window, per 320 px
  int patch_radius = 4;           // NCC patch (2r + 1)^2
  double stereo_max_dy_px = 1.0;  // |y_left - y_right| of a stereo pair (rectified)
  // The right x from the left patch slid along the row (parabola peak), not the right corner's.
  bool row_subpixel = true;
  double min_ncc = 0.5;         // stereo and temporal patch agreement
  double min_ncc_margin = 0;    // best - second best among the candidates
  double search_radius_px = 8;  // temporal: around the prior's prediction, per 320 px
  // Temporal: a's corners tracked into b by pyramidal Lucas-Kanade from the prior's prediction
  // (forward-backward within 0.5 px; b's right x by the row match), instead of matched to b's
  // own corners by NCC.
  bool temporal_klt = false;
  double inlier_px = 2.0;  // each of (x_left, y, x_right) after the fit
  int min_inliers = 8;
};

struct StereoFeatures {
  std::vector<Eigen::Vector3d> xyr;       // x_left, y, x_right (rectified pixels)
  std::vector<Eigen::Vector3d> p;         // the 3D point in the rectified left camera (m)
  std::vector<std::vector<float>> patch;  // zero-mean, unit-norm left patch
  cv::Mat left, right;                    // the float images (temporal tracking)
  size_t size() const { return p.size(); }
};

struct StereoGeometry {
  double f = 0, cx = 0, cy = 0, baseline = 0;
  int max_disparity = 0;
};

// 8-bit or float rectified images of the same size.
StereoFeatures ExtractStereoFeatures(const cv::Mat& left, const cv::Mat& right, const StereoGeometry& g,
                                     const StereoFeatureOptions& o);

struct FeatureRelativePose {
  bool ok = false;
  SE3 b_from_a;  // maps a's points into b's camera
  int matches = 0, inliers = 0;
  double rms_px = 0;                        // of the inliers' residuals (x_left, y, x_right, both directions)
  Matrix6d information = Matrix6d::Zero();  // J^T J / sigma^2, left perturbation [v w] of b_from_a
};

// a, b: the two keyframes' features; prior: b_from_a from the tracking (it seeds the matching).
FeatureRelativePose EstimateRelativePose(const StereoFeatures& a, const StereoFeatures& b, const StereoGeometry& g,
                                         const SE3& prior, const StereoFeatureOptions& o);

}  // namespace serdp::lsdslam::stereo
