// PFM round trip and byte layout; stereo calibration loaders; the depth error model; the tool.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>

#include "core/calibration_io.h"
#include "core/error.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/pfm.h"
#include "lsdslam/stereo/rectifier.h"
#include "test_util.h"

namespace serdp::lsdslam::stereo {
namespace {

using test::ReadAll;

TEST(Pfm, RoundTripAndOrientation) {
  cv::Mat img(3, 4, CV_32F);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) img.at<float>(y, x) = static_cast<float>(10 * y + x) + 0.25f;
  img.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();
  const auto path = serdp::test::TempDir("pfm") / "a.pfm";
  WritePfm(path, img);
  const std::string bytes = ReadAll(path);
  const std::string header = "Pf\n4 3\n-1.0\n";
  ASSERT_EQ(bytes.size(), header.size() + 3 * 4 * 4);
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  // Rows are stored bottom to top, little-endian: the first float is the bottom-left pixel.
  float first, last;
  std::memcpy(&first, bytes.data() + header.size(), 4);
  std::memcpy(&last, bytes.data() + bytes.size() - 4, 4);
  EXPECT_EQ(first, 20.25f);
  EXPECT_EQ(last, 3.25f);  // top-right
  const cv::Mat back = ReadPfm(path);
  ASSERT_EQ(back.size(), img.size());
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) {
      if (y == 0 && x == 1) {
        EXPECT_TRUE(std::isinf(back.at<float>(y, x)));  // "no match" is written as +inf
        continue;
      }
      EXPECT_EQ(back.at<float>(y, x), img.at<float>(y, x));
    }
}

TEST(Pfm, BigEndianAndErrors) {
  const auto dir = serdp::test::TempDir("pfm_be");
  {
    std::ofstream f(dir / "be.pfm", std::ios::binary);
    f << "Pf\n2 1\n1.0\n";
    const float v[2] = {1.5f, -2.0f};
    for (float x : v) {
      unsigned char b[4];
      std::memcpy(b, &x, 4);
      for (int k = 3; k >= 0; --k) f.put(static_cast<char>(b[k]));
    }
  }
  const cv::Mat be = ReadPfm(dir / "be.pfm");
  EXPECT_EQ(be.at<float>(0, 0), 1.5f);
  EXPECT_EQ(be.at<float>(0, 1), -2.0f);
  {
    std::ofstream f(dir / "short.pfm", std::ios::binary);
    f << "Pf\n2 2\n-1.0\n1234";
  }
  EXPECT_THROW(ReadPfm(dir / "short.pfm"), FormatError);
  {
    std::ofstream f(dir / "colour.pfm", std::ios::binary);
    f << "PF\n1 1\n-1.0\n000000000000";
  }
  EXPECT_THROW(ReadPfm(dir / "colour.pfm"), FormatError);
  EXPECT_THROW(ReadPfm(dir / "missing.pfm"), IoError);
  EXPECT_THROW(WritePfm(dir / "x.pfm", cv::Mat(2, 2, CV_8U)), InvalidArgument);
}

StereoCalibration Rig() {
  StereoCalibration c;
  for (auto* cam : {&c.left, &c.right}) {
    cam->width = 640, cam->height = 480;
    cam->fx = 800, cam->fy = 802, cam->cx = 320, cam->cy = 240;
    cam->dist = {-0.1, 0.02, 0.0005, -0.0003, 0};
  }
  c.right.cx = 331;
  c.R = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0.1).normalized()).toRotationMatrix();
  c.T = Eigen::Vector3d(-0.12, 0.002, 0.001);
  return c;
}

TEST(Calibration, RosPairRoundTripsTheExtrinsic) {
  const auto c = Rig();
  const StereoRectifier rect(c);
  const auto& g = rect.Geometry();
  EXPECT_NEAR(g.baseline, c.Baseline(), 1e-9);
  Eigen::Matrix<double, 3, 4> Pl = Eigen::Matrix<double, 3, 4>::Zero(), Pr;
  Pl(0, 0) = Pl(1, 1) = g.f;
  Pl(0, 2) = g.cx, Pl(1, 2) = g.cy, Pl(2, 2) = 1;
  Pr = Pl;
  Pr(0, 3) = -g.f * g.baseline;
  const auto dir = serdp::test::TempDir("ros");
  WriteRosCameraInfo(dir / "left.yaml", c.left, "left", g.R_left, &Pl);
  WriteRosCameraInfo(dir / "right.yaml", c.right, "right", g.R_right, &Pr);
  const auto back = LoadStereoCalibration((dir / "left.yaml").string() + "," + (dir / "right.yaml").string());
  EXPECT_LT((back.R - c.R).norm(), 1e-9);
  EXPECT_LT((back.T - c.T).norm(), 1e-9);
  EXPECT_NEAR(back.right.cx, 331, 1e-9);
  // OpenCV stereo YAML through the same entry point.
  WriteStereoCalibration(dir / "stereo.yaml", c);
  const auto y = LoadStereoCalibration((dir / "stereo.yaml").string());
  EXPECT_LT((y.T - c.T).norm(), 1e-12);
  EXPECT_THROW(LoadStereoCalibration((dir / "missing.yaml").string()), IoError);
}

TEST(Calibration, RectifierMapsAPointToTheSameRow) {
  const auto c = Rig();
  const StereoRectifier rect(c);
  const auto& g = rect.Geometry();
  // A point 1.5 m in front: its rectified images share a row and differ by f B / Z.
  const Eigen::Vector3d X_l(0.2, -0.1, 1.5);
  const Eigen::Vector3d X_r = c.R * X_l + c.T;
  const Eigen::Vector3d rl = g.R_left * X_l, rr = g.R_right * X_r;
  const double yl = g.f * rl.y() / rl.z() + g.cy, yr = g.f * rr.y() / rr.z() + g.cy;
  const double xl = g.f * rl.x() / rl.z() + g.cx, xr = g.f * rr.x() / rr.z() + g.cx;
  EXPECT_NEAR(yl, yr, 1e-9);
  EXPECT_NEAR(xl - xr, g.FocalBaseline() / rl.z(), 1e-9);
  // Size mismatch is refused.
  cv::Mat small(10, 10, CV_8U), out_l, out_r;
  EXPECT_THROW(rect.Rectify(small, small, &out_l, &out_r), InvalidArgument);
}

TEST(DepthModel, VarianceFromDisparityNoise) {
  // The worked example of lsd-slam.md 4.3: f 800 px, B 0.1 m, sigma_d 0.5 px.
  StereoDepthModel m;
  m.focal_px = 800;
  m.baseline_m = 0.1;
  m.sigma_d_px = 0.5;
  EXPECT_NEAR(m.SigmaInverseDepth(1.0f), 0.00625, 1e-15);
  DisparityMap d;
  d.disparity = (cv::Mat_<float>(1, 5) << 80.0f, 40.0f, 80.0f, NAN, -1.0f);
  d.confidence = (cv::Mat_<float>(1, 5) << 1.0f, 1.0f, 0.5f, 0.0f, 1.0f);
  const auto r = DisparityToInverseDepth(d, m);
  EXPECT_NEAR(r.idepth.at<float>(0, 0), 1.0, 1e-6);  // 80 px at f B = 80 -> 1 m
  EXPECT_NEAR(r.idepth.at<float>(0, 1), 0.5, 1e-6);
  EXPECT_NEAR(r.variance.at<float>(0, 0), 3.90625e-5, 1e-10);
  EXPECT_NEAR(r.variance.at<float>(0, 1), 3.90625e-5, 1e-10);      // constant in inverse depth
  EXPECT_NEAR(r.variance.at<float>(0, 2), 4 * 3.90625e-5, 1e-10);  // confidence 0.5 -> 4x
  EXPECT_TRUE(std::isnan(r.idepth.at<float>(0, 3)));
  EXPECT_TRUE(std::isnan(r.idepth.at<float>(0, 4)));
  // 3000x tighter than the fixed 0.125 of the original stereo fork.
  EXPECT_GT(0.125 / r.variance.at<float>(0, 0), 3000);
  // The confidence floor bounds the inflation.
  EXPECT_NEAR(m.SigmaInverseDepth(0.0f), 0.00625 / m.min_confidence, 1e-12);
  m.doffs_px = 10;
  EXPECT_NEAR(DisparityToInverseDepth(d, m).idepth.at<float>(0, 0), 70.0 / 80.0, 1e-6);
  m.baseline_m = 0;
  EXPECT_THROW(DisparityToInverseDepth(d, m), InvalidArgument);
}

TEST(Tool, SerdpStereoOnCone) {
  SERDP_REQUIRE_SHARED("middlebury/cone/disp2.png");
  const auto tool = serdp::test::ToolDir() / "serdp_stereo";
  ASSERT_TRUE(std::filesystem::exists(tool)) << tool;
  const auto dir = serdp::test::SharedDataDir() / "middlebury" / "cone";
  const auto out = serdp::test::TempDir("tool") / "cone.pfm";
  std::string text;
  ASSERT_EQ(serdp::test::RunCommand(tool.string() + " " + (dir / "im2.png").string() + " " +
                                        (dir / "im6.png").string() + " -o " + out.string() + " --max-disp 64 --gt " +
                                        (dir / "disp2.png").string() + " --gt-scale 4",
                                    &text),
            0)
      << text;
  const cv::Mat d = ReadPfm(out);
  EXPECT_EQ(d.cols, 450);
  EXPECT_EQ(d.rows, 375);
  for (const char* key : {"density ", "time_ms ", "bad1 ", "bad2 "})
    EXPECT_NE(text.find(key), std::string::npos) << key;
  const double bad2 = std::stod(text.substr(text.find("bad2 ") + 5));
  EXPECT_LT(bad2, 0.058);
  EXPECT_GT(bad2, 0.0);
  EXPECT_EQ(
      serdp::test::RunCommand(tool.string() + " /nonexistent.png /nonexistent.png -o " + out.string() + " 2>/dev/null"),
      66);
  EXPECT_EQ(serdp::test::RunCommand(tool.string() + " --max-disp 2>/dev/null"), 2);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
