// Stereo calibration on the real OpenCV sample pairs (shared/data/calib-chessboard).
#include "calib/stereo.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "test_util.h"

namespace serdp::calib {
namespace {

std::filesystem::path Dir() { return serdp::test::SharedDataDir() / "calib-chessboard"; }

StereoCalibOptions Options() {
  StereoCalibOptions o;
  o.board = ParseBoardSize("9x6", 0.025);
  return o;
}

TEST(Stereo, CalibratesSharedPairsAndAgreesWithReference) {
  SERDP_REQUIRE_SHARED("calib-chessboard/left_intrinsics.yml");
  const auto left = ExpandGlob((Dir() / "left*.jpg").string());
  const auto right = ExpandGlob((Dir() / "right*.jpg").string());
  ASSERT_EQ(left.size(), 13u);
  const StereoCalibResult res = CalibrateStereo(left, right, Options());
  EXPECT_EQ(res.used_views, 13);

  cv::FileStorage fs((Dir() / "left_intrinsics.yml").string(), cv::FileStorage::READ);
  cv::Mat k;
  fs["camera_matrix"] >> k;
  const auto& l = res.calib.left;
  std::printf(
      "left fx %.3f fy %.3f cx %.3f cy %.3f (ref %.3f %.3f %.3f %.3f); RMS left %.4f right %.4f stereo %.4f; "
      "baseline %.4f m\n",
      l.fx, l.fy, l.cx, l.cy, k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2),
      res.left_rms_px, res.right_rms_px, res.stereo_rms_px, res.calib.Baseline());
  EXPECT_NEAR(l.fx, k.at<double>(0, 0), 0.01 * k.at<double>(0, 0));
  EXPECT_NEAR(l.fy, k.at<double>(1, 1), 0.01 * k.at<double>(1, 1));
  EXPECT_NEAR(l.cx, k.at<double>(0, 2), 3.0);
  EXPECT_NEAR(l.cy, k.at<double>(1, 2), 3.0);
  EXPECT_LT(res.left_rms_px, 0.5);
  EXPECT_LT(res.right_rms_px, 0.5);
  EXPECT_LT(res.stereo_rms_px, 0.5);
  EXPECT_EQ(l.width, 640);
  EXPECT_EQ(l.height, 480);
  // OpenCV's sample rig: cameras side by side along x.
  EXPECT_GT(std::abs(res.calib.T.x()), 0.9 * res.calib.Baseline());
  ASSERT_EQ(res.views.size(), 13u);
  for (const auto& v : res.views) {
    std::printf("  %s: left %.3f right %.3f stereo %.3f px%s\n", v.left_path.c_str(), v.left_rms_px, v.right_rms_px,
                v.stereo_rms_px, v.outlier ? " OUTLIER" : "");
    EXPECT_TRUE(v.detected) << v.left_path;
    EXPECT_GT(v.left_rms_px, 0.0);
    EXPECT_LT(v.left_rms_px, 0.5);
    EXPECT_FALSE(v.outlier) << v.left_path;
  }
}

TEST(Stereo, MismatchedPairIsReportedAsOutlier) {
  SERDP_REQUIRE_SHARED("calib-chessboard/left01.jpg");
  auto left = ExpandGlob((Dir() / "left*.jpg").string());
  auto right = ExpandGlob((Dir() / "right*.jpg").string());
  std::swap(right[4], right[5]);  // two pairs no longer taken at the same instant
  const StereoCalibResult res = CalibrateStereo(left, right, Options());
  for (size_t i = 0; i < res.views.size(); ++i) EXPECT_EQ(res.views[i].outlier, i == 4 || i == 5) << i;
}

TEST(Stereo, FileRoundTripAndRosCameraInfo) {
  SERDP_REQUIRE_SHARED("calib-chessboard/left01.jpg");
  const auto left = ExpandGlob((Dir() / "left0*.jpg").string());
  const auto right = ExpandGlob((Dir() / "right0*.jpg").string());
  const StereoCalibResult res = CalibrateStereo(left, right, Options());
  const auto dir = serdp::test::TempDir();
  WriteStereoCalibration(dir / "calib.yaml", res.calib);
  const StereoCalibration back = ReadStereoCalibration(dir / "calib.yaml");
  EXPECT_NEAR(back.left.fx, res.calib.left.fx, 1e-6);
  EXPECT_NEAR((back.T - res.calib.T).norm(), 0, 1e-9);
  WriteRosStereoCameraInfo(dir / "ros", res.calib);
  const CameraIntrinsics rl = ReadRosCameraInfo(dir / "ros" / "left.yaml");
  const CameraIntrinsics rr = ReadRosCameraInfo(dir / "ros" / "right.yaml");
  EXPECT_NEAR(rl.fx, res.calib.left.fx, 1e-6);
  EXPECT_NEAR(rr.cy, res.calib.right.cy, 1e-6);
  EXPECT_NEAR(rl.dist[0], res.calib.left.dist[0], 1e-9);
}

TEST(Stereo, BadInputIsAClearError) {
  EXPECT_THROW(ParseBoardSize("9by6", 0.025), InvalidArgument);
  EXPECT_THROW(ParseBoardSize("9x6", 0), InvalidArgument);
  EXPECT_THROW(ExpandGlob("/nonexistent/dir/left*.jpg"), IoError);
  SERDP_REQUIRE_SHARED("calib-chessboard/left01.jpg");
  const auto left = ExpandGlob((Dir() / "left0*.jpg").string());
  const auto right = ExpandGlob((Dir() / "right1*.jpg").string());
  EXPECT_THROW(CalibrateStereo(left, right, Options()), InvalidArgument);  // 9 vs 4 images
  StereoCalibOptions wrong = Options();
  wrong.board = ParseBoardSize("7x5", 0.025);
  const auto l3 = std::vector<std::filesystem::path>(left.begin(), left.begin() + 3);
  const auto r3 = ExpandGlob((Dir() / "right0[1-3].jpg").string());
  try {
    CalibrateStereo(l3, r3, wrong);
    FAIL() << "wrong board size accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("7x5"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace serdp::calib
