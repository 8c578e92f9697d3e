// Issue 16 item 3, third pass: are sparse stereo features (corners matched along the row, PnP +
// stereo refinement between keyframes) a better keyframe-to-keyframe measurement than the direct
// tracking on the cad scene? Measured on the suite's cad data set (sensor noise, head lights,
// lens distortion, rectified as the SLAM does) against the simulator's ground truth, on the
// keyframe pairs of a SLAM run with the defaults. docs/lsdslam.md, "Third pass".
#include <cstdio>
#include <map>
#include <memory>

#include "cad_dataset.h"
#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "stereo_features.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;

// The suite's cad data set (stereo/slam_scenes), or the same without pixel noise and with
// constant light (head lights off, ambient 0.8, exposure 1).
fs::path CadDataset(bool clean) {
  return serdp::test::SimDataset(clean ? "slam_scene_cad_clean" : "slam_scene_cad", [clean](sim::DatasetOptions& o) {
    CadDatasetOptions(o);
    if (clean) {
      o.head.cameras.read_noise = 0;
      o.head.cameras.shot_noise = 0;
      o.head.cameras.gain_jitter = 0;
      o.head.cameras.light_power = 0;
      o.head.cameras.ambient = 0.8;
      o.head.cameras.exposure = 1;
    }
  });
}

struct Pair {
  double t_mm = 0, r_deg = 0, ratio = 0;  // ratio: |estimated t| / |true t|
};

Pair Error(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
  const Eigen::Isometry3d e = est * gt.inverse();
  Pair p;
  p.t_mm = e.translation().norm() * 1e3;
  p.r_deg = Eigen::AngleAxisd(e.rotation()).angle() * 180 / M_PI;
  p.ratio = est.translation().norm() / gt.translation().norm();
  return p;
}

struct Summary {
  int pairs = 0, ok = 0;
  Pair feat, direct;                                // means over the pairs the features estimated
  double feat_ratio_dev = 0, direct_ratio_dev = 0;  // mean |ratio - 1|
};

// The cad data set, its rectified pairs, and a SLAM run's keyframe chain (stereo defaults).
class CadKeyframes {
 public:
  explicit CadKeyframes(bool clean = false) {
    const fs::path d = CadDataset(clean);
    auto src = OpenEurocSource(d / "mav0");
    const auto calib = src->Calibration();
    SERDP_CHECK_THROW(calib.has_value(), ::serdp::Error, "cad data set without calibration");
    StereoSlamOptions so;
    so.slam.threaded = false;
    rect_ = std::make_unique<StereoRectifier>(
        *calib, RectifierOptions{0, calib->left.width / 16 * 16, calib->left.height / 16 * 16});
    const RectifiedGeometry& rg = rect_->Geometry();
    g_ = StereoGeometry{rg.f, rg.cx, rg.cy, rg.baseline, 192};
    R_.linear() = rg.R_left;  // rect_from_cam
    StereoSlam slam(*calib, so);
    while (auto f = src->Next()) {
      cv::Mat l, r;
      rect_->Rectify(f->left, f->right, &l, &r);
      pairs_[f->timestamp] = {l, r};
      slam.ProcessFrame(f->timestamp, f->left, f->right);
    }
    slam.Finish();
    kf_ = slam.GetKeyframeTrajectory();
    gt_ = ReadTumTrajectory(d / "groundtruth.tum");
  }

  Summary Run(const char* what, const StereoFeatureOptions& fo, bool seed_truth = false, bool print = false) {
    std::map<double, StereoFeatures> feats;
    for (const auto& k : kf_) feats[k.t] = ExtractStereoFeatures(pairs_[k.t].first, pairs_[k.t].second, g_, fo);
    Summary s;
    for (size_t k = 1; k < kf_.size(); ++k) {
      const auto ga = InterpolatePose(gt_, kf_[k - 1].t), gb = InterpolatePose(gt_, kf_[k].t);
      SERDP_CHECK_THROW(ga && gb, ::serdp::Error, "keyframe outside the ground truth");
      const Eigen::Isometry3d true_ba = gb->inverse() * *ga;  // original left cameras
      const Eigen::Isometry3d direct_ba = kf_[k].Pose().inverse() * kf_[k - 1].Pose();
      const Pair ed = Error(direct_ba, true_ba);
      // The tracked estimate seeds the matching, as a keyframe's would in the SLAM.
      const SE3 prior(R_ * (seed_truth ? true_ba : direct_ba) * R_.inverse());
      const StereoFeatures &fa = feats[kf_[k - 1].t], &fb = feats[kf_[k].t];
      const FeatureRelativePose fp = EstimateRelativePose(fa, fb, g_, prior, fo);
      ++s.pairs;
      if (print)
        std::printf("  kf %2zu (%5.1f mm): direct %6.2f mm %5.2f deg ratio %.3f", k, true_ba.translation().norm() * 1e3,
                    ed.t_mm, ed.r_deg, ed.ratio);
      if (!fp.ok) {
        if (print) std::printf(" | features failed (%d matches)\n", fp.matches);
        continue;
      }
      const Pair ef = Error(R_.inverse() * fp.b_from_a.Isometry() * R_, true_ba);
      if (print)
        std::printf(" | features %6.2f mm %5.2f deg ratio %.3f (%zu / %zu points, %d of %d matches, rms %.2f px)\n",
                    ef.t_mm, ef.r_deg, ef.ratio, fa.size(), fb.size(), fp.inliers, fp.matches, fp.rms_px);
      ++s.ok;
      s.feat.t_mm += ef.t_mm;
      s.feat.r_deg += ef.r_deg;
      s.feat.ratio += ef.ratio;
      s.feat_ratio_dev += std::abs(ef.ratio - 1);
      s.direct.t_mm += ed.t_mm;
      s.direct.r_deg += ed.r_deg;
      s.direct.ratio += ed.ratio;
      s.direct_ratio_dev += std::abs(ed.ratio - 1);
    }
    if (s.ok > 0) {
      for (Pair* p : {&s.feat, &s.direct}) {
        p->t_mm /= s.ok;
        p->r_deg /= s.ok;
        p->ratio /= s.ok;
      }
      s.feat_ratio_dev /= s.ok;
      s.direct_ratio_dev /= s.ok;
    }
    std::printf(
        "%-52s %2d/%2d pairs: features %5.2f mm %4.2f deg ratio %.3f (|r-1| %.3f); direct %5.2f mm %4.2f deg "
        "ratio %.3f (|r-1| %.3f)\n",
        what, s.ok, s.pairs, s.feat.t_mm, s.feat.r_deg, s.feat.ratio, s.feat_ratio_dev, s.direct.t_mm, s.direct.r_deg,
        s.direct.ratio, s.direct_ratio_dev);
    return s;
  }

 private:
  std::unique_ptr<StereoRectifier> rect_;
  StereoGeometry g_;
  Eigen::Isometry3d R_ = Eigen::Isometry3d::Identity();
  std::map<double, std::pair<cv::Mat, cv::Mat>> pairs_;
  Trajectory kf_, gt_;
};

// The finding of the third pass (docs/lsdslam.md): on cad, metric stereo features between
// keyframes are a worse relative pose than the direct tracking they were meant to correct, in
// every variant tried, and their translation comes out short too (the same rotation /
// translation ambiguity: a few dozen corners in a small cluster 0.3-0.5 m away).
TEST(CadFeatures, KeyframePairsAgainstGroundTruth) {
  CadKeyframes h;
  StereoFeatureOptions o;
  const Summary def = h.Run("defaults (corners, row sub-pixel, NCC temporal)", o, false, true);
  StereoFeatureOptions v = o;
  v.row_subpixel = false;
  v.corner_window_px = 2;
  const Summary corners = h.Run("right corners' x, cornerSubPix window 2", v);
  v = o;
  v.corner_quality = 0.003;
  v.min_distance_px = 3;
  v.patch_radius = 6;
  const Summary more = h.Run("more corners (quality 0.003, 3 px), 13x13 patches", v);
  v = o;
  v.temporal_klt = true;
  const Summary klt = h.Run("temporal Lucas-Kanade from the prior", v);
  v.min_ncc = 0.8;
  const Summary klt8 = h.Run("temporal Lucas-Kanade, NCC >= 0.8", v);
  v = o;
  v.inlier_px = 1.5;
  v.temporal_klt = true;
  const Summary klt15 = h.Run("temporal Lucas-Kanade, inliers 1.5 px", v);
  const Summary truth = h.Run("defaults, matching seeded by the true pose", o, true);
  for (const Summary* s : {&def, &corners, &more, &klt, &klt8, &klt15, &truth}) {
    EXPECT_GE(s->ok, 5);  // the features do estimate pairs: a comparison, not a failure to match
    EXPECT_GT(s->feat.t_mm, 1.3 * s->direct.t_mm);
    EXPECT_GT(s->feat.r_deg, 1.3 * s->direct.r_deg);
  }
  EXPECT_GT(def.pairs, 8);
  // Both short; the features no less than the direct chain.
  EXPECT_LT(klt.feat.ratio, 0.99);
  EXPECT_LT(klt.direct.ratio, 0.99);
  EXPECT_GT(klt.feat_ratio_dev, klt.direct_ratio_dev);
}

// Without pixel noise and under constant light the features barely improve (so noise is not
// what limits them) while the SLAM's direct chain gets worse; there the features win, but are
// still short by several per cent, far from the 1 % the scale bound needs.
TEST(CadFeatures, NoiseFreeConstantLight) {
  CadKeyframes h(true);
  const Summary def = h.Run("noise-free, constant light: defaults", {}, false, true);
  StereoFeatureOptions v;
  v.temporal_klt = true;
  const Summary klt = h.Run("noise-free, constant light: temporal Lucas-Kanade", v);
  for (const Summary* s : {&def, &klt}) EXPECT_GE(s->ok, 5);
  EXPECT_LT(klt.feat.t_mm, klt.direct.t_mm);
  EXPECT_GT(klt.feat.t_mm, 3.0);
  EXPECT_LT(klt.feat.ratio, 0.97);
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
