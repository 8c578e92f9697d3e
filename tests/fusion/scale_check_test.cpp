// Issue 16, item 4: a scale check without ground truth. The sonar's ranges against the stereo
// SLAM's map catch what the cameras cannot see themselves: a wrong baseline or focal length in
// the calibration (docs/fusion.md, "Scale check").
#include <gtest/gtest.h>

#include <fstream>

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

// lsd_slam_cli runs the same check after its SLAM when the input has a sonar: stats.json
// "scale_check" (ScaleCheck::Json) and a warning line on stderr when it is off.
struct CliRun {
  int status = -1;
  std::string output, stats, check;  // stderr + stdout, stats.json, its "scale_check" object ("" = none)
};

CliRun RunCli(const std::string& name, const fs::path& input, const std::string& args) {
  const fs::path out = test::TempDir(name) / "out";
  const std::string cmd = (test::ToolDir() / "lsd_slam_cli").string() + " " + input.string() + " --sequential -q -o " +
                          out.string() + " " + args + " 2>&1";
  CliRun r;
  r.status = test::RunCommand(cmd, &r.output);
  r.stats = test::ReadAll(out / "stats.json");
  const size_t at = r.stats.find("\"scale_check\": {");
  if (at != std::string::npos) r.check = r.stats.substr(at, r.stats.find('}', at) - at + 1);
  std::printf("%s: %s\n", name.c_str(), r.check.c_str());
  return r;
}

TEST(ScaleCheck, LsdSlamCliRightCalibrationPasses) {
  const CliRun r = RunCli("cli_right", Dataset() / "mav0", "");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_FALSE(r.check.empty()) << r.stats;
  // Measured: see docs/fusion.md "Scale check" (lsd_slam_cli's own map).
  EXPECT_NE(r.check.find("\"valid\": true"), std::string::npos) << r.check;
  EXPECT_NE(r.check.find("\"ok\": true"), std::string::npos) << r.check;
  EXPECT_GT(test::JsonNumber(r.check, "groups"), 1000);
  EXPECT_GT(test::JsonNumber(r.check, "pings"), 50);
  EXPECT_NEAR(test::JsonNumber(r.check, "ratio_median"), 1.0, 0.02);
  EXPECT_EQ(r.output.find("scale check"), std::string::npos) << r.output;
}

TEST(ScaleCheck, LsdSlamCliWarnsOnWrongBaseline) {
  const fs::path calib = Distorted("cli_baseline", 1.10, 1.0);
  const CliRun r = RunCli("cli_baseline_run", Dataset() / "mav0", "--calib " + calib.string());
  ASSERT_EQ(r.status, 0) << r.output;  // a warning, not a failure: the outputs are written
  ASSERT_FALSE(r.check.empty()) << r.stats;
  EXPECT_NE(r.check.find("\"valid\": true"), std::string::npos) << r.check;
  EXPECT_NE(r.check.find("\"ok\": false"), std::string::npos) << r.check;
  EXPECT_NEAR(test::JsonNumber(r.check, "ratio_median"), 1 / 1.10, 0.02);
  EXPECT_NE(r.output.find("lsd_slam_cli: warning: scale check: the sonar's ranges are 0."), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("too large"), std::string::npos) << r.output;
  // --no-sonar-check: no check, no member, no warning.
  const CliRun off =
      RunCli("cli_baseline_off", Dataset() / "mav0", "--max-frames 10 --no-sonar-check --calib " + calib.string());
  ASSERT_EQ(off.status, 0) << off.output;
  EXPECT_FALSE(off.stats.empty());
  EXPECT_EQ(off.stats.find("\"scale_check\""), std::string::npos) << off.stats;
  EXPECT_EQ(off.output.find("scale check"), std::string::npos) << off.output;
}

// The cameras of the same data set without its sonar (mav0 and the calibration only).
TEST(ScaleCheck, LsdSlamCliWithoutSonarHasNoCheck) {
  const fs::path dir = test::TempDir("no_sonar_data");
  fs::copy(Dataset() / "mav0", dir / "mav0", fs::copy_options::recursive);
  fs::copy_file(Dataset() / "calibration.yaml", dir / "calibration.yaml");
  const CliRun r = RunCli("cli_no_sonar", dir, "--max-frames 20");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_FALSE(r.stats.empty());
  EXPECT_EQ(r.stats.find("\"scale_check\""), std::string::npos) << r.stats;
  EXPECT_EQ(r.output.find("scale check"), std::string::npos) << r.output;
  // The sonar without its extrinsic: the run succeeds, the check says why it did not run.
  const fs::path dir2 = test::TempDir("no_extrinsic_data");
  fs::copy(Dataset(), dir2, fs::copy_options::recursive);
  fs::remove(dir2 / "sonar_extrinsic.yaml");
  const CliRun r2 = RunCli("cli_no_extrinsic", dir2 / "mav0", "--max-frames 10");
  ASSERT_EQ(r2.status, 0) << r2.output;
  EXPECT_EQ(r2.stats.find("\"scale_check\""), std::string::npos) << r2.stats;
  EXPECT_NE(r2.output.find("lsd_slam_cli: warning: scale check skipped: no camera-to-sonar extrinsic"),
            std::string::npos)
      << r2.output;
  // A malformed extrinsic: the SLAM's outputs are written, the check says why it did not run.
  std::ofstream(dir2 / "sonar_extrinsic.yaml") << "%YAML:1.0\nR: [1, 2\n";
  const CliRun r4 = RunCli("cli_malformed_extrinsic", dir2 / "mav0", "--max-frames 10");
  ASSERT_EQ(r4.status, 0) << r4.output;
  EXPECT_NE(r4.stats.find("\"frames_processed\": 10"), std::string::npos) << r4.stats;
  EXPECT_EQ(r4.stats.find("\"scale_check\""), std::string::npos) << r4.stats;
  EXPECT_NE(r4.output.find("lsd_slam_cli: warning: scale check skipped: "), std::string::npos) << r4.output;
  // A --sonar-extrinsic that does not exist is refused before the run (66, input missing).
  const CliRun r3 = RunCli("cli_bad_extrinsic", Dataset() / "mav0", "--sonar-extrinsic /nonexistent.yaml");
  EXPECT_EQ(r3.status, 66) << r3.output;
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
