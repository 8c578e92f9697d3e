#pragma once
// Disparity -> inverse depth with a physically derived variance, the way stereo enters the
// LSD-SLAM depth filter as a measurement (not an overwrite): rho = (d - doffs) / (f B), so
// sigma_rho = sigma_d / (f B), independent of depth; low-confidence pixels get the variance
// inflated by 1 / confidence^2. (The original stereo fork used a fixed 0.125, about 3000x too
// pessimistic at 1 m; see docs/stereo.md.)
#include <opencv2/core.hpp>

#include "lsdslam/stereo/disparity.h"

namespace serdp::lsdslam::stereo {

struct StereoDepthModel {
  double focal_px = 0;           // rectified focal length
  double baseline_m = 0;         // rectified baseline
  double doffs_px = 0;           // cx_right - cx_left (0 after CALIB_ZERO_DISPARITY rectification)
  double sigma_d_px = 0.5;       // disparity noise of a fully confident match
  double min_confidence = 0.05;  // confidence floor, bounds the inflation at 1/min^2
  void Validate() const;
  double SigmaInverseDepth(float confidence) const;
};

struct InverseDepthMap {
  cv::Mat idepth;    // CV_32F, 1/m, NaN where no measurement (or d <= doffs)
  cv::Mat variance;  // CV_32F, (1/m)^2, NaN where no measurement
};

// Where the disparity map carries a per-pixel sigma (the dense matcher), sigma_rho =
// sigma / (f B); elsewhere the model's sigma_d_px inflated by the confidence.
InverseDepthMap DisparityToInverseDepth(const DisparityMap& disparity, const StereoDepthModel& model);

}  // namespace serdp::lsdslam::stereo
