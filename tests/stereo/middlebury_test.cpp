// Accuracy and density of serdp's semi-dense matcher and of the SGBM baseline on Middlebury.
// Bounds are the values measured at commit time plus a small margin (docs/stereo.md):
//                    bad-2 (of matched px)   density
//   cone   serdp     4.84 %                  39.1 %
//   cone   SGBM      4.53 %                  81.2 %
//   Cloth3 serdp     1.24 %                  45.6 %
//   Cloth3 SGBM      1.33 %                  78.7 %
// The dense SGM matcher is bounded by SGBM_3WAY computed in the same test (measured: cone 2.42 %
// at 82.9 % of the GT pixels, Cloth3 0.80 % at 86.2 %).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/sgm.h"
#include "stereo_test_util.h"
#include "test_util.h"

namespace serdp::lsdslam::stereo {
namespace {

using testing::Grey;
using testing::GroundTruth;

struct Case {
  const char* left;
  const char* right;
  const char* gt;
  double gt_scale;
  int max_disp;
};

const Case kCone{"middlebury/cone/im2.png", "middlebury/cone/im6.png", "middlebury/cone/disp2.png", 4.0, 64};
const Case kCloth{"middlebury/Cloth3/view1.png", "middlebury/Cloth3/view5.png", "middlebury/Cloth3/disp1.png", 2.0,
                  128};

struct Loaded {
  cv::Mat left, right, gt;
};

Loaded Load(const Case& c) {
  const auto dir = serdp::test::SharedDataDir();
  return {Grey(dir / c.left), Grey(dir / c.right), GroundTruth(dir / c.gt, c.gt_scale)};
}

DisparityScore RunSerdp(const Case& c) {
  const auto d = Load(c);
  MatcherOptions o;
  o.max_disparity = c.max_disp;
  return ScoreDisparity(ComputeSerdpDisparity(d.left, d.right, o).disparity, d.gt);
}

DisparityScore RunSgbm(const Case& c) {
  const auto d = Load(c);
  SgbmOptions o;
  o.max_disparity = c.max_disp;
  return ScoreDisparity(ComputeSgbmDisparity(d.left, d.right, o).disparity, d.gt);
}

TEST(Middlebury, ConeSerdp) {
  SERDP_REQUIRE_SHARED(kCone.gt);
  const auto s = RunSerdp(kCone);
  EXPECT_LT(s.bad2, 0.058);
  EXPECT_LT(s.bad1, 0.070);
  EXPECT_GT(s.density, 0.37);
}

TEST(Middlebury, ConeSgbm) {
  SERDP_REQUIRE_SHARED(kCone.gt);
  const auto s = RunSgbm(kCone);
  EXPECT_LT(s.bad2, 0.055);
  EXPECT_GT(s.density, 0.78);
}

TEST(Middlebury, Cloth3Serdp) {
  SERDP_REQUIRE_SHARED(kCloth.gt);
  const auto s = RunSerdp(kCloth);
  EXPECT_LT(s.bad2, 0.016);
  EXPECT_GT(s.density, 0.43);
}

TEST(Middlebury, Cloth3Sgbm) {
  SERDP_REQUIRE_SHARED(kCloth.gt);
  const auto s = RunSgbm(kCloth);
  EXPECT_LT(s.bad2, 0.020);
  EXPECT_GT(s.density, 0.75);
}

// Issue 16 item 2: the dense matcher (the depth the map can trust) against OpenCV SGBM_3WAY
// with the settings (block 5, P1 8*25, P2 32*25, uniqueness 10, speckle 100 / 2,
// disp12MaxDiff 1, the same range), both computed here on the same pair: bad-2 among matched
// pixels no worse than SGBM's, at least half of the pixels with ground truth matched. Missing
// data fails (never skips): the bound is the point of the test.
void DenseVersusSgbm(const Case& c) {
  const auto dir = serdp::test::SharedDataDir();
  ASSERT_FALSE(dir.empty()) << "../shared/data not found (set SERDP_SHARED_DIR)";
  ASSERT_TRUE(std::filesystem::exists(dir / c.gt)) << "missing " << (dir / c.gt);
  const auto d = Load(c);
  SgbmOptions so;
  so.max_disparity = c.max_disp;
  SgmOptions go;
  go.max_disparity = c.max_disp;
  const auto sgbm = ScoreDisparity(ComputeSgbmDisparity(d.left, d.right, so).disparity, d.gt);
  const auto dense = ScoreDisparity(ComputeSgmDisparity(d.left, d.right, go).disparity, d.gt);
  std::printf("%s: dense bad1 %.4f bad2 %.4f gt_coverage %.3f | SGBM_3WAY bad1 %.4f bad2 %.4f gt_coverage %.3f\n",
              c.left, dense.bad1, dense.bad2, dense.gt_coverage, sgbm.bad1, sgbm.bad2, sgbm.gt_coverage);
  ASSERT_GT(sgbm.evaluated, 10000u);
  EXPECT_LE(dense.bad2, sgbm.bad2);
  EXPECT_GE(dense.gt_coverage, 0.5);
}

TEST(Middlebury, ConeDenseAtLeastAsGoodAsSgbm) { DenseVersusSgbm(kCone); }
TEST(Middlebury, Cloth3DenseAtLeastAsGoodAsSgbm) { DenseVersusSgbm(kCloth); }

// The SSE2 and AVX2 kernels compute the same sums, so the same disparities, in every path mode.
TEST(Sgm, Sse2AndAvx2Agree) {
  SERDP_REQUIRE_SHARED(kCone.gt);
  if (!SgmUsesAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the SSE2 kernels can run";
  const auto d = Load(kCone);
  for (int paths : {3, 4, 8}) {
    SgmOptions o;
    o.max_disparity = kCone.max_disp;
    o.paths = paths;
    const cv::Mat a = ComputeSgmDisparity(d.left, d.right, o).disparity;
    setenv("SERDP_SGM_NO_AVX2", "1", 1);
    const cv::Mat b = ComputeSgmDisparity(d.left, d.right, o).disparity;
    unsetenv("SERDP_SGM_NO_AVX2");
    ASSERT_GT(ScoreDisparity(a, d.gt).gt_coverage, 0.5) << paths;
    int differ = 0;
    for (int y = 0; y < a.rows; ++y)
      for (int x = 0; x < a.cols; ++x) {
        const float p = a.at<float>(y, x), q = b.at<float>(y, x);
        differ += !(p == q || (std::isnan(p) && std::isnan(q)));
      }
    EXPECT_EQ(differ, 0) << paths << " paths";
  }
}

TEST(Sgm, RejectsBadInput) {
  cv::Mat a(40, 200, CV_8U, cv::Scalar(0)), b(41, 200, CV_8U, cv::Scalar(0));
  EXPECT_THROW(ComputeSgmDisparity(a, b), InvalidArgument);
  EXPECT_THROW(ComputeSgmDisparity(cv::Mat(), a), InvalidArgument);
  SgmOptions o;
  o.max_disparity = 195;  // wider than the 200 px pair allows with the census margin (nd + 10)
  EXPECT_THROW(ComputeSgmDisparity(a, a, o), InvalidArgument);
  o = {};
  o.p2 = o.p1 - 1;
  EXPECT_THROW(o.Validate(), InvalidArgument);
}

// Wide ranges are searched coarse-to-fine (MatcherOptions::coarse_to_fine_above). Forced on
// for the given pairs it must stay about as accurate and dense as the full search.
TEST(Middlebury, CoarseToFineKeepsAccuracy) {
  for (const Case& c : {kCone, kCloth}) {
    SERDP_REQUIRE_SHARED(c.gt);
    const auto d = Load(c);
    MatcherOptions full;
    full.max_disparity = c.max_disp;
    full.coarse_to_fine_above = 0;
    MatcherOptions ctf = full;
    ctf.coarse_to_fine_above = 8;
    const auto a = ScoreDisparity(ComputeSerdpDisparity(d.left, d.right, full).disparity, d.gt);
    const auto b = ScoreDisparity(ComputeSerdpDisparity(d.left, d.right, ctf).disparity, d.gt);
    SCOPED_TRACE(c.left);
    ASSERT_GT(a.evaluated, 10000u);
    ASSERT_GT(b.evaluated, 10000u);
    std::printf("%s: full bad2 %.4f density %.3f | coarse-to-fine bad2 %.4f density %.3f\n", c.left, a.bad2, a.density,
                b.bad2, b.density);
    // Measured: cone 0.0484 / 0.391 full, 0.0458 / 0.393 coarse-to-fine; Cloth3 0.0124 / 0.456,
    // 0.0140 / 0.463.
    EXPECT_LT(b.bad2, a.bad2 + 0.003);
    EXPECT_GT(b.density, 0.97 * a.density);
  }
}

// The confidence must mean something: confident matches are more often right, and only
// pixels with enough gradient are matched.
TEST(Middlebury, ConfidenceRanksErrors) {
  SERDP_REQUIRE_SHARED(kCone.gt);
  const auto d = Load(kCone);
  MatcherOptions o;
  o.max_disparity = kCone.max_disp;
  const auto m = ComputeSerdpDisparity(d.left, d.right, o);
  size_t hi = 0, hi_bad = 0, lo = 0, lo_bad = 0, weak_gradient = 0;
  for (int y = 1; y < d.gt.rows - 1; ++y)
    for (int x = 1; x < d.gt.cols - 1; ++x) {
      const float disp = m.disparity.at<float>(y, x), g = d.gt.at<float>(y, x);
      if (!std::isfinite(disp)) {
        EXPECT_EQ(m.confidence.at<float>(y, x), 0.0f);
        continue;
      }
      const float gx = d.left.at<uchar>(y, x + 1) - d.left.at<uchar>(y, x - 1);
      const float gy = d.left.at<uchar>(y + 1, x) - d.left.at<uchar>(y - 1, x);
      weak_gradient += std::sqrt(gx * gx + gy * gy) / 2 < o.min_gradient;
      if (!(g > 0)) continue;
      const bool bad = std::abs(disp - g) > 2;
      if (m.confidence.at<float>(y, x) >= 0.75f)
        ++hi, hi_bad += bad;
      else
        ++lo, lo_bad += bad;
    }
  EXPECT_EQ(weak_gradient, 0u);
  ASSERT_GT(hi, 1000u);
  ASSERT_GT(lo, 1000u);
  const double hi_rate = static_cast<double>(hi_bad) / hi, lo_rate = static_cast<double>(lo_bad) / lo;
  EXPECT_LT(hi_rate, 0.7 * lo_rate) << "high-confidence bad-2 " << hi_rate << " vs low " << lo_rate;
}

TEST(Matcher, RejectsBadInput) {
  cv::Mat a(20, 30, CV_8U, cv::Scalar(0)), b(21, 30, CV_8U, cv::Scalar(0));
  EXPECT_THROW(ComputeSerdpDisparity(a, b), InvalidArgument);
  EXPECT_THROW(ComputeSerdpDisparity(cv::Mat(), a), InvalidArgument);
  MatcherOptions o;
  o.max_disparity = 2;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  cv::Mat f(20, 30, CV_32F, cv::Scalar(0));
  EXPECT_THROW(ComputeSerdpDisparity(f, f), InvalidArgument);
  // A flat image has no gradient: nothing is matched, nothing is invented.
  const auto m = ComputeSerdpDisparity(a, a);
  EXPECT_EQ(m.Density(), 0.0);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
