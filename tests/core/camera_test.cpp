#include "core/camera.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "core/sonar_geometry.h"
#include "test_util.h"

namespace serdp {

TEST(Camera, ProjectUnprojectRoundTripWithDistortion) {
  CameraIntrinsics cam{640, 480, 500, 505, 320, 240, {-0.2, 0.05, 0.001, -0.0005, 0.0}};
  for (double x = -0.4; x <= 0.4; x += 0.1)
    for (double y = -0.3; y <= 0.3; y += 0.1) {
      Eigen::Vector3d p(x, y, 1.0);
      Eigen::Vector2d px = cam.Project(p * 2.0);
      Eigen::Vector3d ray = cam.Unproject(px);
      EXPECT_NEAR(ray.x(), x, 1e-9);
      EXPECT_NEAR(ray.y(), y, 1e-9);
    }
}

TEST(Camera, StereoYamlRoundTrip) {
  StereoCalibration c;
  c.left = {640, 480, 500, 501, 319.5, 239.5, {0.1, -0.01, 0, 0, 0}};
  c.right = {640, 480, 502, 503, 320.5, 240.5, {0.09, -0.02, 0.001, 0, 0}};
  c.R = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
  c.T = Eigen::Vector3d(-0.1, 0.001, 0.0);
  auto path = test::TempDir() / "stereo.yaml";
  WriteStereoCalibration(path, c);
  StereoCalibration r = ReadStereoCalibration(path);
  EXPECT_EQ(r.left.width, 640);
  EXPECT_NEAR(r.right.fy, 503, 1e-12);
  EXPECT_NEAR(r.right.dist[2], 0.001, 1e-12);
  EXPECT_TRUE(r.R.isApprox(c.R, 1e-12));
  EXPECT_TRUE(r.T.isApprox(c.T, 1e-12));
  // Epipolar constraint holds for a point seen by both cameras.
  Eigen::Vector3d X(0.1, -0.05, 1.2);
  Eigen::Vector3d xl = c.left.K() * X;
  Eigen::Vector3d xr = c.right.K() * (c.R * X + c.T);
  EXPECT_NEAR(xr.transpose() * r.Fundamental() * xl, 0.0, 1e-6);
}

TEST(Camera, MissingKeyIsAFormatError) {
  auto path = test::TempDir() / "bad.yaml";
  {
    std::ofstream os(path);
    os << "%YAML:1.0\n---\nimage_width: 10\n";
  }
  EXPECT_THROW(ReadStereoCalibration(path), FormatError);
  EXPECT_THROW(ReadStereoCalibration(test::TempDir() / "nope.yaml"), IoError);
}

TEST(Camera, RosCameraInfoRoundTrip) {
  CameraIntrinsics cam{752, 480, 458.654, 457.296, 367.215, 248.375, {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0}};
  auto path = test::TempDir() / "left.yaml";
  WriteRosCameraInfo(path, cam, "left");
  auto r = ReadRosCameraInfo(path);
  EXPECT_EQ(r.width, 752);
  EXPECT_NEAR(r.fx, 458.654, 1e-9);
  EXPECT_NEAR(r.cy, 248.375, 1e-9);
  EXPECT_NEAR(r.dist[0], -0.28340811, 1e-12);
}

TEST(SonarGeometry, PolarCartesianRoundTripAndConvention) {
  // Zero bearing is straight ahead (+z); positive bearing is to starboard (+x); up is -y.
  Eigen::Vector3d ahead = SonarPolarToCartesian({2.0, 0.0, 0.0});
  EXPECT_TRUE(ahead.isApprox(Eigen::Vector3d(0, 0, 2)));
  Eigen::Vector3d starboard = SonarPolarToCartesian({1.0, M_PI / 2, 0.0});
  EXPECT_NEAR(starboard.x(), 1.0, 1e-12);
  Eigen::Vector3d up = SonarPolarToCartesian({1.0, 0.0, 0.1});
  EXPECT_LT(up.y(), 0.0);
  SonarPolar p{1.7, 0.3, -0.08};
  SonarPolar q = SonarCartesianToPolar(SonarPolarToCartesian(p));
  EXPECT_NEAR(q.range, p.range, 1e-12);
  EXPECT_NEAR(q.bearing, p.bearing, 1e-12);
  EXPECT_NEAR(q.elevation, p.elevation, 1e-12);
}

TEST(SonarGeometry, ExtrinsicYamlRoundTrip) {
  SonarExtrinsic e;
  e.R = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()).toRotationMatrix();
  e.t = Eigen::Vector3d(0.0, 0.12, -0.03);
  auto path = test::TempDir() / "ext.yaml";
  WriteSonarExtrinsic(path, e);
  auto r = ReadSonarExtrinsic(path);
  EXPECT_TRUE(r.R.isApprox(e.R, 1e-12));
  EXPECT_TRUE(r.t.isApprox(e.t, 1e-12));
  Eigen::Vector3d x(0.3, 0.2, 1.0);
  EXPECT_TRUE(r.ToCamera(r.ToSonar(x)).isApprox(x, 1e-12));
}

}  // namespace serdp
