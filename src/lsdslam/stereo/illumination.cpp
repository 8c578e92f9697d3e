#include "lsdslam/stereo/illumination.h"

#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace serdp::lsdslam::stereo::detail {
namespace {

// min(100 img / (mean + 1), 255), 4 pixels at a time: the float operations of OpenCV's
// `img / (mean + 1) * 100` (a divide with scale 100: (100 a) / b) and cv::min.
cv::Mat Normalise(const cv::Mat& img, const cv::Mat& mean) {
  using A4 = Eigen::Array4f;
  cv::Mat out(img.size(), CV_32F);
  for (int y = 0; y < img.rows; ++y) {
    const float* a = img.ptr<float>(y);
    const float* m = mean.ptr<float>(y);
    float* o = out.ptr<float>(y);
    int x = 0;
    for (; x + 4 <= img.cols; x += 4) {
      const A4 va = Eigen::Map<const A4>(a + x), vm = Eigen::Map<const A4>(m + x);
      Eigen::Map<A4>(o + x) = (100.f * va / (vm + 1.f)).min(255.f);
    }
    for (; x < img.cols; ++x) o[x] = std::min(100.f * a[x] / (m[x] + 1.f), 255.f);
  }
  return out;
}

}  // namespace

SlamImages NormalisedImages(const cv::Mat& grey8, double sigma, double blur_px, bool split, int mean_downsample) {
  SlamImages out;
  if (sigma <= 0 && blur_px <= 0) {
    out.mapping = grey8;
    return out;
  }
  thread_local cv::Mat f, mean, blurred, small, small_mean;  // no per-frame allocation but the outputs
  grey8.convertTo(f, CV_32F);
  const int k = mean_downsample;
  if (sigma > 0 && k > 1 && f.cols % k == 0 && f.rows % k == 0) {
    const double rest = sigma * sigma - (k * k - 1) / 12.0 - k * k / 6.0;
    const double s = std::sqrt(std::max(rest, 0.25)) / k;
    cv::resize(f, small, cv::Size(f.cols / k, f.rows / k), 0, 0, cv::INTER_AREA);
    cv::GaussianBlur(small, small_mean, cv::Size(), s, s, cv::BORDER_REFLECT);
    cv::resize(small_mean, mean, f.size(), 0, 0, cv::INTER_LINEAR);
  } else if (sigma > 0) {
    cv::GaussianBlur(f, mean, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
  }
  auto normalise = [&](const cv::Mat& img) { return sigma > 0 ? Normalise(img, mean) : img.clone(); };
  if (blur_px <= 0) {
    out.mapping = normalise(f);
    return out;
  }
  cv::GaussianBlur(f, blurred, cv::Size(), blur_px, blur_px, cv::BORDER_REFLECT);
  if (split) out.mapping = normalise(f);
  (split ? out.tracking : out.mapping) = normalise(blurred);
  return out;
}

SlamImages NormalisedImagesReference(const cv::Mat& grey8, double sigma, double blur_px, bool split) {
  SlamImages out;
  if (sigma <= 0 && blur_px <= 0) {
    out.mapping = grey8;
    return out;
  }
  cv::Mat f, mean;
  grey8.convertTo(f, CV_32F);
  if (sigma > 0) {
    cv::GaussianBlur(f, mean, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
    mean += 1.0f;
  }
  auto normalise = [&](const cv::Mat& img) {
    if (mean.empty()) return img;
    cv::Mat n = img / mean * 100.0f;
    cv::min(n, 255.0f, n);
    return n;
  };
  if (blur_px <= 0) {
    out.mapping = normalise(f);
    return out;
  }
  cv::Mat blurred;
  cv::GaussianBlur(f, blurred, cv::Size(), blur_px, blur_px, cv::BORDER_REFLECT);
  if (split) out.mapping = normalise(f);
  (split ? out.tracking : out.mapping) = normalise(blurred);
  return out;
}

}  // namespace serdp::lsdslam::stereo::detail
