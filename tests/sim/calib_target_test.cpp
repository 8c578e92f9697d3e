// Calibration-target sequences: the chessboard is where target_poses_left.tum says, and the
// acoustic reflector at its origin shows up where the true extrinsic puts it.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <sstream>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "oculus/ping.h"
#include "sim/dataset.h"
#include "test_util.h"

namespace serdp::sim {
namespace {
namespace fs = std::filesystem;

using serdp::test::ReadCsv;

TEST(SimCalibTarget, BoardAndReflectorAgreeWithTruth) {
  CalibTargetOptions o;
  o.frames = 3;
  o.quiet = true;
  o.head.scene.tank.texture_resolution = 0.004;
  const fs::path dir = test::TempDir("calib");
  WriteCalibTargetDataset(o, dir);
  for (const char* f : {"target.yaml", "target_poses_left.tum", "sonar_extrinsic.yaml", "calibration.yaml",
                        "sonar/pings.raw", "sonar/reflector.csv"})
    ASSERT_TRUE(fs::exists(dir / f)) << f;
  const StereoCalibration calib = ReadStereoCalibration(dir / "calibration.yaml");
  const SonarExtrinsic ext = ReadSonarExtrinsic(dir / "sonar_extrinsic.yaml");
  const Trajectory boards = ReadTumTrajectory(dir / "target_poses_left.tum");
  ASSERT_EQ(boards.size(), 3u);
  cv::FileStorage t((dir / "target.yaml").string(), cv::FileStorage::READ);
  const int cols = static_cast<int>(t["inner_corners_cols"]), rows = static_cast<int>(t["inner_corners_rows"]);
  const double square = static_cast<double>(t["square_size"]);
  EXPECT_EQ(cols, 9);
  EXPECT_EQ(rows, 6);
  const auto frames = ReadCsv(dir / "mav0/cam0/data.csv");
  const auto pings = ReadCsv(dir / "sonar/pings.csv");
  const auto refl = ReadCsv(dir / "sonar/reflector.csv");
  ASSERT_EQ(frames.size(), 3u);
  ASSERT_EQ(pings.size(), 3u);
  std::ifstream raw_f(dir / "sonar/pings.raw", std::ios::binary);
  const std::string raw((std::istreambuf_iterator<char>(raw_f)), std::istreambuf_iterator<char>());
  for (size_t k = 0; k < 3; ++k) {
    const Eigen::Isometry3d left_from_board = boards[k].Pose();
    // Camera: detected inner corners match the projected true corners.
    const cv::Mat img = cv::imread((dir / "mav0/cam0/data" / frames[k][1]).string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> corners;
    ASSERT_TRUE(cv::findChessboardCorners(img, cv::Size(cols, rows), corners)) << "frame " << k;
    cv::cornerSubPix(img, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    double worst = 0;
    for (const cv::Point2f& c : corners) {
      double best = 1e9;
      for (int j = 0; j < rows; ++j)
        for (int i = 0; i < cols; ++i) {
          const Eigen::Vector2d px = calib.left.Project(left_from_board * Eigen::Vector3d(i * square, j * square, 0));
          best = std::min(best, std::hypot(px.x() - c.x, px.y() - c.y));
        }
      worst = std::max(worst, best);
    }
    EXPECT_LT(worst, 0.5) << "frame " << k;
    // Sonar: the reflector (board origin) through the true extrinsic.
    const SonarPolar pol = SonarCartesianToPolar(ext.ToSonar(left_from_board.translation()));
    EXPECT_NEAR(pol.range, std::stod(refl[k][2]), 1e-6);  // TUM text precision
    EXPECT_NEAR(pol.bearing, std::stod(refl[k][3]), 1e-6);
    const size_t off = std::stoull(pings[k][2]), size = std::stoull(pings[k][3]);
    const auto* p = reinterpret_cast<const uint8_t*>(raw.data()) + off;
    const oculus::PingView v(oculus::MakeShared(oculus::Bytes(p, p + size)));
    const int bin = static_cast<int>(pol.range / v.range_resolution());
    int beam = 0;
    for (int b = 0; b < v.n_beams(); ++b)
      if (std::abs(v.bearing_rad(b) - pol.bearing) < std::abs(v.bearing_rad(beam) - pol.bearing)) beam = b;
    // Speckle modulates single cells; the reflector spreads over ~3 bins x ~4 beams.
    uint32_t peak = 0;
    for (int r = std::max(0, bin - 2); r <= std::min(v.n_ranges() - 1, bin + 2); ++r)
      for (int b = std::max(0, beam - 3); b <= std::min(v.n_beams() - 1, beam + 3); ++b)
        peak = std::max(peak, v.sample(r, b));
    EXPECT_GE(peak, 230u) << "reflector not bright at bin " << bin << " beam " << beam;
  }
}

}  // namespace
}  // namespace serdp::sim
