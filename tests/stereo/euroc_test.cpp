// EuRoC V1_01 micro clip (stationary vehicle): rectification from sensor.yaml, metric depth.
#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>

#include "core/calibration_io.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/rectifier.h"
#include "stereo_test_util.h"
#include "test_util.h"

namespace serdp::lsdslam::stereo {
namespace {

using testing::Grey;
using testing::Median;

std::filesystem::path Mav0() { return serdp::test::SharedDataDir() / "euroc-v101-micro" / "mav0"; }

std::vector<std::string> Frames() {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(Mav0() / "cam0" / "data"))
    if (std::filesystem::exists(Mav0() / "cam1" / "data" / e.path().filename()))
      names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

struct Rectified {
  cv::Mat left, right;
};

Rectified Load(const StereoRectifier& r, const std::string& name) {
  Rectified out;
  r.Rectify(Grey(Mav0() / "cam0" / "data" / name), Grey(Mav0() / "cam1" / "data" / name), &out.left, &out.right);
  return out;
}

std::vector<double> Depths(const DisparityMap& m, double fb) {
  std::vector<double> z;
  for (int y = 0; y < m.disparity.rows; ++y)
    for (int x = 0; x < m.disparity.cols; ++x) {
      const float d = m.disparity.at<float>(y, x);
      if (std::isfinite(d) && d > 0) z.push_back(fb / d);
    }
  return z;
}

TEST(Euroc, CalibrationFromSensorYaml) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam1/sensor.yaml");
  const auto c = LoadStereoCalibration(Mav0().string());
  EXPECT_NEAR(c.left.fx, 458.654, 1e-9);
  EXPECT_NEAR(c.left.cy, 248.375, 1e-9);
  EXPECT_EQ(c.left.width, 752);
  EXPECT_NEAR(c.left.dist[0], -0.28340811, 1e-12);
  // Right camera about 11 cm to the right of the left one (X_right = R X_left + T), nearly
  // parallel (0.8 deg).
  EXPECT_NEAR(c.Baseline(), 0.110, 0.002);
  EXPECT_LT(c.T.x(), -0.105);
  EXPECT_LT(Eigen::AngleAxisd(c.R).angle(), 0.02);
  // The same from the cam0/sensor.yaml path.
  const auto c2 = LoadStereoCalibration((Mav0() / "cam0" / "sensor.yaml").string());
  EXPECT_LT((c2.T - c.T).norm(), 1e-15);
}

TEST(Euroc, RectifiedRowsAlignAndDepthIsMetric) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam1/sensor.yaml");
  const StereoRectifier rect(LoadStereoCalibration(Mav0().string()));
  const auto& g = rect.Geometry();
  EXPECT_NEAR(g.baseline, 0.110, 0.002);
  EXPECT_GT(g.f, 380);
  EXPECT_LT(g.f, 470);
  const auto names = Frames();
  ASSERT_GE(names.size(), 90u);
  const auto im = Load(rect, names.front());

  // Independent check with ORB features: after rectification matches lie on the same row.
  auto orb = cv::ORB::create(1500);
  std::vector<cv::KeyPoint> kl, kr;
  cv::Mat dl, dr;
  orb->detectAndCompute(im.left, cv::noArray(), kl, dl);
  orb->detectAndCompute(im.right, cv::noArray(), kr, dr);
  cv::BFMatcher bf(cv::NORM_HAMMING, true);
  std::vector<cv::DMatch> matches;
  bf.match(dl, dr, matches);
  std::vector<double> dy, z_orb;
  for (const auto& m : matches) {
    if (m.distance > 40) continue;
    const auto pl = kl[static_cast<size_t>(m.queryIdx)].pt, pr = kr[static_cast<size_t>(m.trainIdx)].pt;
    dy.push_back(std::abs(pl.y - pr.y));
    if (std::abs(pl.y - pr.y) < 1.5 && pl.x - pr.x > 1) z_orb.push_back(g.FocalBaseline() / (pl.x - pr.x));
  }
  ASSERT_GT(dy.size(), 100u);
  const double med_dy = Median(dy);
  EXPECT_LT(med_dy, 0.5) << "rectified rows do not align";

  // Dense matchers: metric depth of a room, consistent with the ORB features.
  MatcherOptions mo;
  mo.max_disparity = 64;
  const auto serdp = ComputeSerdpDisparity(im.left, im.right, mo);
  SgbmOptions so;
  so.max_disparity = 64;
  const auto sgbm = ComputeSgbmDisparity(im.left, im.right, so);
  const double z_serdp = Median(Depths(serdp, g.FocalBaseline()));
  const double z_sgbm = Median(Depths(sgbm, g.FocalBaseline()));
  const double z_feat = Median(z_orb);
  std::printf("median |dy| %.3f px; median depth serdp %.3f m, sgbm %.3f m, ORB %.3f m; density %.3f\n", med_dy,
              z_serdp, z_sgbm, z_feat, serdp.Density());
  EXPECT_GT(z_serdp, 1.0);
  EXPECT_LT(z_serdp, 6.0);
  EXPECT_NEAR(z_serdp / z_feat, 1.0, 0.2);  // different pixel sets (corners vs edges)
  EXPECT_NEAR(z_serdp / z_sgbm, 1.0, 0.05);
  EXPECT_GT(serdp.Density(), 0.05);

  // Inverse depth: rho = d / (f B), sigma = 0.5 px / (f B) / confidence.
  StereoDepthModel model;
  model.focal_px = g.f;
  model.baseline_m = g.baseline;
  const auto inv = DisparityToInverseDepth(serdp, model);
  std::vector<double> rho;
  for (int y = 0; y < inv.idepth.rows; ++y)
    for (int x = 0; x < inv.idepth.cols; ++x) {
      const float r = inv.idepth.at<float>(y, x);
      if (!std::isfinite(r)) continue;
      rho.push_back(r);
      const double s = 0.5 / g.FocalBaseline() / std::max(0.05f, serdp.confidence.at<float>(y, x));
      ASSERT_NEAR(inv.variance.at<float>(y, x), s * s, 1e-6 * s * s);
    }
  EXPECT_NEAR(Median(rho) * z_serdp, 1.0, 0.01);
}

// The vehicle does not move (< 2.2 mm): the disparities of the first and the last frame agree
// to the matcher's noise. The median |difference| of two independent noisy estimates is about
// 0.95 sigma_d, so this also checks the sigma_d = 0.5 px of the depth model.
TEST(Euroc, StationaryDisparityIsStable) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam1/sensor.yaml");
  const StereoRectifier rect(LoadStereoCalibration(Mav0().string()));
  const auto names = Frames();
  MatcherOptions mo;
  mo.max_disparity = 64;
  const auto fa = Load(rect, names.front()), fb = Load(rect, names.back());
  const auto a = ComputeSerdpDisparity(fa.left, fa.right, mo);
  const auto b = ComputeSerdpDisparity(fb.left, fb.right, mo);
  std::vector<double> diff;
  for (int y = 0; y < a.disparity.rows; ++y)
    for (int x = 0; x < a.disparity.cols; ++x) {
      const float da = a.disparity.at<float>(y, x), db = b.disparity.at<float>(y, x);
      if (std::isfinite(da) && std::isfinite(db)) diff.push_back(std::abs(da - db));
    }
  ASSERT_GT(diff.size(), 5000u);
  const double med = Median(diff);
  size_t far = 0;
  for (double d : diff) far += d > 2.0;
  std::printf("first vs last frame: %zu common pixels, median |dd| %.3f px, %.2f %% > 2 px\n", diff.size(), med,
              100.0 * static_cast<double>(far) / static_cast<double>(diff.size()));
  EXPECT_LT(med, 0.25);                                                          // measured 0.15 px
  EXPECT_LT(static_cast<double>(far) / static_cast<double>(diff.size()), 0.04);  // measured 2.3 %
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
