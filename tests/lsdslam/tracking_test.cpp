#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "lsdslam/depth_map.h"
#include "lsdslam/tracker.h"
#include "sim_sequence.h"

namespace serdp::lsdslam {
namespace {

using test::GantryPose;
using test::SimCamera;

// Semi-dense GT depth: textured pixels only, as the depth map would hold them.
void InitializeFromGroundTruth(DepthMap& dm, const FramePtr& f, const ImageF& gt, const Options& opt) {
  const PinholeCamera& cam = f->camera(0);
  ImageF var(cam.width, cam.height, -1.f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (f->max_gradient(0)(x, y) > opt.min_use_grad && gt(x, y) > 0) var(x, y) = opt.var_gt_init_initial;
  dm.InitializeFromDepth(f, gt, var);
}

// sim tank (gantry pose, floor ~0.85 m away, cinderblock and UXO in view), keyframe with
// ground-truth depth, second frame moved by 2 cm and 1.5 deg; sim sensor noise in both images.
TEST(Tracking, RenderedPairWithGroundTruthDepth) {
  const SimCamera sc(640, 480);
  const PinholeCamera& cam = sc.cam;
  const SE3 w_from_a = GantryPose(20);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.015, -0.01, 0.008, 0.01, -0.02, 0.012).finished());
  const SE3 w_from_b = w_from_a * a_from_b;
  cv::Mat ia, ib;
  ImageF gt;
  ia = sc.Render(w_from_a, &gt, 1, 0);
  ib = sc.Render(w_from_b, nullptr, 1, 1);
  Options opt;
  auto fa = std::make_shared<Frame>(0, 0.0, cam, ia);
  auto fb = std::make_shared<Frame>(1, 0.033, cam, ib);
  DepthMap dm(cam, opt);
  InitializeFromGroundTruth(dm, fa, gt, opt);
  auto ref = MakeTrackingReference(*fa, *fa->depth());
  ASSERT_GT(ref->points[1].size(), 5000u);
  const TrackingResult r = TrackSE3(*ref, *fb, SE3(), opt, {opt.tracking_coarsest_level, opt.tracking_finest_level});
  ASSERT_FALSE(r.diverged);
  EXPECT_TRUE(r.good);
  const SE3 err = r.target_from_ref.Rigid() * a_from_b;  // b_from_a * a_from_b = identity
  const double t_err_mm = err.translation().norm() * 1000.0;
  const double r_err_deg = LogSO3(err.quaternion()).norm() * 180.0 / M_PI;
  std::printf("tracking error: %.3f mm, %.4f deg, good/(good+bad) %.3f, usage %.3f, iterations %d\n", t_err_mm,
              r_err_deg, r.good_per_good_bad, r.point_usage, r.iterations);
  EXPECT_LT(t_err_mm, 1.0);
  EXPECT_LT(r_err_deg, 0.1);
  EXPECT_GT(r.good_per_good_bad, 0.9f);

  // The fast path (float, batched) agrees with the double-precision reference implementation.
  const TrackingResult rr =
      TrackSE3Reference(*ref, *fb, SE3(), opt, {opt.tracking_coarsest_level, opt.tracking_finest_level});
  const SE3 diff = r.target_from_ref.Rigid() * rr.target_from_ref.Rigid().Inverse();
  const double h_rel = (r.hessian - rr.hessian).norm() / rr.hessian.norm();
  std::printf("fast vs reference: %.2e mm, Hessian relative difference %.2e, iterations %d vs %d\n",
              diff.translation().norm() * 1e3, h_rel, r.iterations, rr.iterations);
  EXPECT_LT(diff.translation().norm(), 1e-5);  // 0.01 mm
  EXPECT_LT(LogSO3(diff.quaternion()).norm(), 1e-5);
  EXPECT_LT(h_rel, 1e-3);
  EXPECT_NEAR(r.good_per_good_bad, rr.good_per_good_bad, 1e-3);
  EXPECT_NEAR(r.point_usage, rr.point_usage, 1e-3);
  EXPECT_NEAR(r.mean_residual, rr.mean_residual, 1e-3 * rr.mean_residual);
  ASSERT_EQ(r.bad_level1.size(), rr.bad_level1.size());
  size_t flag_diff = 0;
  for (size_t i = 0; i < r.bad_level1.size(); ++i) flag_diff += r.bad_level1[i] != rr.bad_level1[i];
  EXPECT_LT(flag_diff, r.bad_level1.size() / 1000);
}

// Options::tracking_right_baseline: the target's right image as a second view. With
// ground-truth depth the pair tracks at least as well as the left image alone, its Hessian holds
// more translation information, and a wrong baseline (the wrong side) makes it fail.
TEST(Tracking, RightViewWithGroundTruthDepth) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  const double baseline = sc.renderer.calibration().Baseline();
  const SE3 w_from_a = GantryPose(20);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.015, -0.01, 0.008, 0.01, -0.02, 0.012).finished());
  ImageF gt;
  cv::Mat rb;
  cv::Mat ra;
  const cv::Mat ia = sc.Render(w_from_a, &gt, 1, 0, &ra);
  const cv::Mat ib = sc.Render(w_from_a * a_from_b, nullptr, 1, 1, &rb);
  Options opt;
  auto fa = std::make_shared<Frame>(0, 0.0, cam, ia);
  DepthMap dm(cam, opt);
  InitializeFromGroundTruth(dm, fa, gt, opt);
  auto ref = MakeTrackingReference(*fa, *fa->depth());
  // The keyframe's own right image confirms most of its points at the true baseline, few at a
  // wrong one (Point::right_ok).
  const Frame fra(0, 0.0, cam, ra);
  auto right_ok_share = [&](float b) {
    const auto r = MakeTrackingReference(*fa, *fa->depth(), 0.f, &fra, b, opt.camera_pixel_noise2);
    size_t ok = 0;
    for (const auto& p : r->points[0]) ok += p.right_ok;
    return static_cast<double>(ok) / static_cast<double>(r->points[0].size());
  };
  const double ok_true = right_ok_share(static_cast<float>(baseline)), ok_wrong = right_ok_share(0.8f * baseline);
  std::printf("right_ok share: %.3f at the true baseline, %.3f at 0.8 x\n", ok_true, ok_wrong);
  EXPECT_GT(ok_true, 0.8);
  EXPECT_LT(ok_wrong, 0.7 * ok_true);  // measured 0.854 and 0.506
  Frame fb(1, 0.1, cam, ib);
  fb.right_view = std::make_shared<const Frame>(1, 0.1, cam, rb);
  auto track = [&](float b) {
    Options o = opt;
    o.tracking_right_baseline = b;
    const TrackingResult r = TrackSE3(*ref, fb, SE3(), o, {3, 0});
    const SE3 err = r.target_from_ref.Rigid() * a_from_b;
    std::printf("right baseline %.3f m: %.3f mm, %.4f deg, H_xx %.3g\n", b, err.translation().norm() * 1e3,
                LogSO3(err.quaternion()).norm() * 180 / M_PI, r.hessian(0, 0));
    return std::make_pair(r, err);
  };
  const auto [left, left_err] = track(0.f);
  const auto [both, both_err] = track(static_cast<float>(baseline));
  ASSERT_TRUE(left.good);
  ASSERT_TRUE(both.good);
  EXPECT_LT(both_err.translation().norm(), 1e-3);
  EXPECT_LT(LogSO3(both_err.quaternion()).norm(), 0.1 * M_PI / 180);
  EXPECT_LT(both_err.translation().norm(), left_err.translation().norm() + 2e-4);
  // Measured: 1.07 mm alone, 0.82 mm with the right view; H_xx 9.6e9 -> 1.35e10.
  EXPECT_GT(both.hessian(0, 0), 1.25 * left.hessian(0, 0));
  // The quality figures stay the left view's.
  EXPECT_NEAR(both.good_per_good_bad, left.good_per_good_bad, 0.02);
  // A right view that is not where the option says does not fit (measured 1.63 mm, H_xx 1.05e10:
  // its residuals are mostly cut by the Huber weights).
  const auto [wrong, wrong_err] = track(static_cast<float>(2 * baseline));
  EXPECT_GT(wrong_err.translation().norm(), 1.5 * both_err.translation().norm());
  EXPECT_LT(wrong.hessian(0, 0), 0.9 * both.hessian(0, 0));
}

TEST(Tracking, AffineBrightnessAndLossDetection) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  const SE3 w_from_a = GantryPose(40);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.01, 0.005, 0.0, 0.0, 0.01, 0.0).finished());
  ImageF gt;
  const cv::Mat ia = sc.Render(w_from_a, &gt, 1, 0);
  cv::Mat ib;
  sc.Render(w_from_a * a_from_b, nullptr, 1, 1).convertTo(ib, CV_32F);
  cv::Mat ib_bright = ib * 0.8 + 20.0;  // global gain/offset change
  Options opt;
  opt.use_affine_lighting = true;
  auto fa = std::make_shared<Frame>(0, 0.0, cam, ia);
  ImageF var(cam.width, cam.height, -1.f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (fa->max_gradient(0)(x, y) > opt.min_use_grad && gt(x, y) > 0) var(x, y) = 1e-4f;
  DepthMap dm(cam, opt);
  dm.InitializeFromDepth(fa, gt, var);
  auto ref = MakeTrackingReference(*fa, *fa->depth());
  Frame fb(1, 0.1, cam, ib_bright);
  const TrackingResult r = TrackSE3(*ref, fb, SE3(), opt, {3, 1});
  ASSERT_TRUE(r.good);
  // The gain estimate is biased low by bilinear smoothing of the target samples (~10 %).
  EXPECT_NEAR(r.affine_a, 0.8, 0.15);
  std::printf("affine a %.3f b %.2f (true 0.8, 20)\n", r.affine_a, r.affine_b);
  const SE3 err = r.target_from_ref.Rigid() * a_from_b;
  EXPECT_LT(err.translation().norm(), 2e-3);
  // A frame looking elsewhere (other side of the tank, pitched up at the wall) must be reported
  // as not good / diverged.
  const cv::Mat other = sc.Render(GantryPose(200, -110, -10), nullptr, 1, 2);
  Frame fo(2, 0.2, cam, other);
  opt.use_affine_lighting = false;
  const TrackingResult bad = TrackSE3(*ref, fo, SE3(), opt, {3, 1});
  EXPECT_FALSE(bad.good);
}

// Two keyframes with ground-truth depth (cinderblock and UXO on the floor: depth edges and occlusions):
// the Sim(3) alignment both ways recovers the relative pose, and the pair passes the constraint
// search's reciprocal test (threshold 6000 * 1.5). Before the depth-edge/occlusion gates the
// alignment ended 3 cm / 3 deg off with a Mahalanobis value of 1.7e5 (no edge was ever accepted).
TEST(Tracking, Sim3KeyframePairWithGroundTruthDepthIsReciprocal) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  const SE3 w_from_a = GantryPose(20);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.04, 0.01, 0.01, 0.0, -0.05, 0.01).finished());
  ImageF ga, gb;
  const cv::Mat ia = sc.Render(w_from_a, &ga, 1, 0);
  const cv::Mat ib = sc.Render(w_from_a * a_from_b, &gb, 1, 1);
  Options opt;
  auto fa = std::make_shared<Frame>(0, 0.0, cam, ia);
  auto fb = std::make_shared<Frame>(1, 0.1, cam, ib);
  auto seed = [&](const std::shared_ptr<Frame>& f, const ImageF& gt) {
    ImageF var(cam.width, cam.height, -1.f);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        if (f->max_gradient(0)(x, y) > opt.min_use_grad && gt(x, y) > 0) var(x, y) = opt.var_gt_init_initial;
    DepthMap dm(cam, opt);
    dm.InitializeFromDepth(f, gt, var);
  };
  seed(fa, ga);
  seed(fb, gb);
  const auto ra = MakeTrackingReference(*fa, *fa->depth());
  const auto rb = MakeTrackingReference(*fb, *fb->depth());
  const AlignmentLevels lv{opt.constraint_search_level_coarse, opt.constraint_search_level_fine};
  const TrackingResult ab = TrackSim3(*ra, *fb, *fb->depth(), Sim3(), opt, lv);
  const TrackingResult ba = TrackSim3(*rb, *fa, *fa->depth(), Sim3(), opt, lv);
  ASSERT_FALSE(ab.diverged);
  ASSERT_FALSE(ba.diverged);
  const Sim3 err = ab.target_from_ref * Sim3(a_from_b);
  const double maha = ReciprocalMahalanobis(ab, ba);
  std::printf("Sim3 a->b error %.3f mm, %.4f deg, scale %.5f; reciprocal Mahalanobis %.1f, good %.2f / %.2f\n",
              err.translation().norm() * 1e3, LogSO3(err.quaternion()).norm() * 180 / M_PI, err.scale(), maha,
              ab.good_per_good_bad, ba.good_per_good_bad);
  // Measured on the sim pair: 1.44 mm, 0.135 deg, scale 0.9991 (the head's lights move with the
  // camera, so shading differs between the two views; on the old constant-lighting renderer
  // 0.09 mm). Stated bounds: 3 mm, 0.3 deg, scale within 0.3 %.
  EXPECT_LT(err.translation().norm(), 3e-3);
  EXPECT_LT(LogSO3(err.quaternion()).norm(), 0.3 * M_PI / 180);
  EXPECT_NEAR(err.scale(), 1.0, 3e-3);
  EXPECT_LT(maha, 6000.0 * opt.loop_closure_strictness);
}

// Options::tracking_occluded_margin: a depth step (far left half, near right half); the far
// points within 2 px of the step (level 0) leave the reference, the near ones and the rest stay.
TEST(Tracking, OccludedSideOfADepthEdgeIsNotTracked) {
  const PinholeCamera cam{64, 48, 50, 50, 31.5, 23.5};
  cv::Mat img(cam.height, cam.width, CV_8U);
  cv::randu(img, 0, 255);
  auto f = std::make_shared<Frame>(0, 0.0, cam, img);
  ImageF id(cam.width, cam.height, 1.f), var(cam.width, cam.height, 1e-4f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = cam.width / 2; x < cam.width; ++x) id(x, y) = 2.f;
  f->SetDepth(id, var);
  auto has = [](const TrackingReference& r, int x, int y, int w) {
    for (const auto& p : r.points[0])
      if (p.pixel == y * w + x) return true;
    return false;
  };
  const auto all = MakeTrackingReference(*f, *f->depth());
  const auto kept = MakeTrackingReference(*f, *f->depth(), 0.02f);
  const int y = cam.height / 2, e = cam.width / 2;
  for (int x : {e - 2, e - 1}) {
    EXPECT_TRUE(has(*all, x, y, cam.width));
    EXPECT_FALSE(has(*kept, x, y, cam.width)) << x;
  }
  for (int x : {e - 4, e - 3, e, e + 1, e + 5}) EXPECT_TRUE(has(*kept, x, y, cam.width)) << x;
  // Rows 2..h-3 of the level: 2 far columns per row gone, nothing else.
  EXPECT_EQ(all->points[0].size() - kept->points[0].size(), static_cast<size_t>(2 * (cam.height - 4)));
  // Both sides: the near side's 2 columns go too.
  const auto both = MakeTrackingReference(*f, *f->depth(), 0.02f, nullptr, 0.f, 16.f, true);
  for (int x : {e - 2, e - 1, e, e + 1}) EXPECT_FALSE(has(*both, x, y, cam.width)) << x;
  for (int x : {e - 4, e - 3, e + 2, e + 5}) EXPECT_TRUE(has(*both, x, y, cam.width)) << x;
  EXPECT_EQ(all->points[0].size() - both->points[0].size(), static_cast<size_t>(4 * (cam.height - 4)));
  // A step smaller than the margin is no edge.
  for (int yy = 0; yy < cam.height; ++yy)
    for (int x = cam.width / 2; x < cam.width; ++x) id(x, yy) = 1.01f;
  f->SetDepth(id, var);
  EXPECT_EQ(MakeTrackingReference(*f, *f->depth(), 0.02f)->points[0].size(),
            MakeTrackingReference(*f, *f->depth())->points[0].size());
}

// A Frame with a tracking image (FrameInput::tracking_image, the stereo SLAM's tracking-only
// blur) keeps two pyramids: the mapping reads `image`, the tracker `tracking_image`, for the
// target frame and for a keyframe's reference intensities alike. Without one they are the same
// pyramid (no copy).
TEST(Tracking, TrackerSeesTheTrackingPyramidAndTheMappingItsOwn) {
  const SimCamera sc(320, 240);
  const PinholeCamera& cam = sc.cam;
  const SE3 w_from_a = GantryPose(20);
  const SE3 a_from_b = SE3::Exp((Vector6d() << 0.01, -0.008, 0.006, 0.008, -0.015, 0.01).finished());
  ImageF gt;
  const cv::Mat ia = sc.Render(w_from_a, &gt, 1, 0), ib = sc.Render(w_from_a * a_from_b, nullptr, 1, 1);
  cv::Mat ia_blur, ib_blur;
  ia.convertTo(ia_blur, CV_32F);
  ib.convertTo(ib_blur, CV_32F);
  cv::GaussianBlur(ia_blur, ia_blur, cv::Size(), 1.0, 1.0, cv::BORDER_REFLECT);
  cv::GaussianBlur(ib_blur, ib_blur, cv::Size(), 1.0, 1.0, cv::BORDER_REFLECT);
  const cv::Mat flat(cam.height, cam.width, CV_8UC1, cv::Scalar(100));

  const Frame shared(0, 0.0, cam, ia);
  EXPECT_FALSE(shared.has_tracking_pyramid());
  for (int l = 0; l < kPyramidLevels; ++l) {
    EXPECT_EQ(&shared.tracking_image(l), &shared.image(l));
    EXPECT_EQ(&shared.tracking_gx(l), &shared.gx(l));
    EXPECT_EQ(&shared.tracking_max_gradient(l), &shared.max_gradient(l));
  }
  const Frame two(0, 0.0, cam, ia, ia_blur);
  ASSERT_TRUE(two.has_tracking_pyramid());
  float d_img = 0, d_track = 0;
  int mapping_grad = 0, tracking_grad = 0;
  const Options opt;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      d_img = std::max(d_img, std::abs(two.image(0)(x, y) - ia.at<uint8_t>(y, x)));
      d_track = std::max(d_track, std::abs(two.tracking_image(0)(x, y) - ia_blur.at<float>(y, x)));
      mapping_grad += two.max_gradient(0)(x, y) >= opt.min_use_grad;
      tracking_grad += two.tracking_max_gradient(0)(x, y) >= opt.min_use_grad;
    }
  EXPECT_EQ(d_img, 0.f);    // the mapping's level 0 is the unblurred input
  EXPECT_EQ(d_track, 0.f);  // the tracking's is the blurred one
  std::printf("pixels passing min_use_grad: mapping image %d, tracking image %d\n", mapping_grad, tracking_grad);
  EXPECT_GT(mapping_grad, tracking_grad);  // the blur removes gradient the mapping keeps

  // The keyframe's depth on the tracking image's gradient pixels; its mapping image is flat, so
  // only the tracking pyramid carries the texture. The target the same way round.
  auto fa = std::make_shared<Frame>(0, 0.0, cam, flat, ia_blur);
  ImageF var(cam.width, cam.height, -1.f);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (fa->tracking_max_gradient(0)(x, y) > opt.min_use_grad && gt(x, y) > 0) var(x, y) = 1e-4f;
  fa->SetDepth(gt, var);
  const auto ref = MakeTrackingReference(*fa, *fa->depth());
  ASSERT_GT(ref->points[0].size(), 5000u);
  for (const auto& pt : ref->points[0]) ASSERT_EQ(pt.intensity, fa->tracking_image(0).data[pt.pixel]);
  const AlignmentLevels levels{3, 0};
  const Frame fb(1, 0.05, cam, flat, ib_blur);
  for (bool reference : {false, true}) {
    const TrackingResult r =
        reference ? TrackSE3Reference(*ref, fb, SE3(), opt, levels) : TrackSE3(*ref, fb, SE3(), opt, levels);
    ASSERT_FALSE(r.diverged);
    const SE3 err = r.target_from_ref.Rigid() * a_from_b;
    std::printf("%s: tracked on the tracking pyramids, error %.3f mm\n", reference ? "reference" : "fast",
                err.translation().norm() * 1e3);
    EXPECT_LT(err.translation().norm(), 2e-3);
  }
  // Swapped (the texture in the mapping image only): nothing to align on.
  const Frame fb_swapped(1, 0.05, cam, ib_blur, flat);
  const TrackingResult bad = TrackSE3(*ref, fb_swapped, SE3(), opt, levels);
  EXPECT_TRUE(bad.diverged || !bad.good || (bad.target_from_ref.Rigid() * a_from_b).translation().norm() > 2e-3);
}

}  // namespace
}  // namespace serdp::lsdslam
