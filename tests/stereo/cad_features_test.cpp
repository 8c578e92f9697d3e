// Issue 16 item 3, third pass: are sparse stereo features (corners matched along the row, PnP +
// stereo refinement between keyframes) a better keyframe-to-keyframe measurement than the direct
// tracking on the cad scene? Measured on the suite's cad data set (sensor noise, head lights,
// lens distortion, rectified as the SLAM does) against the simulator's ground truth, on the
// keyframe pairs of a SLAM run with the defaults. docs/lsdslam.md, "Third pass".
#include <cstdio>

#include "lsdslam/stereo/stereo_features.h"
#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;

const fs::path& CadDataset() {
  return serdp::test::SimDataset("slam_scene_cad", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.frames = 150;
    o.head.scene = sim::DefaultCadScene();
    sim::ApplyScenePreset("cad", &o.head);
  });
}

struct Pair {
  double t_mm = 0, r_deg = 0, ratio = 0;
};

Pair Error(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
  const Eigen::Isometry3d e = est * gt.inverse();
  Pair p;
  p.t_mm = e.translation().norm() * 1e3;
  p.r_deg = Eigen::AngleAxisd(e.rotation()).angle() * 180 / M_PI;
  p.ratio = est.translation().norm() / gt.translation().norm();
  return p;
}

TEST(CadFeatures, KeyframePairsAgainstGroundTruth) {
  const fs::path d = CadDataset();
  auto src = OpenEurocSource(d / "mav0");
  const auto calib = src->Calibration();
  ASSERT_TRUE(calib);
  StereoSlamOptions so;
  so.slam.threaded = false;
  const StereoRectifier rect(*calib, RectifierOptions{0, calib->left.width / 16 * 16, calib->left.height / 16 * 16});
  const RectifiedGeometry& rg = rect.Geometry();
  const StereoGeometry g{rg.f, rg.cx, rg.cy, rg.baseline, 192};
  const StereoFeatureOptions fo;
  std::map<double, StereoFeatures> feats;
  {
    StereoSlam slam(*calib, so);
    while (auto f = src->Next()) {
      cv::Mat l, r;
      rect.Rectify(f->left, f->right, &l, &r);
      feats[f->timestamp] = ExtractStereoFeatures(l, r, g, fo);
      slam.ProcessFrame(f->timestamp, f->left, f->right);
    }
    slam.Finish();
    const Trajectory kf = slam.GetKeyframeTrajectory();
    const Trajectory gt = ReadTumTrajectory(d / "groundtruth.tum");
    Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
    R.linear() = rg.R_left;  // rect_from_cam
    Pair sd, sf, sp;
    int n = 0, nf = 0;
    for (size_t k = 1; k < kf.size(); ++k) {
      const auto ga = InterpolatePose(gt, kf[k - 1].t), gb = InterpolatePose(gt, kf[k].t);
      ASSERT_TRUE(ga && gb);
      const Eigen::Isometry3d true_ba = gb->inverse() * *ga;  // cam frames
      const Eigen::Isometry3d direct_ba = kf[k].Pose().inverse() * kf[k - 1].Pose();
      const Pair ed = Error(direct_ba, true_ba);
      // The direct estimate seeds the feature matching, as in the SLAM.
      const SE3 prior(R * direct_ba * R.inverse());
      const FeatureRelativePose fp = EstimateRelativePose(feats[kf[k - 1].t], feats[kf[k].t], g, prior, fo);
      std::printf("kf %2zu (t %.2f -> %.2f, %5.1f mm): direct %6.2f mm %5.2f deg ratio %.3f", k, kf[k - 1].t, kf[k].t,
                  true_ba.translation().norm() * 1e3, ed.t_mm, ed.r_deg, ed.ratio);
      sd.t_mm += ed.t_mm;
      sd.r_deg += ed.r_deg;
      sd.ratio += ed.ratio;
      ++n;
      if (fp.ok) {
        const Pair ef = Error(R.inverse() * fp.b_from_a.Isometry() * R, true_ba);
        std::printf(" | features %6.2f mm %5.2f deg ratio %.3f (%zu/%zu pts, %d of %d matches, rms %.2f px)", ef.t_mm,
                    ef.r_deg, ef.ratio, feats[kf[k - 1].t].size(), feats[kf[k].t].size(), fp.inliers, fp.matches,
                    fp.rms_px);
        sf.t_mm += ef.t_mm;
        sf.r_deg += ef.r_deg;
        sf.ratio += ef.ratio;
        sp.t_mm += ed.t_mm;
        sp.ratio += ed.ratio;
        ++nf;
      } else {
        std::printf(" | features failed (%d matches)", fp.matches);
      }
      std::printf("\n");
    }
    std::printf("direct: mean %.2f mm %.3f deg ratio %.4f over %d pairs\n", sd.t_mm / n, sd.r_deg / n, sd.ratio / n,
                n);
    std::printf("features: mean %.2f mm %.3f deg ratio %.4f over %d pairs (direct on those: %.2f mm ratio %.4f)\n",
                sf.t_mm / nf, sf.r_deg / nf, sf.ratio / nf, nf, sp.t_mm / nf, sp.ratio / nf);
    EXPECT_GE(nf, n - 1);
    EXPECT_LT(sf.t_mm / nf, 0.5 * sp.t_mm / nf);
    EXPECT_NEAR(sf.ratio / nf, 1.0, 0.01);
  }
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
