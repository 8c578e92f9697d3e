#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "core/trajectory.h"
#include "test_util.h"

namespace serdp {

TEST(Trajectory, TumRoundTrip) {
  Trajectory t;
  for (int i = 0; i < 5; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.75 * std::cos(i * 0.1), 0.75 * std::sin(i * 0.1), 0.3);
    t.push_back(StampedPose::From(1700000000.0 + i / 30.0, T));
  }
  auto path = test::TempDir() / "t.tum";
  WriteTumTrajectory(path, t);
  auto r = ReadTumTrajectory(path);
  ASSERT_EQ(r.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(r[i].t, t[i].t, 1e-6);
    EXPECT_TRUE(r[i].Pose().isApprox(t[i].Pose(), 1e-7));
  }
}

TEST(Trajectory, InterpolatesBetweenSamples) {
  Trajectory t;
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
  b.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.translation() = Eigen::Vector3d(1, 2, 3);
  t.push_back(StampedPose::From(10.0, a));
  t.push_back(StampedPose::From(11.0, b));
  auto mid = InterpolatePose(t, 10.25);
  ASSERT_TRUE(mid.has_value());
  EXPECT_TRUE(mid->translation().isApprox(Eigen::Vector3d(0.25, 0.5, 0.75)));
  EXPECT_NEAR(Eigen::AngleAxisd(mid->rotation()).angle(), 0.1, 1e-12);
  EXPECT_FALSE(InterpolatePose(t, 9.0).has_value());
  EXPECT_TRUE(InterpolatePose(t, 11.05, 0.1).has_value());
}

TEST(Trajectory, MalformedLineNamesTheLine) {
  auto path = test::TempDir() / "bad.tum";
  {
    std::ofstream os(path);
    os << "# header\n1 0 0 0 0 0 0 1\n2 0 0 oops\n";
  }
  try {
    ReadTumTrajectory(path);
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
}

TEST(Trajectory, ReadsSharedEurocGroundTruth) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/groundtruth.tum");
  auto t = ReadTumTrajectory(test::SharedDataDir() / "euroc-v101-micro/groundtruth.tum");
  EXPECT_GT(t.size(), 90u);
}

}  // namespace serdp
