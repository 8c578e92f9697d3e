#pragma once
// The stereo SLAM's image normalisation (StereoSlamOptions::illumination_sigma_px,
// tracking_blur_px): float 0..255 images, each divided by its local mean. Exposed for the
// benchmark and the tests; StereoSlam is the user.
#include <opencv2/core/mat.hpp>

namespace serdp::lsdslam::stereo::detail {

// `mapping`: the image for the mapping; `tracking`: the tracking's own (empty = `mapping`).
struct SlamImages {
  cv::Mat mapping, tracking;
};

// With I = grey8 (8-bit) as float, M = I blurred by sigma and B = I blurred by blur_px (both
// Gaussian, reflected border): min(100 B / (M + 1), 255). `split`: the mapping gets B = I and
// the tracking the blurred one; else the blurred one serves both. sigma <= 0: no division;
// sigma <= 0 and blur_px <= 0: grey8 itself. One fused pass per output; scratch reused per thread.
SlamImages NormalisedImages(const cv::Mat& grey8, double sigma, double blur_px, bool split);

// The same with OpenCV matrix expressions (the earlier implementation): test oracle and
// benchmark peer; bit-identical output.
SlamImages NormalisedImagesReference(const cv::Mat& grey8, double sigma, double blur_px, bool split);

}  // namespace serdp::lsdslam::stereo::detail
