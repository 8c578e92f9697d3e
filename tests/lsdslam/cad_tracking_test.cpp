// Issue 16 item 3, the cad scene's ground-truth harness: keyframes of the sim's cad gantry with
// the sim's own depth on every gradient pixel, later frames tracked with TrackSE3 (the stereo
// SLAM's levels), no noise, constant light, no lens distortion, so what is left is the cost
// minimum itself. docs/lsdslam.md, "Fourth pass".
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <functional>
#include <map>

#include "lsdslam/tracker.h"
#include "sim/sensor_head.h"
#include "sim_sequence.h"

namespace serdp::lsdslam {
namespace {

using test::ToSE3;

struct Variant {
  int supersample = 1;  // radiance averaged over n x n rays per pixel (1 = one ray at the centre)
  float margin = 0.f;   // tracking_occluded_margin
  bool both_sides = false;
  bool from_truth = false;  // start at the true pose (else the identity)
  int coarsest = 3, finest = 0;
  int iterations = 0;  // > 0: this many LM iterations on every level (else the defaults)
  double blur = 0;     // Gaussian pre-blur sigma of both images (px)
  int both_sides_levels = kPyramidLevels;
  bool noise = false;            // the sim's default pixel noise (read 1.5, shot 0.5), float
  bool clean_selection = false;  // keyframe points where the noise-free image has gradient
  double selection_blur = 0;     // > 0: ... where the keyframe blurred by this has gradient
  std::function<void(Options&)> tweak = nullptr;
};

class CadHarness {
 public:
  CadHarness() : serial_(test::SerialTbbUnderTsan()), scene_(Head().scene) {
    serial_.reset();
    const sim::SensorHeadOptions h = Head();
    motion_ = std::make_unique<sim::GantryMotion>(h.gantry);
    fps_ = h.cameras.fps;
  }
  static sim::SensorHeadOptions Head() {
    sim::SensorHeadOptions h;
    h.scene = sim::DefaultCadScene();
    sim::ApplyScenePreset("cad", &h);
    h.cameras.width = 320;
    h.cameras.height = 240;
    h.cameras.fps = 20;
    h.cameras.dist = {0, 0, 0, 0, 0};
    h.cameras.light_power = 0;  // constant light
    h.cameras.ambient = 0.8;
    h.cameras.exposure = 1;
    return h;
  }
  const sim::StereoRenderer& Renderer(int n) {
    auto& r = renderers_[n];
    if (!r) {
      sim::StereoRigOptions o = Head().cameras;
      o.width *= n;
      o.height *= n;
      r = std::make_unique<sim::StereoRenderer>(scene_, o);
    }
    return *r;
  }
  PinholeCamera Camera() {
    const CameraIntrinsics k = Renderer(1).calibration().left;
    return PinholeCamera{k.width, k.height, k.fx, k.fy, k.cx, k.cy};
  }
  Eigen::Isometry3d Pose(int frame) const { return motion_->WorldFromHead(frame / fps_); }
  // Float image (radiance x 255, no noise, no quantisation); the depth is the centre ray's z.
  cv::Mat Render(int frame, int n, double blur, bool noise, ImageF* idepth = nullptr) {
    cv::Mat rad, depth;
    Renderer(n).RenderLinear(Pose(frame), 0, &rad, nullptr, test::kParallelRender);
    cv::Mat img;
    cv::resize(rad, img, cv::Size(rad.cols / n, rad.rows / n), 0, 0, cv::INTER_AREA);
    img *= 255.0;
    if (noise) {
      cv::RNG rng(static_cast<uint64_t>(frame) + 1);
      for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
          float& p = img.at<float>(y, x);
          p += static_cast<float>(rng.gaussian(std::sqrt(1.5 * 1.5 + 0.5 * std::max(0.f, p))));
        }
    }
    if (blur > 0) cv::GaussianBlur(img, img, cv::Size(), blur, blur, cv::BORDER_REFLECT);
    if (idepth) {
      cv::Mat r1;
      Renderer(1).RenderLinear(Pose(frame), 0, &r1, &depth, test::kParallelRender);
      *idepth = ImageF(depth.cols, depth.rows, 0.f);
      for (int y = 0; y < depth.rows; ++y)
        for (int x = 0; x < depth.cols; ++x) {
          const float z = depth.at<float>(y, x);
          if (z > 0) (*idepth)(x, y) = 1.f / z;
        }
    }
    return img;
  }

 private:
  std::optional<tbb::global_control> serial_;
  sim::Scene scene_;
  std::map<int, std::unique_ptr<sim::StereoRenderer>> renderers_;
  std::unique_ptr<sim::GantryMotion> motion_;
  double fps_ = 20;
};

struct PairError {
  double t_mm = 0, r_deg = 0, ratio = 0;  // ratio: |estimated t| / |true t|
};

// Mean errors over keyframes 0/30/60/90/120 and targets k+3/6/10/15.
PairError MeanError(CadHarness& h, const Variant& v, bool print = false) {
  Options opt;
  opt.tracking_finest_level = 0;
  if (v.iterations > 0) {
    opt.max_iterations.fill(v.iterations);
    opt.convergence_eps = 0.999999;
  }
  if (v.tweak) v.tweak(opt);
  const PinholeCamera cam = h.Camera();
  PairError sum;
  int n = 0;
  for (int k : {0, 30, 60, 90, 120}) {
    ImageF gt;
    const cv::Mat ik = h.Render(k, v.supersample, v.blur, v.noise, &gt);
    auto kf = std::make_shared<Frame>(k, k / 20.0, cam, ik);
    cv::Mat sel_img = v.clean_selection ? h.Render(k, v.supersample, v.blur, false) : ik;
    if (v.selection_blur > 0) cv::GaussianBlur(ik, sel_img, cv::Size(), v.selection_blur, v.selection_blur);
    const Frame clean(k, k / 20.0, cam, sel_img);
    const ImageF& sel = clean.max_gradient(0);
    ImageF var(cam.width, cam.height, -1.f);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        if (sel(x, y) > opt.min_use_grad && gt(x, y) > 0) var(x, y) = opt.var_gt_init_initial;
    kf->SetDepth(gt, var);
    auto ref = std::make_shared<TrackingReference>(
        *MakeTrackingReference(*kf, *kf->depth(), v.margin, nullptr, 0.f, opt.camera_pixel_noise2, v.both_sides));
    if (v.both_sides_levels < kPyramidLevels) {  // one side only on the coarser levels
      const auto one = MakeTrackingReference(*kf, *kf->depth(), v.margin);
      for (int l = v.both_sides_levels; l < kPyramidLevels; ++l) ref->points[l] = one->points[l];
    }
    for (int d : {3, 6, 10, 15}) {
      const Frame tf(k + d, (k + d) / 20.0, cam, h.Render(k + d, v.supersample, v.blur, v.noise));
      const SE3 t_from_k = ToSE3(h.Pose(k + d).inverse() * h.Pose(k));
      const TrackingResult r = TrackSE3(*ref, tf, v.from_truth ? t_from_k : SE3(), opt, {v.coarsest, v.finest});
      const SE3 err = r.target_from_ref.Rigid() * t_from_k.Inverse();
      PairError e;
      e.t_mm = err.translation().norm() * 1e3;
      e.r_deg = LogSO3(err.quaternion()).norm() * 180 / M_PI;
      e.ratio = r.target_from_ref.Rigid().translation().norm() / t_from_k.translation().norm();
      if (print)
        std::printf("  kf %3d +%2d: %6.2f mm %5.2f deg, |t| ratio %.3f, %zu points\n", k, d, e.t_mm, e.r_deg, e.ratio,
                    ref->points[0].size());
      sum.t_mm += e.t_mm;
      sum.r_deg += e.r_deg;
      sum.ratio += e.ratio;
      ++n;
    }
  }
  sum.t_mm /= n;
  sum.r_deg /= n;
  sum.ratio /= n;
  return sum;
}

// Measured rows (docs/lsdslam.md, "Fourth pass"); each is 20 keyframe / frame pairs.
TEST(CadTracking, GroundTruthHarness) {
  CadHarness h;
  auto run = [&](const char* what, const Variant& v) {
    const PairError e = MeanError(h, v);
    std::printf("%-58s %6.2f mm %6.3f deg\n", what, e.t_mm, e.r_deg);
    return e.t_mm;
  };
  const double plain = run("clean, every point, from the identity", {});
  run("clean, every point, level 0 only from the truth", {1, 0, false, true, 0, 0, 200});
  run("clean, 4x4 rays per pixel, level 0 only from the truth", {4, 0, false, true, 0, 0, 200});
  const double one = run("clean, margin 0.02", {1, 0.02f});
  const double both = run("clean, margin 0.02 both sides", {1, 0.02f, true});
  const double both02 = run("clean, margin 0.02 both sides on levels 0-2", {1, 0.02f, true, false, 3, 0, 0, 0, 3});
  Variant v{1, 0.02f, false, false, 3, 0, 0, 0, 5, true};
  const double noisy = run("noise, margin 0.02", v);
  run("noise, margin 0.02, level 0 only from the truth", {1, 0.02f, false, true, 0, 0, 200, 0, 5, true});
  v.clean_selection = true;
  const double clean_sel = run("noise, margin 0.02, points chosen on the noise-free image", v);
  v.clean_selection = false;
  v.selection_blur = 1;
  run("noise, margin 0.02, points chosen on the keyframe blurred 1 px", v);
  v.selection_blur = 0;
  v.blur = 1;
  const double blur = run("noise, margin 0.02, blur 1", v);
  // The occluded side of silhouettes biases the minimum; both sides on the coarsest level
  // leaves too few points there; under noise, the points that only noise selected (uniform
  // floor) move the coarse levels' minima, and a 1 px blur undoes it.
  EXPECT_LT(one, 0.6 * plain);
  EXPECT_LT(one, 5.0);
  EXPECT_LT(both02, 0.5 * both);
  EXPECT_LT(clean_sel, 0.5 * noisy);
  EXPECT_LT(blur, 0.5 * noisy);
  EXPECT_LT(blur, 4.5);
}

}  // namespace
}  // namespace serdp::lsdslam
