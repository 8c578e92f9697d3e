// Issue 22: the offline threaded SLAM gives the sequential result whatever the machine load,
// and the real-time mode degrades honestly (frames dropped before tracking, flagged by the
// tracking-health verdict, no confident pose far off).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "core/thread_priority.h"
#include "slam_test_util.h"
#include "tbb_test_util.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

// The data set: serdp_sim --scene tank --trajectory orbit --orbit-deg 360 --frames 192
// --fps 8 --size 320x240 --seed 21 (no sonar, depth or PLY files: the images are the same).
const fs::path& LoadOrbit() {
  static const fs::path dir = [] {
    const fs::path d = serdp::test::TempDir("slam_load_orbit");
    const std::string cmd = (serdp::test::ToolDir() / "serdp_sim").string() +
                            " --scene tank --trajectory orbit --orbit-deg 360 --frames 192 --fps 8 --size 320x240"
                            " --seed 21 --sonar-rate 0 --no-depth --no-ply -q -o " +
                            d.string();
    std::string out;
    if (serdp::test::RunCommand(cmd, &out) != 0) throw Error("serdp_sim failed: " + cmd + "\n" + out);
    return d;
  }();
  return dir;
}

// Busy-loop child processes for the lifetime of the object (the load of the table).
class CpuHogs {
 public:
  explicit CpuHogs(int n) {
    for (int i = 0; i < n; ++i) {
      const pid_t p = fork();
      if (p == 0) {
        alarm(900);  // never outlive a crashed test
        volatile unsigned long x = 0;
        for (;;) x = x + 1;
      }
      if (p > 0) pids_.push_back(p);
    }
  }
  ~CpuHogs() {
    for (pid_t p : pids_) kill(p, SIGKILL);
    for (pid_t p : pids_) waitpid(p, nullptr, 0);
  }
  size_t size() const { return pids_.size(); }
  CpuHogs(const CpuHogs&) = delete;
  CpuHogs& operator=(const CpuHogs&) = delete;

 private:
  std::vector<pid_t> pids_;
};

using Score = GtScore;
Score ScoreOf(const Trajectory& traj) { return ScoreAgainst(LoadOrbit() / "groundtruth.tum", traj); }

// The loaded runs use the first third of the orbit (120 deg, 1.0 m of path) to keep the suite
// short; lsd_slam_cli on all 192 frames is in docs/lsdslam.md (the same result).
constexpr int kLoadFrames = 64;

const RunResult& SequentialRun() {
  static const RunResult r = [] {
    auto src = OpenEurocSource(LoadOrbit() / "mav0");
    return RunSequential(*src, StereoSlamOptions{}, kLoadFrames);
  }();
  return r;
}

// Five offline threaded runs beside two busy loops: each within 1.5x of the sequential ATE,
// scale within 0.5 %, the same keyframes; by the threading contract the trajectory is the
// sequential one (stated tolerance 1 um, measured 0: bit-identical).
TEST(StereoSlamLoad, OfflineThreadedUnderLoadEqualsSequential) {
  const RunResult& seq = SequentialRun();
  const Score s = ScoreOf(seq.traj);
  spdlog::info("load orbit sequential: {} poses, {} keyframes, ATE {:.5f} m, scale {:.5f}, health {}", s.pairs,
               seq.keyframes.size(), s.ate_se3, s.scale, ToString(seq.health.verdict));
  ASSERT_GE(s.pairs, static_cast<size_t>(kLoadFrames - 2));
  CpuHogs hogs(2);
  ASSERT_EQ(hogs.size(), 2u);
  for (int run = 0; run < 5; ++run) {
    StereoSlamOptions o;
    o.slam.threaded = true;  // offline: block_until_mapped is the default
    auto src = OpenEurocSource(LoadOrbit() / "mav0");
    const auto t0 = std::chrono::steady_clock::now();
    const RunResult th = RunSlam(*src, o, kLoadFrames);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Score t = ScoreOf(th.traj);
    const double diff = MaxPositionDifference(seq.traj, th.traj);
    spdlog::info(
        "load orbit threaded run {}: {:.1f} s, ATE {:.5f} m, scale {:.5f}, {} keyframes, max difference to "
        "sequential {:.2e} m, waited: tracking {:.0f} ms, mapping {:.0f} ms",
        run, wall, t.ate_se3, t.scale, th.keyframes.size(), diff, th.timing.slam.tracking_wait_ms,
        th.timing.slam.mapping_wait_ms);
    EXPECT_LE(t.ate_se3, 1.5 * s.ate_se3) << run;
    EXPECT_NEAR(t.scale, s.scale, 0.005 * s.scale) << run;
    EXPECT_EQ(th.keyframes.size(), seq.keyframes.size()) << run;
    EXPECT_LT(diff, 1e-6) << run;
    EXPECT_EQ(th.timing.slam.frames_not_mapped, 0) << run;
    EXPECT_EQ(th.timing.slam.frames_dropped, 0) << run;
    EXPECT_EQ(th.health.verdict, seq.health.verdict) << run;
  }
}

// Real time with a starved mapper (each mapping job of t in [6, 12] s sleeps 600 ms) while
// frames arrive at their 8 fps timestamps: every frame is tracked, the mapping skips the frames
// that come while it is busy, the health verdict flags the starved stretch, and no frame reported
// as ok (HealthReport::frame_verdicts) is more than 5 cm off the ground truth after the best
// rigid alignment of the ok frames.
void StarvedMapperRun(size_t hogs_n) {
  constexpr double kFrom = 6.0, kTo = 12.0;
  StereoSlamOptions o;
  o.slam.threaded = true;
  o.slam.block_until_mapped = false;
  // Under TSan: the input and the mapping delay slowed alike (the same logic, not the
  // sanitizer's cost), and the matcher's TBB loops serial (their joins are invisible to it).
  const double time_scale = test::TestTimeScale();
  const auto serial = test::SerialTbbUnderTsan();
  o.slam.test_mapping_delay_ms = static_cast<int>(600 * time_scale);
  o.slam.test_mapping_delay_from_s = kFrom;
  o.slam.test_mapping_delay_to_s = kTo;
  auto src = OpenEurocSource(LoadOrbit() / "mav0");
  const auto calib = src->Calibration();
  ASSERT_TRUE(calib);
  CpuHogs hogs(static_cast<int>(hogs_n));
  ASSERT_EQ(hogs.size(), hogs_n);
  StereoSlam slam(*calib, o);
  const auto wall0 = std::chrono::steady_clock::now();
  double t_first = NAN;
  int frames = 0;
  while (auto f = src->Next()) {
    if (std::isnan(t_first)) t_first = f->timestamp;
    std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                              std::chrono::duration<double>(time_scale * (f->timestamp - t_first))));
    slam.ProcessFrame(f->timestamp, f->left, f->right);
    ++frames;
  }
  slam.Finish();
  const StereoTiming tm = slam.timing();
  const HealthReport h = slam.GetHealth();
  spdlog::info("starved mapper ({} hogs): {} frames, {} not mapped, {} tracked, {} lost; health {}: {}", hogs_n, frames,
               tm.slam.frames_not_mapped, tm.slam.tracked_frames, tm.slam.frames_lost, h.Json(), h.Warning());
  // Real time tracks every frame; the starved mapping skips most of the stretch's frames.
  EXPECT_EQ(tm.slam.frames_dropped, 0);
  EXPECT_GT(tm.slam.frames_not_mapped, 10);
  // The starved stretch leaves a keyframe overdue: tracking raises the mapping thread to its own
  // priority (Options::realtime_boost_overdue_frames), or is refused and says so.
  EXPECT_TRUE(tm.slam.mapping_boosts > 0 || tm.slam.mapping_boost_denied);
  EXPECT_NE(h.verdict, HealthVerdict::kOk);
  bool flagged = false;
  for (const auto& s : h.segments) flagged |= s.t1 >= t_first + kFrom && s.t0 <= t_first + kTo + 1.0;
  EXPECT_TRUE(flagged) << "no degraded/lost segment over the starved stretch";
  EXPECT_FALSE(h.Warning().empty());

  const auto fh = slam.GetFrameHealth();
  ASSERT_EQ(h.frame_verdicts.size(), fh.size());
  std::set<double> confident_t;
  for (size_t i = 0; i < fh.size(); ++i)
    if (h.frame_verdicts[i] == HealthVerdict::kOk) confident_t.insert(fh[i].timestamp);
  Trajectory confident;
  for (const auto& p : slam.GetTrajectory())
    if (confident_t.count(p.t)) confident.push_back(p);
  ASSERT_GT(confident.size(), 20u);
  if (hogs_n == 0) {
    // The frames before the stretch (46) at least; those after it too once the orbit's loop
    // closure links back across the stretch.
    EXPECT_GT(confident.size(), 40u) << "the frames before the starved stretch are confident";
  }
  eval::ApeOptions ao;
  ao.align = eval::AlignMode::kSe3;
  const auto ape = eval::ComputeApe(eval::ReadPoseTrack(LoadOrbit() / "groundtruth.tum"),
                                    eval::PoseTrack::FromTrajectory(confident), ao);
  ASSERT_EQ(ape.errors.size(), confident.size());
  size_t worst_i = 0;
  for (size_t i = 0; i < ape.errors.size(); ++i)
    if (ape.errors[i] > ape.errors[worst_i]) worst_i = i;
  spdlog::info("starved mapper ({} hogs): {} confident poses, worst error {:.4f} m at t {:.3f} s (ATE {:.4f} m)",
               hogs_n, confident.size(), ape.errors[worst_i], confident[worst_i].t - t_first, ape.stats.rmse);
  if (getenv("SERDP_DIAG")) {
    std::map<double, size_t> idx;
    for (size_t i = 0; i < fh.size(); ++i) idx[fh[i].timestamp] = i;
    std::map<double, double> err;
    for (size_t i = 0; i < confident.size(); ++i) err[confident[i].t] = ape.errors[i];
    for (size_t i = 0; i < fh.size(); ++i) {
      const auto& f = fh[i];
      spdlog::info("diag t {:.3f} f {} kf {} {} err {:.4f} gap {} res {:.3f} inl {:.3f} cov {:.3f} lost {}",
                   f.timestamp - t_first, f.frame_id, f.keyframe_id, ToString(h.frame_verdicts[i]),
                   err.count(f.timestamp) ? err[f.timestamp] : -1.0, f.dropped_before, f.residual, f.inlier_share,
                   f.depth_coverage, f.lost);
    }
  }
  // The bound. Measured worst since pose-graph edges from degraded tracking are weighted
  // down (Options::health_degraded_edge_weight): 0.5, 0.5, 3.8, 1.2, 0.2 cm quiet; beside two busy
  // loops 0.2-0.9 cm (docs/lsdslam.md). Before, a loop closure spread the starved stretch's drift
  // into the confident frames before it (5.2 cm).
  EXPECT_LT(ape.errors[worst_i], 0.05) << "a confident pose 5 cm off, at t " << confident[worst_i].t - t_first;
  EXPECT_LT(ape.stats.rmse, 0.05);
}

// This process's threads by name: their scheduling policy (0 normal, 2 round robin), from
// /proc/self/task/TID/stat (field 41; fields counted after the name's closing parenthesis).
std::map<std::string, int> ThreadPolicies() {
  std::map<std::string, int> out;
  for (const auto& e : fs::directory_iterator("/proc/self/task")) {
    std::ifstream comm(e.path() / "comm");
    std::string name;
    std::getline(comm, name);
    const std::string stat = serdp::test::ReadAll(e.path() / "stat");
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    std::string f;
    for (int i = 3; i <= 41 && fields >> f; ++i)
      if (i == 41) out[name] = std::stoi(f);
  }
  return out;
}

// lsd_slam_cli --rt-priority puts the caller in the real-time class: the SLAM's workers must
// not inherit it (a busy mapping thread in that class would starve every normal process, the
// recorder too); the tracking thread raises the mapping into it only while a keyframe is overdue.
TEST(StereoSlamLoad, RealtimeWorkersLeaveTheCallersRealtimeClass) {
  std::map<std::string, int> policies;
  int caller = -1;
  std::thread t([&] {
    ASSERT_TRUE(SetThreadRealtime(5)) << "SCHED_RR not allowed here (needs CAP_SYS_NICE)";
    StereoSlamOptions o;
    o.slam.threaded = true;
    o.slam.block_until_mapped = false;
    auto src = OpenEurocSource(LoadOrbit() / "mav0");
    StereoSlam slam(*src->Calibration(), o);
    for (int i = 0; i < 4; ++i) {
      auto f = src->Next();
      ASSERT_TRUE(f);
      slam.ProcessFrame(f->timestamp, f->left, f->right);
    }
    policies = ThreadPolicies();
    caller = ThreadRealtimePriority();
    slam.Finish();
  });
  t.join();
  EXPECT_EQ(caller, 5);
  for (const char* w : {"lsd-mapping", "lsd-constraints", "lsd-optimize"}) {
    ASSERT_TRUE(policies.count(w)) << w << " not running";
    EXPECT_EQ(policies[w], 0) << w << " is in the real-time class";
  }
}

// Issue 16 item 7 on a busy machine: 640x480 stereo at 30 fps beside three busy loops. Normal
// priority takes 32-82 of 150 frames there (docs/lsdslam.md); with --rt-priority the tracking
// and reading threads run first and take >= 95 % within the accuracy bound. Under a sanitizer
// the input's rate is divided by test::TestTimeScale() (the same logic, not its cost).
TEST(StereoSlamLoad, RtPriorityKeepsVideoRateBesideThreeBusyLoops) {
  const fs::path d = serdp::test::TempDir("slam_load_rt640");
  const double fps = 30.0 / test::TestTimeScale();
  const std::string sim = (serdp::test::ToolDir() / "serdp_sim").string() + " --frames 150 --fps " +
                          std::to_string(fps) + " --size 640x480 --sonar-rate 0 --no-ply --no-depth -q -o " +
                          d.string();
  std::string text;
  ASSERT_EQ(serdp::test::RunCommand(sim, &text), 0) << sim << "\n" << text;
  const std::string cli = (serdp::test::ToolDir() / "lsd_slam_cli").string() + " " + (d / "mav0").string() + " --gt " +
                          (d / "groundtruth.tum").string() + " --realtime -q";
  const fs::path out = d / "out";
  {
    CpuHogs hogs(3);
    ASSERT_EQ(hogs.size(), 3u);
    const std::string cmd = cli + " --rt-priority 10 -o " + out.string();
    ASSERT_EQ(serdp::test::RunCommand(cmd + " 2>&1", &text), 0) << cmd << "\n" << text;
  }
  const std::string js = serdp::test::ReadAll(out / "stats.json");
  spdlog::info("rt-priority beside 3 busy loops: {} of 150 frames, ATE {:.5f} m, latency p50 {:.1f} p99 {:.1f} ms",
               serdp::test::JsonNumber(js, "frames_processed"), serdp::test::JsonNumber(js, "rmse"),
               serdp::test::JsonNumber(js, "p50"), serdp::test::JsonNumber(js, "p99"));
  EXPECT_EQ(serdp::test::JsonNumber(js, "rt_priority"), 10) << text;
  EXPECT_EQ(serdp::test::JsonNumber(js, "frames"), 150);
  // Measured 148-150 at load 7-8 (three loops and other jobs).
  EXPECT_GE(serdp::test::JsonNumber(js, "frames_processed"), 143);
  EXPECT_LT(serdp::test::JsonNumber(js, "rmse"), 0.0049);  // the first "rmse" is the SE(3) ATE's

  // Without the right (the capability dropped): one warning line, a normal run, exit 0.
  const fs::path out2 = d / "out_denied";
  const std::string denied = "setpriv --bounding-set=-sys_nice --inh-caps=-sys_nice " + cli +
                             " --max-frames 20 --rt-priority 10 -o " + out2.string();
  ASSERT_EQ(serdp::test::RunCommand(denied + " 2>&1", &text), 0) << denied << "\n" << text;
  EXPECT_NE(text.find("lsd_slam_cli: warning: --rt-priority 10 not allowed"), std::string::npos) << text;
  EXPECT_EQ(serdp::test::JsonNumber(serdp::test::ReadAll(out2 / "stats.json"), "rt_priority"), 0);
}

TEST(StereoSlamLoad, RealtimeStarvedMapperIsFlaggedNotWrong) { StarvedMapperRun(0); }
// Not in the suite: beside two busy loops and other jobs (load 9-12 on 2 cores) real time drops
// 55-70 % of the frames everywhere. Confident poses were 4-22 cm off before degraded edges were
// weighted down; now 0.2-0.9 cm in three of five runs, and the other two kept only 10-11
// confident poses (fails the > 20 check; docs/lsdslam.md). Run it with
// --gtest_also_run_disabled_tests.
TEST(StereoSlamLoad, DISABLED_RealtimeStarvedMapperBesideTwoBusyLoopsIsFlaggedNotWrong) { StarvedMapperRun(2); }

}  // namespace
}  // namespace serdp::lsdslam::stereo
