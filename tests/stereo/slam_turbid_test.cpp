// Issue 16 item 6: stereo SLAM in turbid water. At 0.5 /m the tank orbit tracks within 10 mm and
// is reported ok; at 1.0 and 2.5 /m it either tracks within that bound or says it does not:
// no frame the tracking health calls ok (HealthReport::frame_verdicts) may be more than 10 mm
// off. Reduced runs (320x240, 20 fps, 150 frames), sequential; docs/lsdslam.md, "Tracking health".
#include <set>

#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

constexpr double kBound = 0.010;  // m, the SE(3) ATE bound

const fs::path& TurbidOrbit(double c) {
  static std::map<int, fs::path> dirs;
  const int key = static_cast<int>(c * 10);
  if (!dirs.count(key))
    dirs[key] = serdp::test::SimDataset("slam_turbid_" + std::to_string(key), [c](sim::DatasetOptions& o) {
      o.head.sonar_rate = 0;
      o.frames = 150;
      o.head.cameras.turbidity = c;
    });
  return dirs[key];
}

struct TurbidRun {
  RunResult r;
  GtScore all;
  size_t ok = 0;
  double worst_ok = 0;  // m, the worst confident frame after aligning the confident frames
};

TurbidRun RunTurbid(double c) {
  const fs::path& d = TurbidOrbit(c);
  auto src = OpenEurocSource(d / "mav0");
  TurbidRun t;
  t.r = RunSequential(*src, StereoSlamOptions{});
  if (t.r.traj.size() >= 3) t.all = ScoreAgainst(d / "groundtruth.tum", t.r.traj);  // else all lost
  const HealthReport& h = t.r.health;
  std::set<double> ok_t;
  for (size_t i = 0; i < t.r.frame_health.size() && i < h.frame_verdicts.size(); ++i)
    if (h.frame_verdicts[i] == HealthVerdict::kOk) ok_t.insert(t.r.frame_health[i].timestamp);
  Trajectory ok;
  for (const auto& p : t.r.traj)
    if (ok_t.count(p.t)) ok.push_back(p);
  t.ok = ok.size();
  if (ok.size() >= 3) {
    eval::ApeOptions ao;
    ao.align = eval::AlignMode::kSe3;
    const auto ape =
        eval::ComputeApe(eval::ReadPoseTrack(d / "groundtruth.tum"), eval::PoseTrack::FromTrajectory(ok), ao);
    for (double e : ape.errors) t.worst_ok = std::max(t.worst_ok, e);
  }
  spdlog::info(
      "turbidity {:.1f} /m: {} poses, ATE(SE3) {:.4f} m, scale {:.4f}; health {} ({} ok, {} degraded, {} lost), "
      "depth check share median {:.3f} min {:.3f}; worst ok frame {:.4f} m",
      c, t.all.pairs, t.all.ate_se3, t.all.scale, ToString(h.verdict), h.frames_ok, h.frames_degraded, h.frames_lost,
      h.depth_check_share_median, h.depth_check_share_min, t.worst_ok);
  return t;
}

TEST(StereoSlamTurbid, HalfPerMetreTracksAndIsOk) {
  const TurbidRun t = RunTurbid(0.5);
  EXPECT_GE(t.all.pairs, 145u);
  EXPECT_LT(t.all.ate_se3, kBound);
  EXPECT_EQ(t.r.health.verdict, HealthVerdict::kOk) << t.r.health.Warning();
}

// At 1.0 /m the orbit came out 308 mm off at scale 2.28 with every frame ok: the fresh stereo
// covered 8-10 % of the depth the tracking used (0.21-0.57 on the clear scenes), so the depth
// check could not see the wrong motion. Now those frames are degraded.
void ExpectNeverConfidentlyWrong(double c) {
  const TurbidRun t = RunTurbid(c);
  ASSERT_FALSE(t.r.frame_health.empty());
  if (t.all.pairs >= 3 && t.all.ate_se3 < kBound) return;  // tracked within the bound: fine either way
  EXPECT_NE(t.r.health.verdict, HealthVerdict::kOk);
  EXPECT_FALSE(t.r.health.Warning().empty());
  EXPECT_LT(t.worst_ok, kBound) << t.ok << " frames reported ok";
}

TEST(StereoSlamTurbid, OnePerMetreIsNeverConfidentlyWrong) { ExpectNeverConfidentlyWrong(1.0); }
TEST(StereoSlamTurbid, TwoAndAHalfPerMetreIsNeverConfidentlyWrong) { ExpectNeverConfidentlyWrong(2.5); }

}  // namespace
}  // namespace serdp::lsdslam::stereo
