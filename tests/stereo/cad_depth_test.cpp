// Issue 16 item 3, fourth pass on cad: where does the direct chain come out short, and what
// does the keyframe depth look like there? The suite's cad data set (stereo/slam_scenes) with the
// simulator's ground-truth depth, a sequential SLAM run per option variant, and per keyframe pair
// the direct estimate against the ground truth plus the keyframe's depth against the sim's.
// docs/lsdslam.md, "Fourth pass on cad".
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <string>

#include "cad_dataset.h"
#include "core/stats.h"
#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;

// The suite's cad data set (the same render) with mav0/depth0.
fs::path CadDatasetWithDepth() {
  return serdp::test::SimDataset("slam_scene_cad_depth", [](sim::DatasetOptions& o) {
    CadDatasetOptions(o);
    o.write_depth = true;
  });
}

// mav0/depth0: timestamp (s) -> depth (m, z of the original left camera, 0 = none).
std::map<double, cv::Mat> ReadDepth(const fs::path& mav0) {
  std::map<double, cv::Mat> out;
  std::ifstream csv(mav0 / "depth0" / "data.csv");
  SERDP_CHECK_THROW(csv.good(), ::serdp::Error, "no depth0/data.csv in " + mav0.string());
  std::string line;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t c = line.find(',');
    const double t = std::stod(line.substr(0, c)) * 1e-9;
    cv::Mat d16 = cv::imread((mav0 / "depth0" / "data" / line.substr(c + 1)).string(), cv::IMREAD_UNCHANGED);
    SERDP_CHECK_THROW(!d16.empty(), ::serdp::Error, "unreadable depth " + line);
    cv::Mat d;
    d16.convertTo(d, CV_32F, 1e-4);
    out[t] = d;
  }
  return out;
}

struct PairError {
  double true_mm = 0, t_mm = 0, ratio = 0;
  double true_deg = 0;  // true rotation
  // The span's frames (after kf k-1, up to kf k): mean tracking residual, inlier share, point
  // usage, and how many the health marks degraded or lost.
  double residual = 0, inliers = 0, usage = 0;
  int frames = 0, unsure = 0;
};

struct KfDepth {
  int valid = 0;             // level-0 pixels with depth
  int scored = 0;            // of them with ground truth
  double median = 0;         // median of estimated / true inverse depth
  double q10 = 0, q90 = 0;   // its 10th and 90th percentiles
  double far = 0, near = 0;  // shares with that ratio < 0.8 (too far) and > 1.25 (too near)
  double within3 = 0;        // share within 3 sigma of the truth
  double median_z = 0;       // median true depth of the scored pixels (m)
  double lower_share = 0;    // share of scored pixels in the lower half of the image (floor)
};

// Keyframe-to-keyframe alignments of one span (keyframes apart along the parent chain), from
// the constraint search's log, against the ground truth.
struct SpanStats {
  int aligned = 0, accepted = 0;
  double true_mm = 0, t_mm = 0, ratio = 0;  // means
  double rel = 0;                           // mean error / true length
};

struct CadRun {
  GtScore score;
  GtScore kf_score;  // the keyframe poses alone
  size_t keyframes = 0;
  std::vector<PairError> pairs;
  std::vector<KfDepth> depth;
  std::map<int, SpanStats> spans;
  double edge_vs_truth_mm = 0, edge_vs_graph_mm = 0;  // mean over the graph's edges
  int odometry = 0, odometry_degraded = 0, loops = 0, loops_degraded = 0;
  double odometry_sigma_mm = 0, loop_sigma_mm = 0;  // means (InfoSigmaMm)
};

// est (rectified left camera) -> original left camera.
Eigen::Isometry3d FromRect(const Eigen::Matrix3d& rect_from_cam, const Sim3& z) {
  Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
  r.linear() = rect_from_cam;
  return r.inverse() * z.Rigid().Isometry() * r;
}

// Translation information of an edge: mean of the three eigenvalues' sqrt, as 1 / mm.
double InfoSigmaMm(const Matrix7d& info) {
  const Eigen::Matrix3d h = info.topLeftCorner<3, 3>();
  return h.trace() > 0 ? 1e3 * std::sqrt(3.0 / h.trace()) : INFINITY;
}

// Per edge of the pose graph and per pair the constraint search looked at: span, outcome,
// information and the measured transform against the ground truth (the fifth pass on cad).
void ReportGraph(const StereoSlam& slam, const Trajectory& kf, const Trajectory& gt, CadRun* run) {
  const Eigen::Matrix3d R = slam.geometry().R_left;
  auto truth = [&](int from, int to) {
    const auto ga = InterpolatePose(gt, kf.at(static_cast<size_t>(from)).t, 0.1);
    const auto gb = InterpolatePose(gt, kf.at(static_cast<size_t>(to)).t, 0.1);
    SERDP_CHECK_THROW(ga && gb, ::serdp::Error, "keyframe outside the ground truth");
    return Eigen::Isometry3d(ga->inverse() * *gb);
  };
  const auto edges = slam.GetGraphEdges();
  std::printf("  pose graph: %zu edges (sigma = sqrt(3 / trace of the translation information))\n", edges.size());
  // Per edge: its error against the truth and its residual in the optimised graph (how well
  // the edges agree with each other).
  double vs_truth = 0, vs_graph = 0;
  for (const auto& e : edges) {
    const Eigen::Isometry3d tr = truth(e.from, e.to), es = FromRect(R, e.from_from_to);
    const Eigen::Isometry3d now =
        kf[static_cast<size_t>(e.from)].Pose().inverse() * kf[static_cast<size_t>(e.to)].Pose();
    const double err = (es * tr.inverse()).translation().norm() * 1e3;
    const double res = (es * now.inverse()).translation().norm() * 1e3;
    (e.odometry ? run->odometry : run->loops) += 1;
    (e.odometry ? run->odometry_degraded : run->loops_degraded) += e.degraded;
    (e.odometry ? run->odometry_sigma_mm : run->loop_sigma_mm) += InfoSigmaMm(e.information);
    vs_truth += err / static_cast<double>(edges.size());
    vs_graph += res / static_cast<double>(edges.size());
    std::printf(
        "    %2d -> %2d %s%s: sigma %7.3f mm | measured %6.2f mm (ratio %.3f, direction off %4.1f deg) of %5.1f mm, "
        "rotation %5.2f of %5.2f deg | graph now %6.2f mm, residual %5.2f mm\n",
        e.from, e.to, e.odometry ? "odometry" : "loop    ", e.degraded ? " degraded" : "         ",
        InfoSigmaMm(e.information), err, es.translation().norm() / tr.translation().norm(),
        std::acos(std::clamp(es.translation().normalized().dot(tr.translation().normalized()), -1.0, 1.0)) * 180 / M_PI,
        tr.translation().norm() * 1e3, Eigen::AngleAxisd(es.rotation()).angle() * 180 / M_PI,
        Eigen::AngleAxisd(tr.rotation()).angle() * 180 / M_PI, (now * tr.inverse()).translation().norm() * 1e3, res);
  }
  std::printf("  edges: mean error against the truth %.2f mm, residual in the optimised graph %.2f mm\n", vs_truth,
              vs_graph);
  if (run->odometry > 0) run->odometry_sigma_mm /= run->odometry;
  if (run->loops > 0) run->loop_sigma_mm /= run->loops;
  run->edge_vs_truth_mm = vs_truth;
  run->edge_vs_graph_mm = vs_graph;
  const auto log = slam.GetConstraintAttempts();
  std::printf("  constraint search: %zu pairs looked at\n", log.size());
  for (const auto& a : log) {
    const Eigen::Isometry3d tr = truth(a.from, a.to);
    std::printf("    %2d -> %2d span %d%s: %-11s closeness %7.1f (< %.0f) angle %5.1f deg", a.from, a.to, a.span,
                a.window ? " window" : "       ", ToString(a.outcome), a.closeness,
                slam.options().slam.close_candidate_dist2, a.angle * 180 / M_PI);
    const bool aligned = a.outcome != ConstraintAttempt::Outcome::kNotClose &&
                         a.outcome != ConstraintAttempt::Outcome::kNotTested &&
                         a.outcome != ConstraintAttempt::Outcome::kConnected;
    if (aligned) {
      const Eigen::Isometry3d es = FromRect(R, a.from_from_to);
      const double err = (es * tr.inverse()).translation().norm() * 1e3, len = tr.translation().norm() * 1e3;
      const double ratio = es.translation().norm() / tr.translation().norm();
      std::printf(" | good %.2f / %.2f, reciprocal %9.1f, sigma %7.3f mm | %6.2f mm (ratio %.3f) of %5.1f mm",
                  a.good_ab, a.good_ba, a.reciprocal, InfoSigmaMm(a.information), err, ratio, len);
      if (a.span > 0 && a.good_ab > 0 && a.outcome != ConstraintAttempt::Outcome::kDiverged) {
        SpanStats& st = run->spans[a.window ? a.span : -a.span];  // window pairs > 0, the search's < 0
        ++st.aligned;
        st.accepted += a.outcome == ConstraintAttempt::Outcome::kAccepted;
        st.true_mm += len;
        st.t_mm += err;
        st.ratio += ratio;
        st.rel += err / len;
      }
    }
    std::printf("\n");
  }
  for (auto& [span, st] : run->spans) {
    if (st.aligned == 0) continue;
    st.true_mm /= st.aligned;
    st.t_mm /= st.aligned;
    st.ratio /= st.aligned;
    st.rel /= st.aligned;
    std::printf(
        "  %s span %d: %d aligned (%d accepted), true %.1f mm, error %.2f mm, ratio %.3f, error / length %.3f\n",
        span > 0 ? "window" : "search", std::abs(span), st.aligned, st.accepted, st.true_mm, st.t_mm, st.ratio, st.rel);
  }
}

// A sequential SLAM run with `configure` applied to the stereo defaults.
CadRun RunCad(const char* what, const std::function<void(StereoSlamOptions&)>& configure = {}) {
  const fs::path d = CadDatasetWithDepth();
  static const std::map<double, cv::Mat> gt_depth = ReadDepth(d / "mav0");
  auto src = OpenEurocSource(d / "mav0");
  const auto calib = src->Calibration();
  SERDP_CHECK_THROW(calib.has_value(), ::serdp::Error, "cad data set without calibration");
  StereoSlamOptions so;
  if (configure) configure(so);
  so.slam.threaded = false;
  so.slam.log_constraint_attempts = true;  // the constraint search's pairs, printed below
  StereoSlam slam(*calib, so);
  static int runs = 0;  // keyframe ratio images of the first run, a diagnosis aid
  const char* png_dir = runs++ == 0 ? std::getenv("CAD_PNG") : nullptr;
  std::map<double, cv::Mat> left_rect;
  while (auto f = src->Next()) {
    slam.ProcessFrame(f->timestamp, f->left, f->right);
    if (png_dir) {
      cv::Mat l;
      StereoRectifier r(*calib, RectifierOptions{0, calib->left.width / 16 * 16, calib->left.height / 16 * 16});
      r.Rectify(f->left, cv::Mat(), &l, nullptr);
      left_rect[f->timestamp] = l;
    }
  }
  slam.Finish();
  CadRun run;
  run.score = ScoreAgainst(d / "groundtruth.tum", slam.GetTrajectory());
  const Trajectory kf = slam.GetKeyframeTrajectory();
  const Trajectory gt = ReadTumTrajectory(d / "groundtruth.tum");
  run.keyframes = kf.size();
  run.kf_score = ScoreAgainst(d / "groundtruth.tum", kf);
  // Within the first and the last two spans: each frame against its keyframe (every 6th frame).
  const Trajectory traj = slam.GetTrajectory();
  const std::vector<FrameHealth> fh = slam.GetFrameHealth();
  const HealthReport health = slam.GetHealth();
  for (size_t k = 1; k < kf.size(); ++k) {
    if (k != 1 && k + 2 < kf.size()) continue;
    std::printf("  span kf %zu -> %zu, per frame |est t| / |true t| (error mm):", k - 1, k);
    const auto ga = InterpolatePose(gt, kf[k - 1].t);
    int i = 0;
    for (const auto& p : traj) {
      if (p.t <= kf[k - 1].t || p.t > kf[k].t) continue;
      if (i++ % 6 != 5 && p.t != kf[k].t) continue;
      const auto gp = InterpolatePose(gt, p.t);
      const Eigen::Isometry3d tr = gp->inverse() * *ga, es = p.Pose().inverse() * kf[k - 1].Pose();
      std::printf(" %.3f (%.1f)", es.translation().norm() / tr.translation().norm(),
                  (es * tr.inverse()).translation().norm() * 1e3);
    }
    std::printf("\n");
  }
  for (size_t k = 1; k < kf.size(); ++k) {
    const auto ga = InterpolatePose(gt, kf[k - 1].t, 0.1), gb = InterpolatePose(gt, kf[k].t, 0.1);
    SERDP_CHECK_THROW(ga && gb, ::serdp::Error, "keyframe outside the ground truth");
    const Eigen::Isometry3d true_ba = gb->inverse() * *ga;
    const Eigen::Isometry3d est_ba = kf[k].Pose().inverse() * kf[k - 1].Pose();
    const Eigen::Isometry3d e = est_ba * true_ba.inverse();
    PairError pe;
    pe.true_mm = true_ba.translation().norm() * 1e3;
    pe.true_deg = Eigen::AngleAxisd(true_ba.rotation()).angle() * 180 / M_PI;
    pe.t_mm = e.translation().norm() * 1e3;
    pe.ratio = est_ba.translation().norm() / true_ba.translation().norm();
    for (size_t i = 0; i < fh.size(); ++i) {
      if (fh[i].timestamp <= kf[k - 1].t || fh[i].timestamp > kf[k].t || fh[i].lost) continue;
      ++pe.frames;
      pe.residual += fh[i].residual;
      pe.inliers += fh[i].inlier_share;
      pe.usage += fh[i].point_usage;
      pe.unsure += i < health.frame_verdicts.size() && health.frame_verdicts[i] != HealthVerdict::kOk;
    }
    if (pe.frames > 0) {
      pe.residual /= pe.frames;
      pe.inliers /= pe.frames;
      pe.usage /= pe.frames;
    }
    run.pairs.push_back(pe);
  }
  ReportGraph(slam, kf, gt, &run);
  // Keyframe depth (rectified left camera) against the sim's (original left camera).
  const Eigen::Matrix3d cam_from_rect = slam.geometry().R_left.transpose();
  for (const auto& m : slam.GetKeyframeDepthMaps()) {
    KfDepth s;
    auto it = gt_depth.lower_bound(m.timestamp - 1e-4);
    SERDP_CHECK_THROW(it != gt_depth.end() && std::abs(it->first - m.timestamp) < 1e-3, ::serdp::Error,
                      "no ground-truth depth for a keyframe");
    const cv::Mat& z = it->second;
    const ImageF& id = m.depth->idepth[0];
    const ImageF& var = m.depth->var[0];
    std::vector<double> ratios, zs;
    cv::Mat vis;
    if (png_dir) cv::cvtColor(left_rect[m.timestamp], vis, cv::COLOR_GRAY2BGR);
    int within = 0, lower = 0;
    for (int y = 0; y < id.height; ++y)
      for (int x = 0; x < id.width; ++x) {
        if (!(var(x, y) > 0) || !(id(x, y) > 0)) continue;
        ++s.valid;
        const Eigen::Vector3d ray = cam_from_rect * m.camera.Ray(x, y);
        const Eigen::Vector2d u = calib->left.Project(ray);
        const int ix = static_cast<int>(std::lround(u.x())), iy = static_cast<int>(std::lround(u.y()));
        if (ix < 0 || iy < 0 || ix >= z.cols || iy >= z.rows) continue;
        const float zo = z.at<float>(iy, ix);
        if (!(zo > 0)) continue;
        const Eigen::Vector3d p = ray / ray.z() * zo;
        const double rho_true = 1.0 / (slam.geometry().R_left * p).z();
        ratios.push_back(id(x, y) / rho_true);
        if (png_dir) {
          const double r = ratios.back();
          vis.at<cv::Vec3b>(y, x) = r < 0.8    ? cv::Vec3b(0, 0, 255)
                                    : r > 1.25 ? cv::Vec3b(255, 0, 0)
                                               : cv::Vec3b(0, 200, 0);
        }
        zs.push_back(1.0 / rho_true);
        within += std::abs(id(x, y) - rho_true) <= 3 * std::sqrt(var(x, y));
        lower += y >= id.height / 2;
      }
    s.scored = static_cast<int>(ratios.size());
    if (s.scored > 0) {
      s.median = Quantile(ratios, 0.5);
      s.q10 = Quantile(ratios, 0.1);
      s.q90 = Quantile(ratios, 0.9);
      for (const double r : ratios) {
        s.far += r < 0.8;
        s.near += r > 1.25;
      }
      s.far /= s.scored;
      s.near /= s.scored;
      s.median_z = Quantile(zs, 0.5);
      s.within3 = static_cast<double>(within) / s.scored;
      s.lower_share = static_cast<double>(lower) / s.scored;
    }
    run.depth.push_back(s);
    if (png_dir)
      cv::imwrite((fs::path(png_dir) / ("kf" + std::to_string(run.depth.size() - 1) + ".png")).string(), vis);
  }
  std::printf(
      "%s: SE(3) ATE %.2f mm, scale %.4f, path ratio %.3f, %zu keyframes (alone: %.2f mm, scale %.4f); health %s, %d "
      "of "
      "%d frames ok",
      what, run.score.ate_se3 * 1e3, run.score.scale, run.score.path_ratio, run.keyframes, run.kf_score.ate_se3 * 1e3,
      run.kf_score.scale, ToString(health.verdict), health.frames_ok, health.frames);
  for (const auto& seg : health.segments)
    std::printf(" [%d-%d %s]", seg.first_frame, seg.last_frame, seg.reason.c_str());
  std::printf("\n");
  for (size_t k = 0; k < run.pairs.size(); ++k) {
    const PairError& p = run.pairs[k];
    const KfDepth& a = run.depth[k];
    std::printf(
        "  kf %2zu (%5.1f mm, %4.2f deg, t / (angle z) %.2f): %6.2f mm ratio %.3f | %2d frames: residual %.2f, inliers "
        "%.3f, usage %.2f, %d not ok | "
        "kf %2zu depth: %5d px, est/true idepth %.3f (q10 %.3f, q90 %.3f; far %.2f, near %.2f), within 3 sigma %.2f, "
        "median z %.3f m, lower half %.2f\n",
        k + 1, p.true_mm, p.true_deg, p.true_mm * 1e-3 / (p.true_deg * M_PI / 180 * a.median_z), p.t_mm, p.ratio,
        p.frames, p.residual, p.inliers, p.usage, p.unsure, k, a.valid, a.median, a.q10, a.q90, a.far, a.near,
        a.within3, a.median_z, a.lower_share);
  }
  return run;
}

double MeanAbsRatioDev(const CadRun& r) {
  double s = 0;
  for (const auto& p : r.pairs) s += std::abs(p.ratio - 1);
  return r.pairs.empty() ? 0 : s / static_cast<double>(r.pairs.size());
}

TEST(CadDepth, KeyframeDepthAndPairsAgainstGroundTruth) {
  const CadRun def = RunCad("stereo defaults");
  EXPECT_GT(def.keyframes, 8u);
  for (const KfDepth& k : def.depth) EXPECT_GT(k.scored, 100);
  // The finding (docs/lsdslam.md, "Fourth pass on cad"): the keyframe depth is right in the
  // median on every keyframe, the short pairs included (so no depth bias pulls the scale), but
  // carries gross outliers on both sides (the left image border and the dark far floor).
  for (const KfDepth& k : def.depth) {
    EXPECT_NEAR(k.median, 1.0, 0.05);
    EXPECT_GT(k.far + k.near, 0.05);
  }
  if (std::getenv("CAD_ONLY_DEFAULTS")) return;
  const CadRun off = RunCad("temporal stereo off on measured pixels",
                            [](StereoSlamOptions& o) { o.slam.temporal_var_fac_measured = 0; });
  const CadRun w = RunCad("temporal stereo variance x 10 on measured pixels",
                          [](StereoSlamOptions& o) { o.slam.temporal_var_fac_measured = 10; });
  std::printf("mean |ratio - 1|: defaults %.3f, off %.3f, x 10 %.3f\n", MeanAbsRatioDev(def), MeanAbsRatioDev(off),
              MeanAbsRatioDev(w));
  // Temporal stereo is not what shortens the chain: weighted down or off where a static
  // measurement exists, the run gets worse (measured 10.0 / 11.5 mm against 7.1 mm).
  EXPECT_GT(off.score.ate_se3, def.score.ate_se3);
  EXPECT_GT(w.score.ate_se3, def.score.ate_se3);
  EXPECT_GT(std::abs(off.score.scale - 1), 0.01);
  RunCad("static stereo on keyframes only", [](StereoSlamOptions& o) { o.stereo_every_n_frames = 0; });
  RunCad("static stereo every 3rd frame", [](StereoSlamOptions& o) { o.stereo_every_n_frames = 3; });
  if (std::getenv("CAD_SIGMA")) {
    for (double sd : {1.0, 2.0, 4.0})
      RunCad(("sigma_d_px " + std::to_string(sd)).c_str(), [sd](StereoSlamOptions& o) { o.sigma_d_px = sd; });
  }
  if (std::getenv("CAD_SWEEP")) {
    for (int n : {2, 4, 5, 8, 10})
      RunCad(("static stereo every " + std::to_string(n)).c_str(),
             [n](StereoSlamOptions& o) { o.stereo_every_n_frames = n; });
    // Static stereo on keyframes only, with one other setting each.
    const std::pair<const char*, std::function<void(Options&)>> kf_only[] = {
        {"keyframes only, temporal off on measured", [](Options& o) { o.temporal_var_fac_measured = 0; }},
        {"keyframes only, temporal x 10 on measured", [](Options& o) { o.temporal_var_fac_measured = 10; }},
        {"keyframes only, kf_dist_weight 12", [](Options& o) { o.kf_dist_weight = 12; }},
        {"keyframes only, kf_dist_weight 6", [](Options& o) { o.kf_dist_weight = 6; }}};
    for (const auto& [name, set] : kf_only)
      RunCad(name, [&set](StereoSlamOptions& o) {
        o.stereo_every_n_frames = 0;
        set(o.slam);
      });
  }
}

// Fifth pass on cad: keyframe-window edges (Options::constraint_window), docs/lsdslam.md.
void Window(Options& o, int n, int first, bool se3, bool health, bool add, bool reciprocal = true) {
  o.constraint_window = n;
  o.constraint_window_first = first;
  o.constraint_window_se3 = se3;
  o.constraint_window_health_weight = health;
  o.constraint_window_add = add;
  o.constraint_window_reciprocal = reciprocal;
}

TEST(CadDepth, KeyframeWindowEdges) {
  const char* only = std::getenv("CAD_WINDOW");  // a variant name's prefix: that one only
  const bool sweep = std::getenv("CAD_WINDOW_SWEEP") != nullptr;
  struct Variant {
    const char* name;
    std::function<void(Options&)> set;
    bool in_sweep_only;
  };
  const Variant variants[] = {
      {"defaults", [](Options&) {}, false},
      {"measured spans 1-4 sim3", [](Options& o) { Window(o, 4, 1, false, true, false); }, false},
      {"measured spans 1-4 se3", [](Options& o) { Window(o, 4, 1, true, true, false); }, false},
      {"a: window 2-4 sim3, health weight", [](Options& o) { Window(o, 4, 2, false, true, true); }, false},
      {"a: window 2-4 se3, health weight", [](Options& o) { Window(o, 4, 2, true, true, true); }, true},
      {"b: window 2-4 sim3, full weight", [](Options& o) { Window(o, 4, 2, false, false, true); }, false},
      {"b: window 2-4 se3, full weight", [](Options& o) { Window(o, 4, 2, true, false, true); }, true},
      {"chain only (no constraint search)", [](Options& o) { o.max_loop_closure_candidates = 0; }, false},
      {"chain at full weight (health_degraded_edge_weight 1)", [](Options& o) { o.health_degraded_edge_weight = 1; },
       true},
      {"window 1-4 sim3, full weight", [](Options& o) { Window(o, 4, 1, false, false, true); }, true},
      {"window 2-4 sim3, full weight, no reciprocal test",
       [](Options& o) { Window(o, 4, 2, false, false, true, false); }, true},
      {"window 2-6 sim3, full weight", [](Options& o) { Window(o, 6, 2, false, false, true); }, true},
      {"window 2-3 sim3, full weight", [](Options& o) { Window(o, 3, 2, false, false, true); }, true},
      {"window 2-4 sim3 level 0, full weight",
       [](Options& o) {
         Window(o, 4, 2, false, false, true);
         o.constraint_search_level_fine = 0;
       },
       true},
  };
  std::map<std::string, CadRun> runs;
  for (const auto& v : variants) {
    if (only ? std::string(v.name).rfind(only, 0) != 0 : v.in_sweep_only && !sweep) continue;
    runs[v.name] = RunCad(v.name, [&v](StereoSlamOptions& o) { v.set(o.slam); });
  }
  if (only) return;
  // The findings (docs/lsdslam.md, "Fifth pass on cad"). The defaults already have a window:
  // the constraint search ties every keyframe to its 2nd and 3rd ancestor (closeness < 15), at
  // full weight, while every chain edge is downweighted as degraded, so those edges carry the
  // graph.
  const CadRun& def = runs.at("defaults");
  ASSERT_GE(def.keyframes, 8u);
  const int n = static_cast<int>(def.keyframes);
  EXPECT_EQ(def.odometry_degraded, def.odometry);
  EXPECT_EQ(def.loops_degraded, 0);
  EXPECT_EQ(def.spans.at(-2).accepted, n - 2);
  EXPECT_EQ(def.spans.at(-3).accepted, n - 3);
  EXPECT_LT(def.loop_sigma_mm, 0.5 * def.odometry_sigma_mm);
  // The edges agree with each other far better than with the truth: a bias they share (measured
  // 1.2 against 6.2 mm), which no further edge between the same keyframes can remove.
  EXPECT_LT(def.edge_vs_graph_mm, 0.3 * def.edge_vs_truth_mm);
  // (c) The error grows with the span (4.2 -> 9.6 mm from span 1 to 4); relative to the length
  // it falls far less than 1 / span (0.093 -> 0.055).
  const CadRun& m = runs.at("measured spans 1-4 sim3");
  EXPECT_NEAR(m.score.ate_se3, def.score.ate_se3, 1e-9);  // measured only: the graph is the defaults'
  EXPECT_GT(m.spans.at(4).t_mm, 1.5 * m.spans.at(1).t_mm);
  EXPECT_GT(m.spans.at(4).rel, 0.4 * m.spans.at(1).rel);
  // Dropping the search's edges costs a little (measured 8.0 against 7.1 mm); no window variant
  // reaches the scene's bound (2.8 mm, scale within 1 %).
  EXPECT_GT(runs.at("chain only (no constraint search)").score.ate_se3, def.score.ate_se3);
  for (const auto& [name, r] : runs) {
    EXPECT_GT(r.score.ate_se3, 2.8e-3) << name;
    EXPECT_GT(std::abs(r.score.scale - 1), 0.01) << name;
  }
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
