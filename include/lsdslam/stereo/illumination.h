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
// mean_downsample k = 2 or 4: M from the k x k box mean of I, blurred by the sigma left after
// the box's and the bilinear upsampling's variance ((k^2 - 1) / 12 + k^2 / 6 px^2), upsampled
// bilinearly: an approximation (docs/lsdslam.md); 1 (or a size not divisible by k) = exact.
SlamImages NormalisedImages(const cv::Mat& grey8, double sigma, double blur_px, bool split, int mean_downsample = 1);

// The same (exact mean) with OpenCV matrix expressions, the earlier implementation: test oracle
// and benchmark peer; NormalisedImages with mean_downsample 1 is bit-identical to it.
SlamImages NormalisedImagesReference(const cv::Mat& grey8, double sigma, double blur_px, bool split);

}  // namespace serdp::lsdslam::stereo::detail
