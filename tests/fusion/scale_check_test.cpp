// Issue 16, item 4: a scale check without ground truth. The sonar's ranges against the stereo
// SLAM's map catch what the cameras cannot see themselves: a wrong baseline or focal length in
// the calibration (docs/fusion.md, "Scale check").
#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/error.h"
#include "fusion/pipeline.h"
#include "sim/dataset.h"
#include "test_util.h"
#include "test_util_sim.h"

namespace serdp::fusion {
namespace {

namespace fs = std::filesystem;

// 320x240, 60 frames, 256-beam pings at 20 Hz (test_util_sim.h defaults).
const fs::path& Dataset() { return test::SimDataset("scale_check_data"); }

ScaleCheck RunCheck(const std::optional<fs::path>& calibration) {
  PipelineOptions o;
  o.calibration = calibration;
  o.vision = false;  // the check needs the SLAM's poses and map, not the visual update
  const PipelineResult r = RunPipeline(Dataset(), o);
  EXPECT_EQ(r.stats.pose_source, "stereo_slam");
  EXPECT_TRUE(r.stats.scale_check.has_value());
  return r.stats.scale_check.value_or(ScaleCheck{});
}

fs::path Distorted(const std::string& name, double baseline_factor, double focal_factor) {
  StereoCalibration c = ReadStereoCalibration(Dataset() / "calibration.yaml");
  c.T *= baseline_factor;
  for (CameraIntrinsics* cam : {&c.left, &c.right}) {
    cam->fx *= focal_factor;
    cam->fy *= focal_factor;
  }
  const fs::path p = test::TempDir("scale_check_" + name) / "calibration.yaml";
  WriteStereoCalibration(p, c);
  return p;
}

TEST(ScaleCheck, RightCalibrationPasses) {
  const ScaleCheck c = RunCheck(std::nullopt);
  std::printf("right calibration: ratio %.4f (%.4f .. %.4f), %lld groups in %lld pings\n", c.ratio_median, c.ratio_q25,
              c.ratio_q75, static_cast<long long>(c.groups), static_cast<long long>(c.pings));
  // Measured: 0.9929 (0.9890 .. 0.9967), 3718 groups in 60 pings (map_rank 3, dense maps).
  EXPECT_GT(c.groups, 1000);
  EXPECT_GT(c.pings, 50);
  EXPECT_TRUE(c.valid);
  EXPECT_TRUE(c.ok) << c.Warning();
  EXPECT_NEAR(c.ratio_median, 1.0, 0.02);
  EXPECT_TRUE(c.Warning().empty());
}

// A baseline 10 % too long makes the map 10 % too large (the SLAM's scale comes from it).
TEST(ScaleCheck, CatchesWrongBaseline) {
  const ScaleCheck c = RunCheck(Distorted("baseline", 1.10, 1.0));
  std::printf("baseline x1.10: ratio %.4f (%.4f .. %.4f)\n", c.ratio_median, c.ratio_q25, c.ratio_q75);
  // Measured: 0.8939 (0.8907 .. 0.8973); 1 / 1.1 = 0.909.
  EXPECT_TRUE(c.valid);
  EXPECT_FALSE(c.ok);
  EXPECT_NEAR(c.ratio_median, 1 / 1.10, 0.02);
  EXPECT_NE(c.Warning().find("too large"), std::string::npos) << c.Warning();
}

// A focal length 6.6 % too long: depth (f B / d) grows with it.
TEST(ScaleCheck, CatchesWrongFocalLength) {
  const ScaleCheck c = RunCheck(Distorted("focal", 1.0, 290.0 / 272.0));
  std::printf("focal x1.066: ratio %.4f (%.4f .. %.4f)\n", c.ratio_median, c.ratio_q25, c.ratio_q75);
  // Measured: 0.9405 (0.9365 .. 0.9447).
  EXPECT_TRUE(c.valid);
  EXPECT_FALSE(c.ok);
  EXPECT_LT(c.ratio_median, 0.97);
  EXPECT_GT(c.ratio_median, 0.90);
}

TEST(ScaleCheck, NoVerdictWithoutEvidence) {
  SonarScaleCheck check({});
  const ScaleCheck c = check.Result();
  EXPECT_FALSE(c.valid);
  EXPECT_TRUE(c.ok);
  EXPECT_EQ(c.groups, 0);
  ScaleCheckOptions bad;
  bad.edge_fraction = 0;
  EXPECT_THROW(SonarScaleCheck({}, bad), InvalidArgument);
}

}  // namespace
}  // namespace serdp::fusion
