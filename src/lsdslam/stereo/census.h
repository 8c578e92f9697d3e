#pragma once
// Census transform shared by the semi-dense matcher and the SGM matcher (internal header).
#include <opencv2/core.hpp>

namespace serdp::lsdslam::stereo::detail {

// Census window 9x7: 62 comparison bits fit one uint64; wide along the scanline where the
// disparity search runs.
constexpr int kCensusRx = 4, kCensusRy = 3;

// Bit strings (uint64 stored in a CV_64FC1 Mat) of the 9x7 neighbourhood compared with the
// centre; 0 within the window's margin of the border. Rows in parallel (TBB).
cv::Mat Census(const cv::Mat& grey);

}  // namespace serdp::lsdslam::stereo::detail
