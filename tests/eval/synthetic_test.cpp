// Association, alignment and metrics on synthetic cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "core/error.h"
#include "eval/metrics.h"
#include "eval/plot.h"
#include "eval/pose_track.h"
#include "test_util.h"

namespace serdp::eval {
namespace {

// A wobbly 3D orbit, world_from_cam, at 30 Hz.
PoseTrack Orbit(size_t n, double t0 = 100.0, double dt = 1.0 / 30) {
  PoseTrack t;
  for (size_t i = 0; i < n; ++i) {
    const double a = 0.05 * static_cast<double>(i);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.75 * std::cos(a), 0.75 * std::sin(a), 0.2 * std::sin(3 * a));
    T.linear() = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    t.Add(t0 + dt * static_cast<double>(i), T);
  }
  return t;
}

Sim3 KnownSim3(double scale) {
  Sim3 s;
  s.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  s.t = Eigen::Vector3d(3.0, -1.5, 0.25);
  s.s = scale;
  return s;
}

PoseTrack Apply(const PoseTrack& in, const Sim3& s) {
  PoseTrack out = in;
  for (auto& T : out.poses) T = s.Apply(T);
  return out;
}

TEST(Umeyama, RecoversKnownSim3Exactly) {
  const auto gt = Orbit(200);
  const Sim3 truth = KnownSim3(0.873);
  // est = truth^-1 (gt) so aligning est onto gt must return truth.
  Eigen::Matrix3Xd src(3, 200), dst(3, 200);
  for (int i = 0; i < 200; ++i) {
    dst.col(i) = gt.Position(static_cast<size_t>(i));
    src.col(i) = truth.R.transpose() * (dst.col(i) - truth.t) / truth.s;
  }
  const Sim3 s = Umeyama(src, dst, true);
  EXPECT_NEAR(s.s, 0.873, 1e-12);
  EXPECT_LT((s.R - truth.R).norm(), 1e-12);
  EXPECT_LT((s.t - truth.t).norm(), 1e-12);
  const Sim3 r = Umeyama(src, dst, false);
  EXPECT_DOUBLE_EQ(r.s, 1.0);
}

TEST(Umeyama, RejectsDegenerateInput) {
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Zero(3, 5);
  EXPECT_THROW(Umeyama(p, p, false), InvalidArgument);
  Eigen::Matrix3Xd line(3, 5);
  for (int i = 0; i < 5; ++i) line.col(i) = Eigen::Vector3d(i, 2 * i, 0);
  EXPECT_THROW(Umeyama(line, line, false), InvalidArgument);
  EXPECT_THROW(Umeyama(p, Eigen::Matrix3Xd::Zero(3, 4), false), InvalidArgument);
}

TEST(Ape, Se3AndSim3OnTransformedCopy) {
  const auto gt = Orbit(300);
  // A rigidly moved copy: SE(3) alignment gives zero error.
  const auto rigid = Apply(gt, KnownSim3(1.0));
  auto r = ComputeApe(gt, rigid, {});
  EXPECT_LT(r.stats.max, 1e-9);
  EXPECT_LT((r.alignment.R - KnownSim3(1.0).R.transpose()).norm(), 1e-9);
  // A scaled copy (the report's 1/1.145 too-small trajectory): SE(3) leaves an error, Sim(3)
  // recovers the scale exactly.
  const auto small = Apply(gt, KnownSim3(1.0 / 1.145));
  ApeOptions o;
  r = ComputeApe(gt, small, o);
  EXPECT_GT(r.stats.rmse, 0.05);
  o.align = AlignMode::kSim3;
  r = ComputeApe(gt, small, o);
  EXPECT_NEAR(r.alignment.s, 1.145, 1e-9);
  EXPECT_LT(r.stats.max, 1e-9);
  // No alignment: the error is the plain distance.
  o.align = AlignMode::kNone;
  PoseTrack shifted = gt;
  for (auto& T : shifted.poses) T.translation() += Eigen::Vector3d(0, 0, 0.1);
  r = ComputeApe(gt, shifted, o);
  EXPECT_NEAR(r.stats.min, 0.1, 1e-12);
  EXPECT_NEAR(r.stats.max, 0.1, 1e-12);
}

TEST(Association, OffsetsAndMissingStamps) {
  // Reference at 100 Hz, estimate at 30 Hz with 3 ms jitter, a gap and an offset clock.
  std::vector<double> ref, est;
  for (int i = 0; i < 1000; ++i) ref.push_back(0.01 * i);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.003, 0.003);
  int expected = 0;
  for (int i = 0; i < 300; ++i) {
    const double t = i / 30.0;
    if (i >= 100 && i < 130) continue;     // a gap: these stamps are missing
    est.push_back(t + jitter(rng) + 5.0);  // estimate clock is 5 s ahead
    ++expected;
  }
  est.push_back(50.0);  // far outside the reference: never matched
  AssociationOptions o;
  o.offset = -5.0;
  auto pairs = AssociateStamps(ref, est, o);
  ASSERT_EQ(static_cast<int>(pairs.size()), expected);
  for (auto [r, e] : pairs) EXPECT_LE(std::abs(ref[r] - (est[e] - 5.0)), 0.01 + 1e-12);
  // Nearest, not just within range: 3 ms jitter on a 10 ms grid picks the closest sample.
  for (auto [r, e] : pairs) EXPECT_LE(std::abs(ref[r] - (est[e] - 5.0)), 0.005 + 1e-12);
  // With a wrong offset nothing overlaps.
  AssociationOptions wrong;
  wrong.offset = 100.0;
  EXPECT_TRUE(AssociateStamps(ref, est, wrong).empty());
  // A tighter max_diff drops pairs whose nearest neighbour is farther.
  o.max_diff = 0.001;
  auto tight = AssociateStamps(ref, est, o);
  EXPECT_LT(tight.size(), pairs.size());
  for (auto [r, e] : tight) EXPECT_LE(std::abs(ref[r] - (est[e] - 5.0)), 0.001 + 1e-12);
  // Argument order does not change the matched set.
  AssociationOptions back = o;
  back.offset = 5.0;
  auto swapped = AssociateStamps(est, ref, back);
  ASSERT_EQ(swapped.size(), tight.size());
  for (size_t k = 0; k < tight.size(); ++k) {
    EXPECT_EQ(swapped[k].first, tight[k].second);
    EXPECT_EQ(swapped[k].second, tight[k].first);
  }
}

TEST(Association, CompetingStampsFollowEvo) {
  // Two estimate stamps compete for one reference stamp. evo's first pass maps both to
  // reference 0; its second pass maps reference 0 back to the closer estimate (0), so evo
  // (and we) use the pair (0, 0) twice and never estimate pose 1.
  std::vector<double> ref = {1.0, 2.0, 3.0};
  std::vector<double> est = {1.004, 1.006, 3.0};
  auto pairs = AssociateStamps(ref, est, {});
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0], std::make_pair(size_t{0}, size_t{0}));
  EXPECT_EQ(pairs[1], std::make_pair(size_t{0}, size_t{0}));
  EXPECT_EQ(pairs[2], std::make_pair(size_t{2}, size_t{2}));
}

TEST(Rpe, FramesAndMetres) {
  const auto gt = Orbit(301);
  // Estimate drifts: every step is 2 % longer.
  PoseTrack est = gt;
  for (size_t i = 0; i < est.size(); ++i) est.poses[i].translation() = 1.02 * gt.poses[i].translation();
  RpeOptions o;
  o.delta = 10;
  auto r = ComputeRpe(gt, est, o);
  ASSERT_EQ(r.pairs.size(), 30u);
  EXPECT_EQ(r.pairs.front(), std::make_pair(size_t{0}, size_t{10}));
  // Relative error of a pair = 2 % of the relative translation, exactly.
  for (size_t k = 0; k < r.pairs.size(); ++k) {
    auto [i, j] = r.pairs[k];
    const double rel = (gt.poses[i].inverse() * gt.poses[j]).translation().norm();
    EXPECT_NEAR(r.errors[k], 0.02 * rel, 1e-12);
  }
  o.all_pairs = true;
  EXPECT_EQ(ComputeRpe(gt, est, o).pairs.size(), 291u);
  // Path-based pairs: each spans at least delta metres of the estimate's path.
  o.all_pairs = false;
  o.unit = DeltaUnit::kMeters;
  o.delta = 0.5;
  r = ComputeRpe(gt, est, o);
  ASSERT_GT(r.pairs.size(), 5u);
  for (auto [i, j] : r.pairs) {
    double path = 0;
    for (size_t k = i + 1; k <= j; ++k) path += (est.Position(k) - est.Position(k - 1)).norm();
    EXPECT_GE(path, 0.5);
    EXPECT_LT(path, 0.5 + 0.1);  // one step is ~0.04 m
  }
  o.delta = 1e6;
  EXPECT_THROW(ComputeRpe(gt, est, o), InvalidArgument);
}

TEST(Statistics, MatchesNumpyDefinitions) {
  const auto s = ErrorStatistics::From({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_THROW(ErrorStatistics::From({}), InvalidArgument);
}

TEST(Formats, RoundTripAndDetection) {
  const auto dir = test::TempDir("formats");
  const auto gt = Orbit(50, 1403715273.262142);
  WriteEurocTrajectory(dir / "a.csv", gt);
  WriteKittiTrajectory(dir / "b.txt", gt, dir / "b_times.txt");
  WriteTumTrajectory(dir / "c.tum", gt.ToTrajectory());
  EXPECT_EQ(DetectTrajectoryFormat(dir / "a.csv"), TrajectoryFormat::kEuroc);
  EXPECT_EQ(DetectTrajectoryFormat(dir / "b.txt"), TrajectoryFormat::kKitti);
  EXPECT_EQ(DetectTrajectoryFormat(dir / "c.tum"), TrajectoryFormat::kTum);
  for (const char* f : {"a.csv", "b.txt", "c.tum"}) {
    const auto back = ReadPoseTrack(dir / f);
    ASSERT_EQ(back.size(), gt.size()) << f;
    EXPECT_TRUE(back.has_stamps) << f;
    for (size_t i = 0; i < gt.size(); ++i) {
      EXPECT_NEAR(back.stamps[i], gt.stamps[i], 2e-6) << f;  // ns (EuRoC) / %.9e (KITTI)
      EXPECT_LT((back.poses[i].matrix() - gt.poses[i].matrix()).norm(), 1e-7) << f;
    }
  }
  // EuRoC is scalar-first: a 90 deg yaw written as w,x,y,z.
  {
    std::ofstream f(dir / "q.csv");
    f << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n";
    f << "1000000000,1,2,3," << std::sqrt(0.5) << ",0,0," << std::sqrt(0.5) << "\n";
  }
  const auto q = ReadPoseTrack(dir / "q.csv");
  EXPECT_DOUBLE_EQ(q.stamps[0], 1.0);
  EXPECT_NEAR((q.poses[0].linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0, 1e-12);
  // Wrong column count names the file and line.
  {
    std::ofstream f(dir / "bad.txt");
    f << "1 2 3 4 5\n";
  }
  try {
    ReadPoseTrack(dir / "bad.txt");
    FAIL() << "no exception";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadPoseTrack(dir / "missing.txt"), IoError);
  // KITTI without times: index matching, and a size mismatch is reported.
  std::filesystem::remove(dir / "b_times.txt");
  const auto untimed = ReadPoseTrack(dir / "b.txt");
  EXPECT_FALSE(untimed.has_stamps);
  EXPECT_THROW(ComputeApe(untimed, gt.Subset({0, 1, 2, 3})), InvalidArgument);
}

TEST(Plot, WritesFourImages) {
  const auto gt = Orbit(200);
  const auto est = Apply(gt, KnownSim3(1.0 / 1.145));
  ApeOptions o;
  o.align = AlignMode::kSim3;
  const auto r = ComputeApe(gt, est, o);
  PlotOptions p;
  p.circle_radius = 0.75;
  const auto files = WriteApePlots(test::TempDir("plot"), r, p);
  ASSERT_EQ(files.size(), 4u);
  for (const auto& f : files) EXPECT_GT(std::filesystem::file_size(f), 5000u) << f;
  EXPECT_NEAR(RollPitchYaw(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix()).z(), 0.3, 1e-12);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_LT((RollPitchYaw(R) - Eigen::Vector3d(0.1, -0.2, 0.3)).norm(), 1e-12);
}

}  // namespace
}  // namespace serdp::eval
