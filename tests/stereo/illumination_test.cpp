// The stereo SLAM's image normalisation: the fused pass equals the OpenCV-expression reference
// bit for bit, and it removes a smooth illumination gain.
#include "lsdslam/stereo/illumination.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>

namespace serdp::lsdslam::stereo::detail {
namespace {

// A textured image under an illumination gain growing left to right from 0.25 to 1.
cv::Mat Textured(int w, int h, double gain_min = 0.25) {
  cv::Mat img(h, w, CV_8U);
  cv::RNG rng(7);
  cv::Mat noise(h, w, CV_32F);
  rng.fill(noise, cv::RNG::UNIFORM, 0.f, 255.f);
  cv::GaussianBlur(noise, noise, cv::Size(), 1.5);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double gain = gain_min + (1.0 - gain_min) * x / (w - 1);
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(gain * (120.0 + 3.0 * (noise.at<float>(y, x) - 127.5)));
    }
  return img;
}

bool BitEqual(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

TEST(Illumination, FusedEqualsReferenceBitForBit) {
  // Odd width: the 4-wide loop's tail; two sizes in turn: the per-thread scratch is resized.
  for (const cv::Size size : {cv::Size(643, 97), cv::Size(320, 240), cv::Size(643, 97)}) {
    const cv::Mat img = Textured(size.width, size.height);
    for (const bool split : {false, true})
      for (const double sigma : {0.0, 8.0})
        for (const double blur : {0.0, 2.0}) {
          SCOPED_TRACE(::testing::Message() << size << " split " << split << " sigma " << sigma << " blur " << blur);
          const SlamImages a = NormalisedImages(img, sigma, blur, split);
          const SlamImages b = NormalisedImagesReference(img, sigma, blur, split);
          EXPECT_TRUE(BitEqual(a.mapping, b.mapping));
          EXPECT_TRUE(BitEqual(a.tracking, b.tracking));
          EXPECT_EQ(a.tracking.empty(), !(split && blur > 0));
        }
  }
}

double MaxRelativeDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d = cv::abs(a - b) / (cv::abs(b) + 1.f);
  double mn = 0, mx = 0;
  cv::minMaxLoc(d, &mn, &mx);
  return mx;
}

TEST(Illumination, DownsampledMeanIsCloseToTheExactOne) {
  const cv::Mat img = Textured(640, 480);
  const cv::Mat exact = NormalisedImagesReference(img, 8.0, 2.0, false).mapping;
  const double d2 = MaxRelativeDifference(NormalisedImages(img, 8.0, 2.0, false, 2).mapping, exact);
  const double d4 = MaxRelativeDifference(NormalisedImages(img, 8.0, 2.0, false, 4).mapping, exact);
  EXPECT_GT(d2, 0.0);  // the reduced path ran
  EXPECT_LT(d2, 0.005);
  EXPECT_LT(d4, 0.02);
  // A size the factor does not divide: the exact mean.
  const cv::Mat odd = Textured(643, 97);
  EXPECT_TRUE(BitEqual(NormalisedImages(odd, 8.0, 2.0, false, 2).mapping,
                       NormalisedImagesReference(odd, 8.0, 2.0, false).mapping));
}

TEST(Illumination, OutputsAreNotSharedAcrossCalls) {
  const cv::Mat img = Textured(320, 240);
  const SlamImages first = NormalisedImages(img, 8.0, 2.0, true);
  const cv::Mat keep = first.tracking.clone();
  NormalisedImages(Textured(320, 240, 0.9), 8.0, 2.0, true);  // reuses the scratch
  EXPECT_TRUE(BitEqual(first.tracking, keep));
}

TEST(Illumination, RemovesASmoothGain) {
  // Dark (gain 0.25) and bright (gain 1) sides: raw contrast differs ~3x, normalised within 25 %.
  const cv::Mat img = Textured(640, 480);
  const cv::Mat n = NormalisedImages(img, 8.0, 0.0, false).mapping;
  cv::Mat raw;
  img.convertTo(raw, CV_32F);
  cv::Scalar dark_sd, bright_sd, m0;
  cv::meanStdDev(raw(cv::Rect(20, 100, 80, 280)), m0, dark_sd);
  cv::meanStdDev(raw(cv::Rect(540, 100, 80, 280)), m0, bright_sd);
  EXPECT_GT(bright_sd[0] / dark_sd[0], 2.5);
  cv::Scalar n_dark_mean, n_dark_sd, n_bright_mean, n_bright_sd;
  cv::meanStdDev(n(cv::Rect(20, 100, 80, 280)), n_dark_mean, n_dark_sd);
  cv::meanStdDev(n(cv::Rect(540, 100, 80, 280)), n_bright_mean, n_bright_sd);
  EXPECT_NEAR(n_dark_sd[0] / n_bright_sd[0], 1.0, 0.25);
  EXPECT_NEAR(n_bright_mean[0], 100.0, 15.0);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo::detail
