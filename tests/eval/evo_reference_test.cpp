// The evo reference numbers of ../shared/data/README.md, reproduced to 6 significant digits.
#include <gtest/gtest.h>

#include <cmath>

#include "eval/metrics.h"
#include "eval/pose_track.h"
#include "test_util.h"

namespace serdp::eval {
namespace {

// evo prints (and the README lists) 6 decimals: the value must round to the same digits.
void ExpectSixDigits(double value, double reference, const char* what) {
  EXPECT_NEAR(value, reference, 0.5e-6 + 1e-12) << what;
}

std::filesystem::path Traj(const char* name) { return test::SharedDataDir() / "trajectories" / name; }

TEST(EvoReference, KittiApeSe3) {
  SERDP_REQUIRE_SHARED("trajectories/KITTI_00_ORB.txt");
  const auto gt = ReadPoseTrack(Traj("KITTI_00_gt.txt"));
  const auto est = ReadPoseTrack(Traj("KITTI_00_ORB.txt"));
  EXPECT_TRUE(gt.has_stamps);  // KITTI_00_gt_times.txt found beside it
  EXPECT_FALSE(est.has_stamps);
  ASSERT_EQ(gt.size(), 4541u);
  const auto r = ComputeApe(gt, est, {});
  EXPECT_EQ(r.stats.count, 4541u);
  ExpectSixDigits(r.stats.rmse, 1.303450, "rmse");
  ExpectSixDigits(r.stats.mean, 1.156997, "mean");
  ExpectSixDigits(r.stats.median, 1.065625, "median");
  ExpectSixDigits(r.stats.std, 0.600282, "std");
  ExpectSixDigits(r.stats.min, 0.069313, "min");
  ExpectSixDigits(r.stats.max, 3.587949, "max");
}

TEST(EvoReference, KittiRpe10mDistancePairs) {
  SERDP_REQUIRE_SHARED("trajectories/KITTI_00_ORB.txt");
  const auto gt = ReadPoseTrack(Traj("KITTI_00_gt.txt"));
  const auto est = ReadPoseTrack(Traj("KITTI_00_ORB.txt"));
  RpeOptions o;
  o.delta = 10;
  o.unit = DeltaUnit::kMeters;
  const auto r = ComputeRpe(gt, est, o);
  ExpectSixDigits(r.stats.rmse, 0.226261, "rmse");
  ExpectSixDigits(r.stats.mean, 0.169017, "mean");
  // Consecutive, non-overlapping pairs: each spans >= 10 m of the estimate's path.
  for (size_t k = 1; k < r.pairs.size(); ++k) EXPECT_EQ(r.pairs[k].first, r.pairs[k - 1].second);
}

TEST(EvoReference, Fr1XyzApeAssociated) {
  SERDP_REQUIRE_SHARED("trajectories/freiburg1_xyz-rgbdslam.txt");
  const auto gt = ReadPoseTrack(Traj("freiburg1_xyz-groundtruth.txt"));
  const auto est = ReadPoseTrack(Traj("freiburg1_xyz-rgbdslam.txt"));
  ApeOptions o;
  o.association.max_diff = 0.01;
  const auto r = ComputeApe(gt, est, o);
  EXPECT_EQ(r.stats.count, 785u);
  ExpectSixDigits(r.stats.rmse, 0.013470, "rmse");
  ExpectSixDigits(r.stats.mean, 0.012024, "mean");
}

TEST(EvoReference, ToolPrintsTheSameNumbers) {
  SERDP_REQUIRE_SHARED("trajectories/freiburg1_xyz-rgbdslam.txt");
  const auto tool = test::ToolDir() / "serdp_eval";
  ASSERT_TRUE(std::filesystem::exists(tool)) << tool;
  std::string out;
  ASSERT_EQ(test::RunCommand(tool.string() + " ate " + Traj("freiburg1_xyz-groundtruth.txt").string() + " " +
                                 Traj("freiburg1_xyz-rgbdslam.txt").string() + " --json",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("\"pairs\": 785"), std::string::npos) << out;
  EXPECT_NE(out.find("\"rmse\": 0.01347"), std::string::npos) << out;
  const auto plots = test::TempDir("plots");
  ASSERT_EQ(test::RunCommand(tool.string() + " ate " + Traj("KITTI_00_gt.txt").string() + " " +
                                 Traj("KITTI_00_ORB.txt").string() + " --plot " + plots.string() + " --circle 100",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("rmse    1.303450"), std::string::npos) << out;
  for (const char* f : {"xy.png", "xyz.png", "xyz_error.png", "rpy.png"})
    EXPECT_GT(std::filesystem::file_size(plots / f), 10000u) << f;
  ASSERT_EQ(test::RunCommand(tool.string() + " rpe " + Traj("KITTI_00_gt.txt").string() + " " +
                                 Traj("KITTI_00_ORB.txt").string() + " --delta 10 --unit m",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("rmse    0.226261"), std::string::npos) << out;
  // Bad input: exit codes from docs/eval.md.
  EXPECT_EQ(test::RunCommand(tool.string() + " ate /nonexistent/a.txt /nonexistent/b.txt 2>/dev/null"), 66);
  EXPECT_EQ(test::RunCommand(tool.string() + " ate 2>/dev/null"), 2);
  EXPECT_EQ(test::RunCommand(tool.string() + " ate " + Traj("freiburg1_xyz-groundtruth.txt").string() + " " +
                             Traj("freiburg1_xyz-rgbdslam.txt").string() + " --t-offset 1000 2>/dev/null"),
            65);
}

}  // namespace
}  // namespace serdp::eval
