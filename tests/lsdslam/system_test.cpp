#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>

#include "lsdslam/slam_system.h"
#include "sim_sequence.h"
#include "test_util.h"

namespace serdp::lsdslam {
namespace {

using test::GantryPose;
using test::SimCamera;

constexpr double kRadius = 0.75;  // gantry arm radius: orbit around the tank centre (m)

struct Sequence {
  PinholeCamera cam;
  std::vector<cv::Mat> images;
  std::vector<SE3> gt;  // world_from_cam
  std::vector<double> t;
  std::shared_ptr<DepthMeasurementImage> first_depth;  // GT inverse depth of frame 0
};

// Ambient light only (see SimCamera): the sequences test the SLAM, not illumination robustness.
const SimCamera& Sim() {
  static const SimCamera sc(320, 240, false);
  return sc;
}

// Gantry orbit in the sim tank: `degrees` of arm travel, `step` per frame.
const Sequence& Orbit(double degrees, double step) {
  static std::map<std::pair<int, int>, std::unique_ptr<Sequence>> cache;
  auto& s = cache[{static_cast<int>(degrees * 10), static_cast<int>(step * 100)}];
  if (s) return *s;
  s = std::make_unique<Sequence>();
  s->cam = Sim().cam;
  const int n = static_cast<int>(std::round(degrees / step)) + 1;
  for (int i = 0; i < n; ++i) {
    const SE3 pose = GantryPose(i * step);
    ImageF gt;
    const cv::Mat img = Sim().Render(pose, i == 0 ? &gt : nullptr, 1, i);
    if (i == 0) {
      s->first_depth = std::make_shared<DepthMeasurementImage>();
      s->first_depth->idepth = gt;
      s->first_depth->var = ImageF(gt.width, gt.height, -1.f);
      const Frame f(0, 0, s->cam, img);
      for (int y = 0; y < gt.height; ++y)
        for (int x = 0; x < gt.width; ++x)
          if (f.max_gradient(0)(x, y) > Options().min_use_grad) s->first_depth->var(x, y) = 1e-4f;
    }
    s->images.push_back(img);
    s->gt.push_back(pose);
    s->t.push_back(i / 30.0);
  }
  return *s;
}

struct RunResult {
  Trajectory traj;
  double ate = 0, scale = 0, end_error = 0;
  int keyframes = 0;
  TimingStats timing;
  PointCloud cloud;
  Sim3 gt_from_est;
};

// Monocular run. The first keyframe is seeded with ground-truth inverse depth (variance 1e-4,
// upstream's VAR_GT_INIT_INITIAL) through the FrameInput measurement hook; every later depth
// comes from monocular temporal stereo only.
RunResult RunSlam(const Sequence& seq, Options opt, bool want_cloud = false, bool gt_seed = true) {
  SlamSystem slam(seq.cam, opt);
  for (size_t i = 0; i < seq.images.size(); ++i)
    slam.TrackFrame({seq.t[i], seq.images[i], {}, i == 0 && gt_seed ? seq.first_depth : nullptr});
  slam.Finish();
  RunResult r;
  r.traj = slam.GetTrajectory();
  r.keyframes = slam.num_keyframes();
  r.timing = slam.timing();
  std::vector<Eigen::Vector3d> est, gt;
  for (const auto& p : r.traj) {
    const size_t i = static_cast<size_t>(std::lround(p.t * 30.0));
    est.push_back(p.p);
    gt.push_back(seq.gt[i].translation());
  }
  if (est.size() > 3) r.ate = test::AlignedRmse(est, gt, &r.scale, &r.gt_from_est);
  if (!est.empty()) r.end_error = ((r.gt_from_est * est.back()) - gt.back()).norm();
  if (want_cloud) r.cloud = slam.GetPointCloud();
  if (std::getenv("LSDSLAM_TEST_VERBOSE")) {
    for (const auto& e : slam.GetGraphEdges())
      std::printf("edge %d -> %d%s\n", e.from, e.to, e.odometry ? " (odo)" : "");
    for (const auto& k : slam.GetKeyframePoses()) {
      const Eigen::Vector3d p = r.gt_from_est * k.world_from_kf.translation();
      std::printf("kf %d frame %d scale %.3f err %.4f\n", k.keyframe_id, k.frame_id, k.world_from_kf.scale(),
                  (p - seq.gt[static_cast<size_t>(k.frame_id)].translation()).norm());
    }
  }
  return r;
}

Options SequentialOptions() {
  Options o;
  o.threaded = false;
  return o;
}

// The full orbit with default sequential options is shared by two tests.
const RunResult& DefaultOrbitRun() {
  static const RunResult r = RunSlam(Orbit(360.0, 1.5), SequentialOptions(), true);
  return r;
}

// Distance of a world point to the sim scene along the ray from the nearest orbit camera.
double SceneDistance(const Eigen::Vector3d& p, const std::vector<SE3>& cams) {
  Eigen::Vector3d c = cams.front().translation();
  for (const auto& x : cams)
    if ((x.translation() - p).squaredNorm() < (c - p).squaredNorm()) c = x.translation();
  sim::Hit hit;
  const sim::Ray ray{c, (p - c).normalized()};
  if (!Sim().scene.Intersect(ray, 20.0, &hit)) return 1e9;
  return std::abs(hit.t - (p - c).norm());
}

TEST(System, MonoOrbitAteAndFusedCloud) {
  const Sequence& seq = Orbit(360.0, 1.5);
  const RunResult& r = DefaultOrbitRun();
  std::printf("orbit 360 deg, %zu frames: tracked %zu, keyframes %d, ATE %.4f m (%.2f %% of radius), scale %.3f\n%s\n",
              seq.images.size(), r.traj.size(), r.keyframes, r.ate, 100 * r.ate / kRadius, r.scale,
              r.timing.Summary().c_str());
  EXPECT_GE(r.traj.size(), seq.images.size() * 95 / 100);
  // Measured on the sim gantry orbit: 6.8 mm = 0.90 % of the radius (old renderer: 0.13 %).
  EXPECT_LT(r.ate / kRadius, 0.015);  // stated bound: ATE < 1.5 % of the orbit radius
  // Fused cloud, mapped to the GT frame by the trajectory alignment, lies on the scene.
  ASSERT_GT(r.cloud.size(), 1000u);
  std::vector<double> d;
  for (const auto& pt : r.cloud) d.push_back(SceneDistance(r.gt_from_est * Eigen::Vector3d(pt.x, pt.y, pt.z), seq.gt));
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  std::printf("fused cloud: %zu points, median distance to the scene %.4f m\n", r.cloud.size(), d[d.size() / 2]);
  EXPECT_LT(d[d.size() / 2], 0.015);  // measured 7.8 mm; stated bound: 1.5 cm median
}

TEST(System, LoopClosureReducesEndPointError) {
  const Sequence& seq = Orbit(360.0, 1.5);
  Options no_slam = SequentialOptions();
  no_slam.do_slam = false;
  no_slam.do_kf_reactivation = false;
  const RunResult odo = RunSlam(seq, no_slam);
  const RunResult& slam = DefaultOrbitRun();
  // End point vs start point: the orbit returns to its start.
  auto closure = [](const Trajectory& t) { return (t.back().p - t.front().p).norm(); };
  const double path = 2 * M_PI * kRadius;
  std::printf("ATE odometry %.4f, slam %.4f\n", odo.ate, slam.ate);
  std::printf("loop: odometry closure gap %.4f (scale-free %.4f), slam %.4f (%.4f); edges %d vs %d, reactivated %d\n",
              closure(odo.traj), closure(odo.traj) * odo.scale / path, closure(slam.traj),
              closure(slam.traj) * slam.scale / path, odo.timing.constraints_added, slam.timing.constraints_added,
              slam.timing.keyframes_reactivated);
  EXPECT_LT(closure(slam.traj) * slam.scale, closure(odo.traj) * odo.scale);
  EXPECT_LT(slam.end_error, odo.end_error);
  EXPECT_LT(slam.ate, odo.ate);
}

TEST(System, SequentialModeIsDeterministic) {
  const Sequence& seq = Orbit(60.0, 1.5);
  const RunResult a = RunSlam(seq, SequentialOptions());
  const RunResult b = RunSlam(seq, SequentialOptions());
  ASSERT_EQ(a.traj.size(), b.traj.size());
  for (size_t i = 0; i < a.traj.size(); ++i) {
    EXPECT_EQ(a.traj[i].p, b.traj[i].p) << i;
    EXPECT_EQ(a.traj[i].q.coeffs(), b.traj[i].q.coeffs()) << i;
  }
  EXPECT_EQ(a.keyframes, b.keyframes);
}

TEST(System, ThreadedMatchesSequential) {
  const Sequence& seq = Orbit(60.0, 1.5);
  const RunResult s = RunSlam(seq, SequentialOptions());
  Options th;
  th.threaded = true;
  const RunResult t = RunSlam(seq, th);
  std::printf("60 deg arc: sequential ATE %.4f (scale %.3f), threaded ATE %.4f (scale %.3f); threaded: %s\n", s.ate,
              s.scale, t.ate, t.scale, t.timing.Summary().c_str());
  ASSERT_EQ(t.traj.size(), s.traj.size());
  EXPECT_LT(t.ate / kRadius, 0.03);
  EXPECT_LT(s.ate / kRadius, 0.03);
  // Same trajectory within tolerance, after putting both into the GT frame.
  double max_diff = 0;
  for (size_t i = 0; i < s.traj.size(); ++i)
    max_diff = std::max(max_diff, (s.gt_from_est * s.traj[i].p - t.gt_from_est * t.traj[i].p).norm());
  std::printf("max sequential-threaded difference: %.4f m\n", max_diff);
  EXPECT_LT(max_diff, 0.02);
  // Offline threading contract (issue 22): the same keyframes and the same poses, whatever the
  // load (stated tolerance 1 um; the stages run in the sequential order).
  EXPECT_EQ(t.keyframes, s.keyframes);
  double raw = 0;
  for (size_t i = 0; i < s.traj.size(); ++i) raw = std::max(raw, (s.traj[i].p - t.traj[i].p).norm());
  EXPECT_LT(raw, 1e-6);
  EXPECT_EQ(t.timing.frames_not_mapped, 0);
}

// Out and back along a 45 deg arc: with re-activation off, the keyframes created on the way
// back must be tied to those of the way out by constraint-search edges (reciprocal Sim(3)
// test), and those edges must agree with the true relative rotation.
TEST(System, ConstraintSearchFindsEdgeWhenTheCameraReturns) {
  Sequence seq;
  seq.cam = Sim().cam;
  const int half = 30;
  for (int i = 0; i <= 2 * half; ++i) {
    const double deg = 1.5 * (i <= half ? i : 2 * half - i);
    SE3 pose = GantryPose(deg);
    if (i > half) pose = SE3(pose.quaternion(), pose.translation() + Eigen::Vector3d(0, 0, 0.02));  // 2 cm higher
    ImageF gt;
    const cv::Mat img = Sim().Render(pose, i == 0 ? &gt : nullptr, 1, i);
    if (i == 0) {
      seq.first_depth = std::make_shared<DepthMeasurementImage>();
      seq.first_depth->idepth = gt;
      seq.first_depth->var = ImageF(gt.width, gt.height, -1.f);
      const Frame f(0, 0, seq.cam, img);
      for (int y = 0; y < gt.height; ++y)
        for (int x = 0; x < gt.width; ++x)
          if (f.max_gradient(0)(x, y) > Options().min_use_grad) seq.first_depth->var(x, y) = 1e-4f;
    }
    seq.images.push_back(img);
    seq.gt.push_back(pose);
    seq.t.push_back(i / 30.0);
  }
  Options opt = SequentialOptions();
  opt.do_kf_reactivation = false;
  SlamSystem slam(seq.cam, opt);
  for (size_t i = 0; i < seq.images.size(); ++i)
    slam.TrackFrame({seq.t[i], seq.images[i], {}, i == 0 ? seq.first_depth : nullptr});
  slam.Finish();
  const auto kfs = slam.GetKeyframePoses();
  int loop_edges = 0;
  double worst_rot_deg = 0;
  for (const auto& e : slam.GetGraphEdges()) {
    if (e.odometry) continue;
    const int fa = kfs[static_cast<size_t>(e.from)].frame_id, fb = kfs[static_cast<size_t>(e.to)].frame_id;
    if ((fa <= half) == (fb <= half)) continue;  // both on the same leg
    ++loop_edges;
    const SE3 gt_rel = seq.gt[static_cast<size_t>(fa)].Inverse() * seq.gt[static_cast<size_t>(fb)];
    const double rot = LogSO3((e.from_from_to.quaternion().conjugate() * gt_rel.quaternion())).norm();
    worst_rot_deg = std::max(worst_rot_deg, rot * 180 / M_PI);
    std::printf("return edge kf %d (frame %d) -> kf %d (frame %d): rotation error %.3f deg\n", e.from, fa, e.to, fb,
                rot * 180 / M_PI);
  }
  std::printf("keyframes %zu, return edges %d, %s\n", kfs.size(), loop_edges, slam.timing().Summary().c_str());
  EXPECT_GE(loop_edges, 1);
  EXPECT_LT(worst_rot_deg, 0.5);  // stated bound
}

// Options::constraint_window: every keyframe is aligned with its 2nd and 3rd ancestor whatever
// the closeness test says (here set so that it passes nothing); measured only, no edge is added
// and the graph is the window-off run's.
TEST(System, KeyframeWindowAlignsTheChainsAncestors) {
  const Sequence& seq = Orbit(90.0, 1.5);
  Options opt = SequentialOptions();
  opt.do_kf_reactivation = false;
  opt.close_candidate_dist2 = 1e-9f;
  opt.log_constraint_attempts = true;
  auto run = [&](const Options& o, std::vector<PoseGraphEdge>* edges, std::vector<ConstraintAttempt>* log) {
    SlamSystem slam(seq.cam, o);
    for (size_t i = 0; i < seq.images.size(); ++i)
      slam.TrackFrame({seq.t[i], seq.images[i], {}, i == 0 ? seq.first_depth : nullptr});
    slam.Finish();
    *edges = slam.GetGraphEdges();
    *log = slam.GetConstraintAttempts();
    return slam.GetTrajectory();
  };
  std::vector<PoseGraphEdge> e_off, e_win, e_meas;
  std::vector<ConstraintAttempt> l_off, l_win, l_meas;
  const Trajectory t_off = run(opt, &e_off, &l_off);
  Options w = opt;
  w.constraint_window = 3;
  run(w, &e_win, &l_win);
  w.constraint_window_add = false;
  const Trajectory t_meas = run(w, &e_meas, &l_meas);
  using O = ConstraintAttempt::Outcome;
  int loops_off = 0, window_edges = 0, window_pairs = 0, accepted = 0, measured = 0, kf_with_ancestors = 0;
  for (const auto& e : e_off) loops_off += !e.odometry;
  for (const auto& a : l_off) EXPECT_FALSE(a.window);
  for (const auto& a : l_off) EXPECT_NE(a.outcome, O::kAccepted);  // nothing is close enough
  for (const auto& a : l_win) {
    if (!a.window) continue;
    ++window_pairs;
    EXPECT_GE(a.span, 2);
    EXPECT_LE(a.span, 3);
    EXPECT_EQ(a.to - a.from, a.span);  // no re-activation: the chain is the creation order
    accepted += a.outcome == O::kAccepted;
  }
  for (const auto& e : e_win) window_edges += !e.odometry;
  for (const auto& a : l_meas) measured += a.window && a.outcome == O::kMeasured;
  const int kfs = static_cast<int>(e_off.size()) + 1;  // a chain: one odometry edge per keyframe after the first
  for (int k = 2; k < kfs; ++k) kf_with_ancestors += std::min(k, 3) - 1;
  std::printf("keyframes %d, window pairs %d (of %d), accepted %d, edges %d; measured only: %d\n", kfs, window_pairs,
              kf_with_ancestors, accepted, window_edges, measured);
  EXPECT_EQ(loops_off, 0);
  EXPECT_GE(kfs, 5);
  EXPECT_EQ(window_pairs, kf_with_ancestors);
  EXPECT_GT(accepted, kf_with_ancestors / 2);  // a smooth orbit: most pairs pass the reciprocal test
  EXPECT_EQ(window_edges, accepted);
  EXPECT_GT(measured, kf_with_ancestors / 2);  // logged only
  EXPECT_EQ(e_meas.size(), e_off.size());
  ASSERT_EQ(t_meas.size(), t_off.size());
  for (size_t i = 0; i < t_off.size(); ++i) EXPECT_EQ(t_meas[i].p, t_off[i].p);
}

// Tracking is lost on blank frames (camera covered) and the system relocalises against a stored
// keyframe when the view comes back near the start; the relocalised poses are accurate.
TEST(System, RelocalizesAfterBlankFrames) {
  const Sequence& orbit = Orbit(60.0, 1.5);  // 41 frames
  Options opt = SequentialOptions();
  opt.initialization_phase_count = 0;  // loss detection from the start (the arc makes few keyframes)
  SlamSystem slam(orbit.cam, opt);
  const cv::Mat blank = cv::Mat::zeros(orbit.cam.height, orbit.cam.width, CV_8UC1);
  std::vector<SE3> gt;  // per trajectory entry
  double t = 0;
  int fed = 0;
  auto feed = [&](const cv::Mat& img, const SE3& pose, std::shared_ptr<const DepthMeasurementImage> m = nullptr) {
    slam.TrackFrame({t, img, {}, m});
    t += 1 / 30.0;
    ++fed;
    gt.push_back(pose);
  };
  for (int i = 0; i <= 30; ++i)
    feed(orbit.images[static_cast<size_t>(i)], orbit.gt[static_cast<size_t>(i)], i == 0 ? orbit.first_depth : nullptr);
  const int lost_before = slam.timing().frames_lost;
  for (int k = 0; k < 3; ++k) feed(blank, SE3());
  EXPECT_TRUE(slam.tracking_lost());
  // The view returns at the start of the arc (a jump of 45 deg from the last tracked frame).
  for (int i = 2; i <= 12; ++i) feed(orbit.images[static_cast<size_t>(i)], orbit.gt[static_cast<size_t>(i)]);
  EXPECT_FALSE(slam.tracking_lost());
  slam.Finish();
  const TimingStats ts = slam.timing();
  std::printf("lost %d (before the blank frames %d), relocalized %d; %s\n", ts.frames_lost, lost_before,
              ts.relocalizations, ts.Summary().c_str());
  EXPECT_EQ(lost_before, 0);
  EXPECT_GE(ts.frames_lost, 3);
  EXPECT_GE(ts.relocalizations, 1);
  // Every non-lost frame, including those after the relocalisation, against the truth (Sim(3)-aligned).
  const Trajectory traj = slam.GetTrajectory();
  std::vector<Eigen::Vector3d> est, ref;
  size_t after = 0;
  for (const auto& p : traj) {
    const size_t i = static_cast<size_t>(std::lround(p.t * 30.0));
    est.push_back(p.p);
    ref.push_back(gt[i].translation());
    after += i > 33;
  }
  double scale = 0;
  const double ate = test::AlignedRmse(est, ref, &scale);
  std::printf("tracked %zu of %d frames (%zu after the loss), ATE %.4f m\n", traj.size(), fed, after, ate);
  EXPECT_GE(after, 9u);
  EXPECT_LT(ate / kRadius, 0.01);  // stated bound: 1 % of the radius, as for the orbit
}

// As LSD-SLAM starts: the first keyframe gets random inverse depth (uniform [0.5, 1.5], variance
// 0.125) and everything else comes from monocular temporal stereo. Measured (sim tank): 90 deg
// arc ATE 5.3 cm = 7.0 % of the radius, scale 1.10, against 0.07 % with a GT-seeded first keyframe:
// the first frames are tracked on random depth while the orbit moves 2 cm per frame, and that
// early error (mostly scale drift across the first keyframes) stays in the trajectory.
TEST(System, MonoFromRandomInitialization) {
  const Sequence& seq = Orbit(90.0, 1.5);
  const RunResult r = RunSlam(seq, SequentialOptions(), false, false);
  std::printf("random init, %zu frames: tracked %zu, keyframes %d, ATE %.4f m (%.2f %% of radius), scale %.3f\n%s\n",
              seq.images.size(), r.traj.size(), r.keyframes, r.ate, 100 * r.ate / kRadius, r.scale,
              r.timing.Summary().c_str());
  EXPECT_GE(r.traj.size(), seq.images.size() * 95 / 100);
  EXPECT_LT(r.ate / kRadius, 0.10);  // stated bound: 10 % of the radius on the 90 deg arc
}

// Frames the caller skipped (lsd_slam_cli --realtime drops stale frames before the system sees
// them) count as a gap before the next tracked frame: the health must not call that pose ok.
TEST(System, FramesSkippedByTheCallerAreAFrameGap) {
  const Sequence& orbit = Orbit(60.0, 1.5);
  Options opt = SequentialOptions();
  SlamSystem slam(orbit.cam, opt);
  for (size_t i = 0; i < 30; ++i) {
    if (i >= 20 && i < 24) {  // four frames skipped by the caller
      slam.NoteSkippedFrames(1);
      continue;
    }
    slam.TrackFrame({orbit.t[i], orbit.images[i], {}, i == 0 ? orbit.first_depth : nullptr});
  }
  slam.Finish();
  const std::vector<FrameHealth> fh = slam.GetFrameHealth();
  const HealthReport health = slam.GetHealth();
  ASSERT_EQ(fh.size(), health.frame_verdicts.size());
  bool found = false;
  for (size_t k = 0; k < fh.size(); ++k) {
    if (std::lround(fh[k].timestamp * 30.0) == 24) {  // the first frame after the skipped ones
      found = true;
      EXPECT_EQ(fh[k].dropped_before, 4);
      EXPECT_STREQ(FrameCriterion(fh[k], opt), "frame gap");
      EXPECT_NE(health.frame_verdicts[k], HealthVerdict::kOk);
    } else {
      EXPECT_EQ(fh[k].dropped_before, 0) << "frame " << fh[k].frame_id;
    }
  }
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace serdp::lsdslam
