// Issue 16 item 2: the dense matcher's variance is honest on the simulator's ground-truth depth:
// >= 90 % of the inverse-depth errors lie within 3 sigma. Pinhole rig (no distortion, R = I),
// so the rendered pair is already rectified and the GT depth is on the matcher's pixel grid.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/sgm.h"
#include "sim/camera_renderer.h"
#include "sim/motion.h"
#include "sim/scene.h"

namespace serdp::lsdslam::stereo {
namespace {

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = sim::LookRotation(target - eye);
  p.translation() = eye;
  return p;
}

struct Honesty {
  size_t evaluated = 0, within3 = 0, bad2 = 0;
  double density = 0;
};

// Renders the tank from a few viewpoints (sensor noise on, as default) and scores the matcher.
Honesty Measure(int width, int height) {
  sim::SceneSpec spec = sim::DefaultTankScene();
  spec.tank.texture_resolution = 0.002;
  const sim::Scene scene(spec);
  sim::StereoRigOptions rig;
  rig.width = width;
  rig.height = height;
  rig.dist = {0, 0, 0, 0, 0};
  const sim::StereoRenderer renderer(scene, rig);
  const auto& calib = renderer.calibration();
  StereoDepthModel model;
  model.focal_px = calib.left.fx;
  model.baseline_m = rig.baseline;
  SgmOptions o;
  o.max_disparity = MaxDisparityForDepth(model.focal_px, model.baseline_m, 0.25, width);
  Honesty h;
  size_t pixels = 0, matched = 0;
  const std::vector<Eigen::Isometry3d> poses = {LookAt({0.5, -0.4, 0.45}, {0.1, 0.15, 0}),
                                                LookAt({-0.45, -0.35, 0.5}, {0.1, -0.05, 0}),
                                                LookAt({0.2, 0.55, 0.4}, {-0.06, 0.0, 0})};
  for (size_t i = 0; i < poses.size(); ++i) {
    const sim::StereoFrame f = renderer.Render(sim::FixedMotion(poses[i]), 0, 11 + i, static_cast<int64_t>(i));
    const DisparityMap d = ComputeSgmDisparity(f.left, f.right, o);
    {  // For the record: OpenCV SGBM_3WAY on the same view (no bound; docs/stereo.md).
      SgbmOptions so;
      so.max_disparity = o.max_disparity;
      const auto a = ScoreDisparity(ComputeSgbmDisparity(f.left, f.right, so).disparity, f.disparity);
      const auto b = ScoreDisparity(d.disparity, f.disparity);
      std::printf("%dx%d view %zu: dense bad2 %.4f gt_coverage %.3f | SGBM_3WAY bad2 %.4f gt_coverage %.3f\n", width,
                  height, i, b.bad2, b.gt_coverage, a.bad2, a.gt_coverage);
    }
    const InverseDepthMap inv = DisparityToInverseDepth(d, model);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const float z = f.depth.at<float>(y, x);
        if (!(z > 0)) continue;
        ++pixels;
        const float rho = inv.idepth.at<float>(y, x), var = inv.variance.at<float>(y, x);
        if (!std::isfinite(rho)) continue;
        ++matched;
        const double err = std::abs(rho - 1.0 / z);
        ++h.evaluated;
        h.within3 += err <= 3 * std::sqrt(var);
        h.bad2 += std::abs(d.disparity.at<float>(y, x) - f.disparity.at<float>(y, x)) > 2;
      }
  }
  h.density = pixels ? static_cast<double>(matched) / static_cast<double>(pixels) : 0;
  return h;
}

void Check(int width, int height, double min_density) {
  const Honesty h = Measure(width, height);
  ASSERT_GT(h.evaluated, 1000u);
  const double share = static_cast<double>(h.within3) / static_cast<double>(h.evaluated);
  std::printf("%dx%d: %.4f of %zu inverse-depth errors within 3 sigma, bad-2 %.4f, density %.3f\n", width, height,
              share, h.evaluated, static_cast<double>(h.bad2) / static_cast<double>(h.evaluated), h.density);
  EXPECT_GE(share, 0.90);
  EXPECT_GT(h.density, min_density);
}

// 320x240, f 272 px, B 0.15 m: 165 disparities for 0.25 m, searched at full resolution. The
// 2 mm texture is near the pixel size there (aliased differently in the two views): measured
// density 0.189 (bad-2 0.048); SGBM_3WAY covers 0.33-0.38 of the views at bad-2 0.05-0.11.
TEST(SgmSim, VarianceIsHonestFullResolution) { Check(320, 240, 0.15); }

// 640x480: 329 disparities exceed the cost-volume budget, so the pair is matched at half
// resolution and the disparity (and its sigma) doubled.
TEST(SgmSim, VarianceIsHonestHalfResolution) { Check(640, 480, 0.5); }

}  // namespace
}  // namespace serdp::lsdslam::stereo
