// Metric stereo SLAM on the simulated 0.75 m gantry orbit: sequential, offline threaded (the
// same result), and through lsd_slam_cli in threaded real-time mode; CLI error codes.
#include "sim/dataset.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

// Writes the orbit data set once per process (320x240, 20 fps, 150 frames = 7.5 s of the
// gantry's 10 s minimum-jerk sweep: about 107 deg of the 0.75 m circle, 1.4 m of path).
const fs::path& OrbitDataset() {
  return serdp::test::SimDataset("stereo_slam_orbit_data", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.frames = 150;
  });
}

// Issue 8's bounds: Sim(3) scale in 0.99..1.01 with no scale correction and SE(3) ATE < 1 % of
// the 0.75 m radius. Before the illumination normalisation (the head's own lights move the
// shading with the camera, which direct tracking read as motion) this run gave scale 0.9745,
// ATE 12.0 mm; with it 0.997 / 1.8 mm (docs/stereo.md).
constexpr double kMinScale = 0.99, kMaxScale = 1.01;
constexpr double kMaxAte = 0.0075;  // m
// Real time drops frames when the machine is busy (counted), but must track at least
// kMinRtPoses, and the same bounds apply (measured at load average 8: 86 of 150 dropped, scale
// 0.998, ATE 1.2 mm; at load 14: 115 dropped, 0.9993, 0.8 mm).
constexpr size_t kMinRtPoses = 30;

using OrbitScore = GtScore;
OrbitScore Score(const Trajectory& traj) { return ScoreAgainst(OrbitDataset() / "groundtruth.tum", traj); }

TEST(StereoSlam, SimulatedOrbitMetricScaleSequential) {
  auto src = OpenEurocSource(OrbitDataset() / "mav0");
  const RunResult r = RunSequential(*src, StereoSlamOptions{});
  const OrbitScore s = Score(r.traj);
  spdlog::info("orbit sequential: {} poses, {} keyframes, ATE(SE3) {:.5f} m, sim3 scale {:.5f}, path ratio {:.5f}",
               s.pairs, r.keyframes.size(), s.ate_se3, s.scale, s.path_ratio);
  EXPECT_GE(s.pairs, 145u);
  EXPECT_GT(s.scale, kMinScale);
  EXPECT_LT(s.scale, kMaxScale);
  EXPECT_LT(s.ate_se3, kMaxAte);
  for (double k : r.scales) EXPECT_DOUBLE_EQ(k, 1.0);
  EXPECT_EQ(r.health.verdict, HealthVerdict::kOk) << r.health.Warning();
  // Offline threaded (issue 22): the sequential keyframes and trajectory (tolerance 1 um).
  StereoSlamOptions th;
  th.slam.threaded = true;
  auto src2 = OpenEurocSource(OrbitDataset() / "mav0");
  const RunResult t = RunSlam(*src2, th);
  const double diff = MaxPositionDifference(r.traj, t.traj);
  spdlog::info(
      "orbit threaded: {} keyframes (sequential {}), max difference {:.2e} m; waited: tracking {:.0f} ms, "
      "mapping {:.0f} ms",
      t.keyframes.size(), r.keyframes.size(), diff, t.timing.slam.tracking_wait_ms, t.timing.slam.mapping_wait_ms);
  EXPECT_EQ(t.keyframes.size(), r.keyframes.size());
  EXPECT_LT(diff, 1e-6);
  EXPECT_EQ(t.timing.slam.frames_not_mapped, 0);
}

TEST(StereoSlam, SimulatedOrbitRealtimeCli) {
  const fs::path out = serdp::test::TempDir() / "stereo_slam_orbit_rt";
  const std::string cmd = (serdp::test::ToolDir() / "lsd_slam_cli").string() + " " +
                          (OrbitDataset() / "mav0").string() + " --realtime -q -o " + out.string() + " --gt " +
                          (OrbitDataset() / "groundtruth.tum").string();
  std::string stdout_text;
  ASSERT_EQ(serdp::test::RunCommand(cmd, &stdout_text), 0) << cmd << "\n" << stdout_text;
  for (const char* f :
       {"trajectory.tum", "keyframes.tum", "cloud.ply", "stats.json", "options.yaml", "stereo_options.yaml"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string js = ReadAll(out / "stats.json");
  const double scale = JsonNumber(js, "sim3_scale");
  const double dropped = JsonNumber(js, "frames_dropped");
  const double frames = JsonNumber(js, "frames");
  EXPECT_EQ(frames, 150);
  // Real-time drops are allowed (counted): every pair read is either taken or dropped.
  const double processed = JsonNumber(js, "frames_processed");
  EXPECT_EQ(processed + dropped, frames);
  // Only the pairs taken are decoded (plus a prefetch guess the pacing then skipped, counted).
  EXPECT_EQ(JsonNumber(js, "pairs_decoded") - JsonNumber(js, "pairs_decoded_unused"), processed);
  EXPECT_LE(JsonNumber(js, "pairs_decoded_unused"), dropped);
  const Trajectory traj = ReadTumTrajectory(out / "trajectory.tum");
  EXPECT_EQ(static_cast<double>(traj.size()) + dropped + JsonNumber(js, "tracking_losses"), frames);
  // Tracking latency of the taken frames (item 7): present and ordered.
  const double p50 = JsonNumber(js, "p50"), p99 = JsonNumber(js, "p99");
  EXPECT_GT(p50, 0);
  EXPECT_LE(p50, p99);
  const OrbitScore s = Score(traj);
  spdlog::info("orbit realtime: {} poses ({} dropped), ATE(SE3) {:.5f} m, sim3 scale {:.5f} (stats.json {:.5f})",
               s.pairs, dropped, s.ate_se3, s.scale, scale);
  EXPECT_NEAR(scale, s.scale, 1e-6);
  // A run that tracks (almost) nothing must fail, however loaded the machine: it runs alone
  // (RUN_SERIAL), and even at load 14 it tracked 35 frames.
  ASSERT_GE(s.pairs, kMinRtPoses) << dropped << " of " << frames << " frames dropped";
  EXPECT_GT(s.scale, kMinScale);
  EXPECT_LT(s.scale, kMaxScale);
  EXPECT_LT(s.ate_se3, kMaxAte);
}

TEST(StereoSlam, CliErrors) {
  const std::string tool = (serdp::test::ToolDir() / "lsd_slam_cli").string();
  std::string o;
  EXPECT_EQ(serdp::test::RunCommand(tool + " /nonexistent/mav0 -q -o " + (serdp::test::TempDir() / "x").string(), &o),
            66);
  EXPECT_EQ(serdp::test::RunCommand(tool + " --bogus", &o), 2);
  EXPECT_EQ(serdp::test::RunCommand(tool + " --depth-matcher sgbm " + serdp::test::TempDir().string(), &o), 2);
  EXPECT_EQ(serdp::test::RunCommand(tool + " --left " + serdp::test::TempDir().string(), &o), 2);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
