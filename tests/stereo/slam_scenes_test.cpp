// Issue 16, item 3: scenes unlike ours. The stereo SLAM with its defaults (no flag but the
// input and the calibration) on serdp_sim scenes and rigs that break the tank orbit's
// assumptions: flat-shaded untextured objects on a uniform floor seen from 0.3-0.5 m (cad), a
// wider baseline, another focal length. Bounds: Sim(3) scale within 1 %, SE(3) ATE below 0.5 %
// of the path (the issue's), on reduced runs (320x240, 20 fps, 150 frames). Measured numbers and
// the cad failure analysis: docs/lsdslam.md, "Scenes unlike ours".
#include "cad_dataset.h"
#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

constexpr int kFrames = 150;  // 7.5 s of the gantry's 10 s sweep at 20 fps: about 107 deg

struct SceneRun {
  GtScore score;
  double path_m = 0;
  size_t keyframes = 0;
  HealthVerdict verdict = HealthVerdict::kOk;
  std::string warning;
};

SceneRun RunOn(const fs::path& dataset, const StereoSlamOptions& options = {}) {
  auto src = OpenEurocSource(dataset / "mav0");
  const RunResult r = RunSequential(*src, options);
  SceneRun s;
  s.score = ScoreAgainst(dataset / "groundtruth.tum", r.traj);
  const Trajectory gt = ReadTumTrajectory(dataset / "groundtruth.tum");
  for (size_t i = 1; i < gt.size(); ++i) s.path_m += (gt[i].p - gt[i - 1].p).norm();
  s.keyframes = r.keyframes.size();
  s.verdict = r.health.verdict;
  s.warning = r.health.Warning();
  spdlog::info(
      "{}: {} poses, {} keyframes, path {:.3f} m, ATE(SE3) {:.5f} m = {:.3f} % of the path, sim3 scale "
      "{:.5f}, path ratio {:.5f}",
      dataset.filename().string(), s.score.pairs, s.keyframes, s.path_m, s.score.ate_se3,
      100 * s.score.ate_se3 / s.path_m, s.score.scale, s.score.path_ratio);
  return s;
}

void ExpectIssueBounds(const SceneRun& s, double max_ate_share = 0.005) {
  EXPECT_GE(s.score.pairs, static_cast<size_t>(kFrames * 97 / 100));
  EXPECT_NEAR(s.score.scale, 1.0, 0.01);
  EXPECT_LT(s.score.ate_se3, max_ate_share * s.path_m);
}

sim::DatasetOptions& Base(sim::DatasetOptions& o) {
  o.head.sonar_rate = 0;
  o.frames = kFrames;
  return o;
}

// Flat-shaded untextured boxes and a sphere on a uniform grey floor, 0.3-0.5 m away (the cad
// preset's close gantry: arm 0.3 m, head 0.25 m up; 0.56 m of path).
// Not met yet, so out of the suite (run with --gtest_also_run_disabled_tests): with the stereo
// defaults (occluded margin 0.02 on both sides of depth edges, tracking blur 1 px) ATE 7.1 mm =
// 1.27 % of the path, scale 1.029 (before them 28.6 mm, 1.176; semi-dense matcher 82.9 mm,
// 1.605; with tracking_right_view 17.6 mm, 1.105; without the illumination normalisation 6.5 mm,
// 1.015, but the tank orbit needs it). Metric stereo features between keyframes are no fix:
// their relative poses are worse than the direct chain's here (stereo/cad_features). Diagnosis
// and harnesses: docs/lsdslam.md, tests/lsdslam/cad_tracking_test.cpp.
TEST(StereoSlamScenes, DISABLED_CadFlatShadedNearObjects) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_cad", [](sim::DatasetOptions& o) {
    CadDatasetOptions(o);
    ASSERT_EQ(o.frames, kFrames);
  });
  ExpectIssueBounds(RunOn(d));
}

// The cad scene at 960x720, the first 90 frames: every frame tracked. The depth map's gradient
// thresholds follow the width (Options::gradient_reference_width, stereo default 320); with fixed
// ones the depth-pixel share fell under min_good_per_all and tracking was lost at frame 76 for
// good (and at 1280x960 11 times; docs/lsdslam.md, "Sixth pass on cad"). Accuracy is not
// asserted here: the full 150 frames give 4.75 mm, scale 1.015 (the cad case above is the bound).
TEST(StereoSlamScenes, CadAt960x720TracksEveryFrame) {
  constexpr int kCadFrames = 90;
  const fs::path& d = serdp::test::SimDataset("slam_scene_cad960", [](sim::DatasetOptions& o) {
    CadDatasetOptions(o);
    o.frames = kCadFrames;
    o.head.cameras.width = 960;
    o.head.cameras.height = 720;
  });
  auto src = OpenEurocSource(d / "mav0");
  const RunResult r = RunSequential(*src, StereoSlamOptions{});
  const GtScore score = ScoreAgainst(d / "groundtruth.tum", r.traj);
  spdlog::info("cad 960x720: {} of {} frames tracked, {} keyframes, health {}, ATE(SE3) {:.5f} m, sim3 scale {:.5f}",
               r.traj.size(), kCadFrames, r.keyframes.size(), ToString(r.health.verdict), score.ate_se3, score.scale);
  EXPECT_EQ(r.traj.size(), static_cast<size_t>(kCadFrames)) << "frames lost";
  EXPECT_NE(r.health.verdict, HealthVerdict::kLost);
}

// The textured tank from a close gantry (arm 0.3 m, head 0.33 m up): the floor and objects
// 0.33-0.5 m away for most of the arc (median depth 0.46-0.49 m; the cinderblock's top comes to
// 0.18 m at the end, beyond the default --min-depth 0.25 m). 0.56 m of path.
TEST(StereoSlamScenes, CloseTexturedObjects) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_close", [](sim::DatasetOptions& o) {
    Base(o).head.gantry.arm_radius = 0.3;
    o.head.gantry.head_height = 0.33;
  });
  ExpectIssueBounds(RunOn(d));
}

// The same with StereoSlamOptions::tracking_right_view (off by default: it doubles the tracking
// CPU and does not help cad): every frame also tracked against its own right image. Measured
// 0.70 mm, scale 0.9977 (defaults: 1.06 mm, 0.9948).
TEST(StereoSlamScenes, CloseTexturedObjectsRightView) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_close", [](sim::DatasetOptions& o) {
    Base(o).head.gantry.arm_radius = 0.3;
    o.head.gantry.head_height = 0.33;
  });
  StereoSlamOptions o;
  o.tracking_right_view = true;
  ExpectIssueBounds(RunOn(d, o));
}

// The tank orbit with twice the baseline (0.3 m): disparities up to ~140 px at 320x240.
TEST(StereoSlamScenes, WideBaseline) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_wide_baseline", [](sim::DatasetOptions& o) {
    Base(o).head.cameras.baseline = 0.3;
    o.head.extrinsic = sim::DefaultSonarExtrinsic(0.3);
  });
  ExpectIssueBounds(RunOn(d));
}

// The tank orbit through a narrow lens: 40 deg horizontal field of view (f = 1.37 x width,
// against the default 0.85 x width).
TEST(StereoSlamScenes, NarrowFieldOfView) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_narrow_fov", [](sim::DatasetOptions& o) {
    Base(o).head.cameras.focal_px = o.head.cameras.width / 2.0 / std::tan(20.0 * 3.14159265358979323846 / 180.0);
  });
  ExpectIssueBounds(RunOn(d));
}

// StereoSlamOptions::tracking_blur_maps false: the blur is the tracking's alone and the mapping
// keeps the unblurred normalised image, so more pixels pass min_use_grad and the keyframe maps
// are denser (the fusion demo's vision IoU 0.708 -> 0.725). The tank orbit, 40 frames: measured
// 20 408 -> 26 708 cloud points, ATE 0.39 -> 0.48 mm.
TEST(StereoSlamScenes, TrackingOnlyBlurKeepsTheMapsDense) {
  const fs::path& d = serdp::test::SimDataset("slam_scene_tracking_blur", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.frames = 40;
  });
  StereoSlamOptions o;
  ASSERT_TRUE(o.tracking_blur_maps);
  ASSERT_GT(o.tracking_blur_px, 0);
  auto src = OpenEurocSource(d / "mav0");
  const RunResult shared = RunSequential(*src, o);
  o.tracking_blur_maps = false;
  src = OpenEurocSource(d / "mav0");
  const RunResult split = RunSequential(*src, o);
  const GtScore a = ScoreAgainst(d / "groundtruth.tum", shared.traj),
                b = ScoreAgainst(d / "groundtruth.tum", split.traj);
  spdlog::info("blur in the maps: {} cloud points, ATE {:.5f} m; tracking only: {} points, ATE {:.5f} m",
               shared.cloud.size(), a.ate_se3, split.cloud.size(), b.ate_se3);
  EXPECT_GT(split.cloud.size(), shared.cloud.size() * 23 / 20);
  EXPECT_EQ(b.pairs, a.pairs);
  EXPECT_LT(b.ate_se3, 7.5e-3);  // the orbit's bound
}

// Issue 16, item 5: mono under the simulator's default head lights (lights ride on the head, so
// the shading of every surface changes with the pose). The tank orbit at 30 fps, 300 frames
// (10 s, 120 deg of arm, 1.57 m of path), reduced to 320x240. Bound: Sim(3) ATE < 20 mm over
// >= 270 poses.
const fs::path& MonoLightsDataset() {
  return serdp::test::SimDataset("slam_mono_head_lights", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.head.cameras.fps = 30;
    o.frames = 300;
  });
}

using MonoInit = StereoSlamOptions::MonoInit;

struct MonoRun {
  GtScore score;
  StereoTiming timing;
};

MonoRun RunMono(bool stereo_init, MonoInit init) {
  auto src = OpenEurocSource(MonoLightsDataset() / "mav0");
  StereoSlamOptions o;
  o.mono = true;
  o.mono_stereo_init = stereo_init;
  o.mono_init = init;
  const RunResult r = RunSequential(*src, o);
  const GtScore s = ScoreAgainst(MonoLightsDataset() / "groundtruth.tum", r.traj);
  spdlog::info("mono, head lights, {} init: {} poses, {} keyframes, ATE(Sim3) {:.5f} m, sim3 scale {:.4f}",
               stereo_init ? "stereo" : (init == MonoInit::kTwoView ? "two-view" : "random"), s.pairs,
               r.keyframes.size(), s.ate_sim3, s.scale);
  return {s, r.timing};
}

// Honest mono, the default (--mono): the first keyframe's depth from two views of the left
// camera (lsdslam/stereo/two_view_init.h), the buffered frames tracked from it. Measured 3.6 mm
// here with the stereo defaults' occluded margin (2.7 mm without; 6.5 mm at 640x480),
// docs/lsdslam.md, "Mono under head lights".
TEST(StereoSlamMonoHeadLights, TwoViewInitialization) {
  const MonoRun r = RunMono(false, StereoSlamOptions{}.mono_init);
  ASSERT_EQ(StereoSlamOptions{}.mono_init, MonoInit::kTwoView);
  EXPECT_GT(r.timing.init_pair_frame, 10);  // a pair was found (no random fallback), after the slow start
  EXPECT_EQ(r.timing.init_frames, r.timing.init_pair_frame + 1);
  EXPECT_GE(r.score.pairs, 270u);
  EXPECT_LT(r.score.ate_sim3, 0.020);
}

// Upstream mono: random first keyframe. Fails (107 mm at 320x240, 86 mm at 640x480; with the
// lights off 69 mm): the random depth converges to a wrong shape (inverse depth 18 % off in the
// median, tilted top to bottom) and the scale drifts meanwhile, whatever the lighting.
// Out of the suite (run with --gtest_also_run_disabled_tests).
TEST(StereoSlamMonoHeadLights, DISABLED_RandomInitialization) {
  const GtScore s = RunMono(false, MonoInit::kRandom).score;
  EXPECT_GE(s.pairs, 270u);
  EXPECT_LT(s.ate_sim3, 0.020);
}

// The same with the first keyframe from the first pair's stereo (every later depth monocular):
// the head lights then cost little (5.6 mm).
TEST(StereoSlamMonoHeadLights, StereoSeededFirstKeyframe) {
  const GtScore s = RunMono(true, MonoInit::kRandom).score;
  EXPECT_GE(s.pairs, 270u);
  EXPECT_LT(s.ate_sim3, 0.020);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
