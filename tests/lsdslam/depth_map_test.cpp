#include "lsdslam/depth_map.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "sim_sequence.h"

namespace serdp::lsdslam {
namespace {

using test::GantryPose;
using test::SimCamera;

struct DepthErrors {
  double median_rel = 0;
  double median_rel_converged = 0;  // over pixels the filter itself calls converged (var < 1e-3)
  int converged = 0;                // median |rho - rho_gt| / rho_gt over valid pixels
  double frac_within_3sigma = 0;
  int valid = 0;
};

// Over textured pixels (max gradient >= 15): hole-filled flat areas carry variance 0.125 and
// are not what the stereo measures.
DepthErrors Compare(const DepthMap& dm, const ImageF& gt) {
  const ImageF& mg = dm.keyframe()->max_gradient(0);
  std::vector<double> rel, rel_conv;
  int within = 0;
  for (int y = 4; y < gt.height - 4; ++y)
    for (int x = 4; x < gt.width - 4; ++x) {
      const auto& h = dm.at(x, y);
      if (!h.valid || gt(x, y) <= 0 || mg(x, y) < 15.f) continue;
      // Skip pixels at depth discontinuities (the box silhouette): the GT there is ambiguous.
      bool edge = false;
      for (int d = -2; d <= 2 && !edge; ++d)
        edge = std::abs(gt(x + d, y) - gt(x, y)) > 0.05f * gt(x, y) ||
               std::abs(gt(x, y + d) - gt(x, y)) > 0.05f * gt(x, y);
      if (edge) continue;
      const double e = h.idepth_smoothed - gt(x, y);
      rel.push_back(std::abs(e) / gt(x, y));
      if (h.var_smoothed < 1e-3f) rel_conv.push_back(rel.back());
      if (e * e < 9.0 * (h.var + 1e-6)) ++within;
    }
  DepthErrors out;
  out.valid = static_cast<int>(rel.size());
  if (rel.empty()) return out;
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  out.median_rel = rel[rel.size() / 2];
  out.frac_within_3sigma = static_cast<double>(within) / rel.size();
  out.converged = static_cast<int>(rel_conv.size());
  if (!rel_conv.empty()) {
    std::nth_element(rel_conv.begin(), rel_conv.begin() + rel_conv.size() / 2, rel_conv.end());
    out.median_rel_converged = rel_conv[rel_conv.size() / 2];
  }
  return out;
}

// The same flat-shaded view (two boxes and a disc on a uniform floor, contrast 20-60 grey levels, sensor
// noise 2 grey levels) at width W, blurred by 1 px per 320 px of width as the stereo tracking
// blur does: the share of pixels that get a depth hypothesis.
double HypothesisShare(int w, const Options& o) {
  const int h = w * 3 / 4;
  const double s = w / 320.0;
  cv::Mat img(h, w, CV_32FC1, cv::Scalar(60));
  cv::rectangle(img,
                cv::Rect(cv::Point(static_cast<int>(40 * s), static_cast<int>(50 * s)),
                         cv::Point(static_cast<int>(120 * s), static_cast<int>(150 * s))),
                cv::Scalar(120), cv::FILLED);
  cv::rectangle(img,
                cv::Rect(cv::Point(static_cast<int>(150 * s), static_cast<int>(90 * s)),
                         cv::Point(static_cast<int>(230 * s), static_cast<int>(200 * s))),
                cv::Scalar(80), cv::FILLED);
  cv::circle(img, cv::Point(static_cast<int>(270 * s), static_cast<int>(70 * s)), static_cast<int>(30 * s),
             cv::Scalar(100), cv::FILLED);
  cv::Mat noise(h, w, CV_32FC1);
  cv::setRNGSeed(7);
  cv::randn(noise, 0, 2);
  img += noise;
  cv::GaussianBlur(img, img, cv::Size(), s);
  const PinholeCamera cam{w, h, 272 * s, 272 * s, w / 2.0 - 0.5, h / 2.0 - 0.5};
  auto f = std::make_shared<Frame>(0, 0.0, cam, img);
  DepthMap dm(cam, o);
  dm.InitializeRandom(f);
  return static_cast<double>(dm.NumValid()) / (static_cast<double>(w) * h);
}

// Issue 16 item 3 (docs/lsdslam.md, "Sixth pass on cad"): with gradient_reference_width the
// depth map's gradient thresholds follow the width, so a view blurred with the width gives
// about the same share of depth pixels at any resolution; fixed thresholds lose most of them at
// 1280x960 (the cad scene then fell under min_good_per_all and lost tracking).
TEST(DepthMap, GradientThresholdsFollowTheWidth) {
  Options fixed;
  Options scaled;
  scaled.gradient_reference_width = 320;
  EXPECT_EQ(ScaledToWidth(scaled, 320).min_use_grad, scaled.min_use_grad);
  EXPECT_FLOAT_EQ(ScaledToWidth(scaled, 1280).min_use_grad, scaled.min_use_grad / 4);
  EXPECT_FLOAT_EQ(ScaledToWidth(scaled, 1280).min_epl_grad_squared, scaled.min_epl_grad_squared / 16);
  EXPECT_EQ(ScaledToWidth(fixed, 1280).min_use_grad, fixed.min_use_grad);
  const double at320 = HypothesisShare(320, scaled);
  EXPECT_EQ(at320, HypothesisShare(320, fixed));  // nothing changes at the reference width
  for (int w : {640, 960, 1280}) {
    const double a = HypothesisShare(w, scaled), b = HypothesisShare(w, fixed);
    std::printf("width %d: depth-pixel share %.4f scaled, %.4f fixed (320: %.4f)\n", w, a, b, at320);
    // Measured: 0.78 / 0.67 / 0.64 of the 320 px share scaled, 0.43 / 0.26 / 0.11 fixed (the 3x3
    // maximum of the gradient widens each edge by 1 px, which counts more at 320 px).
    EXPECT_GT(a, 0.55 * at320) << w;
    EXPECT_LT(a, 1.2 * at320) << w;
    EXPECT_GT(a, 1.5 * b) << w;
  }
  EXPECT_LT(HypothesisShare(1280, fixed), 0.2 * at320);
}

// Known motion (ground-truth poses), random initialisation: the EKF must converge.
TEST(DepthMap, ConvergesFromRandomInitWithKnownMotion) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  Options opt;
  opt.rescale_mean_idepth = false;  // metric, so errors compare with the GT directly
  const SE3 w_from_kf = GantryPose(20);
  ImageF gt;
  const cv::Mat img = sc.Render(w_from_kf, &gt, 1, 0);
  auto kf = std::make_shared<Frame>(0, 0.0, cam, img);
  DepthMap dm(cam, opt);
  dm.InitializeRandom(kf);
  const DepthErrors e0 = Compare(dm, gt);
  constexpr int kFrames = 20;
  for (int i = 1; i <= kFrames; ++i) {
    // Sideways translation of 4 mm per frame (8 cm total) with a small rotation.
    const SE3 kf_from_f = SE3::Exp((Vector6d() << 0.004 * i, 0.001 * i, 0.0, 0.0, 0.0015 * i, 0.0).finished());
    const cv::Mat fi = sc.Render(w_from_kf * kf_from_f, nullptr, 1, i);
    MappingFrame mf{std::make_shared<Frame>(i, 0.033 * i, cam, fi), kf_from_f.Inverse(), {}, 0.f};
    dm.Update({mf});
  }
  const DepthErrors e = Compare(dm, gt);
  std::printf(
      "random init: median rel err %.3f (%d px); after %d frames: %.4f (%d px), within 3 sigma %.2f; converged "
      "(var < 1e-3) %d px, median rel err %.4f\n",
      e0.median_rel, e0.valid, kFrames, e.median_rel, e.valid, e.frac_within_3sigma, e.converged,
      e.median_rel_converged);
  EXPECT_GT(e0.median_rel, 0.15);  // the initialisation is really random
  // sim tank floor/objects, sim noise: measured 10.3 % over all textured pixels, 3.1 % over the
  // converged ones (old constant-lighting renderer without noise: 6 % / 0.64 %).
  EXPECT_LT(e.median_rel, 0.15);            // stated bound: 15 % median over all textured pixels
  EXPECT_LT(e.median_rel_converged, 0.05);  // and 5 % over the pixels the filter calls converged
  EXPECT_GT(e.converged, e.valid / 3);
  EXPECT_GT(e.valid, 3000);
  EXPECT_GT(e.frac_within_3sigma, 0.6);
}

// Propagation to a new keyframe keeps inverse depth within its propagated variance.
TEST(DepthMap, PropagationPreservesDepthWithinVariance) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  Options opt;
  opt.rescale_mean_idepth = false;
  const SE3 w_from_a = GantryPose(20);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.05, 0.0, 0.08, 0.0, 0.03, 0.01).finished());
  ImageF gta, gtb;
  const cv::Mat ia = sc.Render(w_from_a, &gta, 1, 0);
  const cv::Mat ib = sc.Render(w_from_a * a_from_b, &gtb, 1, 1);
  auto fa = std::make_shared<Frame>(0, 0.0, cam, ia);
  auto fb = std::make_shared<Frame>(1, 0.1, cam, ib);
  ImageF var(cam.width, cam.height, -1.f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (fa->max_gradient(0)(x, y) > opt.min_use_grad && gta(x, y) > 0) var(x, y) = 1e-3f;
  DepthMap da(cam, opt);
  da.InitializeFromDepth(fa, gta, var);
  DepthMap db(cam, opt);
  const float factor = db.PropagateFrom(da, fb, a_from_b.Inverse(), {});
  EXPECT_FLOAT_EQ(factor, 1.f);
  const DepthErrors e = Compare(db, gtb);
  std::printf("propagated: %d px, median rel err %.4f, within 3 sigma %.3f\n", e.valid, e.median_rel,
              e.frac_within_3sigma);
  EXPECT_GT(e.valid, 3000);
  EXPECT_GT(e.frac_within_3sigma, 0.95);
  // Rescaling to mean inverse depth 1 (mono) scales idepth by the returned factor.
  Options mono = opt;
  mono.rescale_mean_idepth = true;
  DepthMap dc(cam, mono);
  const float f = dc.PropagateFrom(da, fb, a_from_b.Inverse(), {});
  EXPECT_NEAR(dc.MeanIdepth(), 1.0, 1e-3);
  EXPECT_NEAR(f * db.MeanIdepth(), 1.0, 1e-3);
}

// The stereo hook: external measurements fuse through the EKF (variance shrinks, value moves
// towards the more certain measurement).
TEST(DepthMap, FuseMeasurementIsAnEkfUpdate) {
  const PinholeCamera cam{320, 240, 256, 256, 159.5, 119.5};
  Options opt;
  cv::Mat img(cam.height, cam.width, CV_8UC1, cv::Scalar(100));
  auto f = std::make_shared<Frame>(0, 0.0, cam, img);
  DepthMap dm(cam, opt);
  ImageF id(cam.width, cam.height, 1.f), var(cam.width, cam.height, -1.f);
  var(10, 10) = 0.01f;
  dm.InitializeFromDepth(f, id, var);
  dm.FuseMeasurement(10, 10, 1.1f, 0.01f);
  EXPECT_NEAR(dm.at(10, 10).idepth, 1.0 + 0.1 * 0.0101 / 0.0201, 1e-4);
  EXPECT_LT(dm.at(10, 10).var, 0.0051);
  dm.FuseMeasurement(20, 20, 2.f, 0.001f);  // creates
  EXPECT_TRUE(dm.at(20, 20).valid);
  EXPECT_FLOAT_EQ(dm.at(20, 20).idepth, 2.f);
  dm.FuseMeasurement(10, 10, 3.f, 1e-4f);  // inconsistent but far more certain: replaces
  EXPECT_FLOAT_EQ(dm.at(10, 10).idepth, 3.f);
}

// temporal_var_fac_measured: 0 leaves pixels with a static measurement (here the seed) to it,
// 1 refines them by temporal stereo (upstream). Seed: the truth x 1.05 on textured pixels.
TEST(DepthMap, TemporalStereoOnMeasuredPixelsFollowsItsFactor) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  const SE3 w_from_kf = GantryPose(20);
  ImageF gt;
  const cv::Mat img = sc.Render(w_from_kf, &gt, 1, 0);
  ImageF seed(cam.width, cam.height, 0.f), var(cam.width, cam.height, -1.f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (gt(x, y) > 0) {
        seed(x, y) = 1.05f * gt(x, y);
        var(x, y) = 1e-2f;
      }
  auto run = [&](float fac, std::vector<DepthHypothesis>* before) {
    Options opt;
    opt.rescale_mean_idepth = false;
    opt.temporal_var_fac_measured = fac;
    auto kf = std::make_shared<Frame>(0, 0.0, cam, img);
    DepthMap dm(cam, opt);
    dm.InitializeFromDepth(kf, seed, var);
    *before = dm.hypotheses();
    DepthMapStats total;
    for (int i = 1; i <= 8; ++i) {
      const SE3 kf_from_f = SE3::Exp((Vector6d() << 0.004 * i, 0.001 * i, 0.0, 0.0, 0.0015 * i, 0.0).finished());
      const cv::Mat fi = sc.Render(w_from_kf * kf_from_f, nullptr, 1, i);
      const DepthMapStats st =
          dm.Update({MappingFrame{std::make_shared<Frame>(i, 0.033 * i, cam, fi), kf_from_f.Inverse(), {}, 0.f}});
      total.updated += st.updated;
    }
    return std::make_pair(total.updated, Compare(dm, gt).median_rel);
  };
  std::vector<DepthHypothesis> b0, b1;
  const auto [updated0, err0] = run(0.f, &b0);
  const auto [updated1, err1] = run(1.f, &b1);
  std::printf("seed 5 %% off: factor 0: %d temporal updates, median rel err %.4f; factor 1: %d, %.4f\n", updated0, err0,
              updated1, err1);
  EXPECT_EQ(updated0, 0);
  EXPECT_GT(updated1, 1000);
  EXPECT_NEAR(err0, 0.05, 0.005);  // the seed stays as measured
  EXPECT_LT(err1, 0.046);          // temporal stereo pulls it towards the (here true) motion: measured 0.044
}

}  // namespace
}  // namespace serdp::lsdslam
