#pragma once
// Shared loading helpers for the stereo tests.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace serdp::lsdslam::stereo::testing {

inline cv::Mat Grey(const std::filesystem::path& p) { return cv::imread(p.string(), cv::IMREAD_GRAYSCALE); }

// Middlebury PNG ground truth: d = value / scale, 0 = unknown (kept as 0).
inline cv::Mat GroundTruth(const std::filesystem::path& p, double scale) {
  cv::Mat raw = cv::imread(p.string(), cv::IMREAD_UNCHANGED), gt;
  raw.convertTo(gt, CV_32F, 1.0 / scale);
  return gt;
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace serdp::lsdslam::stereo::testing
