// Issue 16, item 1: no silent disparity cap. The search range follows from the rectified f B
// and --min-depth; a range that cuts close objects off is measured (stats.json "disparity")
// and warned about.
#include "sim/dataset.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

// 320x240 orbit, 40 frames: tank objects 0.6-1.1 m away, f B = 40.8 px m, so disparities
// of 37-68 px.
const fs::path& Dataset() {
  return serdp::test::SimDataset("disparity_range_data", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.frames = 40;
  });
}

TEST(DisparityRange, FollowsFocalBaselineAndMinDepth) {
  // The tank head at 1080p: f 1000 px, B 0.15 m; an object at 0.4 m is 375 px away.
  EXPECT_EQ(MaxDisparityForDepth(1000, 0.15, 0.4, 1920), 377);
  EXPECT_EQ(MaxDisparityForDepth(1000, 0.15, 0.25, 1920), 602);
  bool clamped = false;
  EXPECT_EQ(MaxDisparityForDepth(1000, 0.15, 0.25, 320, &clamped), 320 - 12);
  EXPECT_TRUE(clamped);
  EXPECT_EQ(MaxDisparityForDepth(272, 0.15, 0.25, 320, &clamped), 166);
  EXPECT_FALSE(clamped);
  EXPECT_THROW(MaxDisparityForDepth(1000, 0.15, 0.0, 1920), InvalidArgument);
  EXPECT_THROW(MaxDisparityForDepth(1000, std::nan(""), 0.25, 1920), InvalidArgument);
}

TEST(DisparityRange, DefaultReachesMinDepthWithoutFlags) {
  auto src = OpenEurocSource(Dataset() / "mav0");
  const auto calib = src->Calibration();
  ASSERT_TRUE(calib);
  StereoSlamOptions o;
  o.slam.threaded = false;
  StereoSlam slam(*calib, o);
  const RectifiedGeometry& g = slam.geometry();
  const DisparityStats d0 = slam.disparity_stats();
  EXPECT_EQ(d0.max_disparity, MaxDisparityForDepth(g.f, g.baseline, 0.25, g.width));
  EXPECT_LE(d0.min_depth_m, 0.25);
  EXPECT_GT(d0.min_depth_m, 0.24);
  int n = 0;
  while (auto f = src->Next()) {
    slam.ProcessFrame(f->timestamp, f->left, f->right);
    ++n;
  }
  slam.Finish();
  ASSERT_EQ(n, 40);
  const DisparityStats d = slam.disparity_stats();
  ASSERT_GT(d.searched, 100000u);
  EXPECT_LT(d.AtLimitShare(), DisparityStats::kWarnShare);
  EXPECT_TRUE(d.Warning().empty()) << d.Warning();
  const GtScore s = ScoreAgainst(Dataset() / "groundtruth.tum", slam.GetTrajectory());
  spdlog::info("default range {} px: at limit {:.4f}, scale {:.5f}, ATE {:.5f} m", d.max_disparity, d.AtLimitShare(),
               s.scale, s.ate_se3);
  EXPECT_EQ(s.pairs, 40u);
  EXPECT_NEAR(s.scale, 1.0, 0.01);
}

// A range that stops short of the scene (40 px = 1.0 m here) is not silent: the share of
// matches at the limit rises above 1 % and lsd_slam_cli warns and reports it.
TEST(DisparityRange, CappedRangeIsWarned) {
  const fs::path out = serdp::test::TempDir("disparity_range_capped");
  const std::string cmd = (serdp::test::ToolDir() / "lsd_slam_cli").string() + " " + (Dataset() / "mav0").string() +
                          " --sequential --max-disp 40 -q -o " + out.string() + " 2>&1";
  std::string text;
  ASSERT_EQ(serdp::test::RunCommand(cmd, &text), 0) << cmd << "\n" << text;
  EXPECT_NE(text.find("disparity search limit (40 px"), std::string::npos) << text;
  const std::string js = ReadAll(out / "stats.json");
  EXPECT_EQ(JsonNumber(js, "max_px"), 40);
  EXPECT_GT(JsonNumber(js, "at_limit_share"), DisparityStats::kWarnShare);

  const fs::path out2 = serdp::test::TempDir("disparity_range_default");
  const std::string cmd2 = (serdp::test::ToolDir() / "lsd_slam_cli").string() + " " + (Dataset() / "mav0").string() +
                           " --sequential --max-frames 8 -q -o " + out2.string() + " 2>&1";
  ASSERT_EQ(serdp::test::RunCommand(cmd2, &text), 0) << cmd2 << "\n" << text;
  EXPECT_EQ(text.find("disparity search limit"), std::string::npos) << text;
  const std::string js2 = ReadAll(out2 / "stats.json");
  EXPECT_EQ(JsonNumber(js2, "max_px"),
            MaxDisparityForDepth(JsonNumber(js2, "f_px"), JsonNumber(js2, "baseline_m"), 0.25, 320));
  EXPECT_LT(JsonNumber(js2, "at_limit_share"), DisparityStats::kWarnShare);
  // Issue 16 item 7: per-frame latency percentiles are reported.
  EXPECT_GT(JsonNumber(js2, "p50"), 0);
  EXPECT_GE(JsonNumber(js2, "p99"), JsonNumber(js2, "p50"));
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
