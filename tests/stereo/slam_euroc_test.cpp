// Metric stereo SLAM on the EuRoC V1_01 micro clip (stationary vehicle).
#include "slam_test_util.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

TEST(StereoSlam, EurocStationaryMetricAndStill) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam1/sensor.yaml");
  auto src = OpenEurocSource(EurocMav0());
  ASSERT_GE(src->size(), 90);
  const RunResult r = RunSequential(*src, StereoSlamOptions{});
  ASSERT_GE(r.traj.size(), 90u) << "frames lost";
  double max_motion = 0;
  for (const auto& p : r.traj) max_motion = std::max(max_motion, (p.p - r.traj.front().p).norm());
  spdlog::info("euroc: {} poses, {} keyframes, max motion {:.5f} m", r.traj.size(), r.keyframes.size(), max_motion);
  EXPECT_LT(max_motion, 0.003);  // the vehicle moved at most 2.2 mm (ground truth)
  for (double s : r.scales) EXPECT_DOUBLE_EQ(s, 1.0);
  // Metric depth: the fused map's median depth matches a room (rectified stereo alone says
  // ~2-3 m for this view, tests/stereo/euroc_test.cpp).
  ASSERT_GT(r.cloud.size(), 2000u);
  std::vector<double> z;
  for (const auto& p : r.cloud) z.push_back(p.z);
  const double zmed = Median(z);
  spdlog::info("euroc: cloud {} points, median depth {:.3f} m", r.cloud.size(), zmed);
  EXPECT_GT(zmed, 1.0);
  EXPECT_LT(zmed, 6.0);
  // Offline threaded (issue 22): the sequential keyframes and trajectory (tolerance 1 um).
  StereoSlamOptions th;
  th.slam.threaded = true;
  auto src2 = OpenEurocSource(EurocMav0());
  const RunResult t = RunSlam(*src2, th);
  const double diff = MaxPositionDifference(r.traj, t.traj);
  spdlog::info("euroc threaded: {} keyframes (sequential {}), max difference {:.2e} m", t.keyframes.size(),
               r.keyframes.size(), diff);
  EXPECT_EQ(t.keyframes.size(), r.keyframes.size());
  EXPECT_LT(diff, 1e-6);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
