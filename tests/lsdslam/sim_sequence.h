#pragma once
// lsdslam test sequences from the `sim` library: the default APL tank scene (concrete floor,
// cinderblock, fiducial, UXO), the stereo rig's left camera without lens distortion (lsdslam
// takes undistorted images), head lights, rendered with the sim's noise model (8-bit, read + shot
// noise, 1 % gain jitter) and z-depth ground truth; poses from the gantry (radial arm orbiting the tank centre).
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "lsdslam/camera.h"
#include "lsdslam/frame.h"
#include "lsdslam/lie.h"
#include "sim/camera_renderer.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "tbb_test_util.h"

namespace serdp::lsdslam::test {

inline SE3 ToSE3(const Eigen::Isometry3d& p) { return SE3(Eigen::Quaterniond(p.linear()), p.translation()); }
inline Eigen::Isometry3d ToIso(const SE3& p) {
  Eigen::Isometry3d o = Eigen::Isometry3d::Identity();
  o.linear() = p.rotationMatrix();
  o.translation() = p.translation();
  return o;
}

// Under TSan the test data is generated on the calling thread only (tbb_test_util.h: the sim's
// texture baking and rendering loops), lsdslam's own TBB loops stay parallel.
inline constexpr bool kParallelRender = serdp::test::kParallelTbb;
using serdp::test::SerialTbbUnderTsan;

struct SimCamera {
  explicit SimCamera(int w = 320, int h = 240, bool head_lights = true)
      : serial_(SerialTbbUnderTsan()), scene(Spec()), renderer(scene, Rig(w, h, head_lights)) {
    serial_.reset();
    const CameraIntrinsics k = renderer.calibration().left;
    cam = PinholeCamera{k.width, k.height, k.fx, k.fy, k.cx, k.cy};
  }
  static sim::SceneSpec Spec() {
    sim::SceneSpec s = sim::DefaultTankScene();
    s.tank.texture_resolution = 0.002;  // 2 mm texels: finer than a 320x240 pixel at 1 m
    return s;
  }
  static sim::StereoRigOptions Rig(int w, int h, bool head_lights) {
    sim::StereoRigOptions o;
    o.width = w;
    o.height = h;
    o.focal_px = 0.8 * w;
    o.dist = {0, 0, 0, 0, 0};
    // Pixel noise sigma ~4 grey levels at mid-grey (read 1.5, shot sqrt(0.1 * 128)), the level
    // lsdslam's camera_pixel_noise2 = 16 assumes. The sim default (shot 0.5: ~8 levels) leaves the
    // depth filter at a 25 % median error on the noise-only gradient pixels.
    o.shot_noise = 0.1;
    if (!head_lights) {
      // Constant, non-directional light only. Mono direct tracking assumes brightness constancy;
      // the head's lights move with the camera and change the shading of every surface between
      // views (measured on the 360 deg orbit: ATE 77 % of the radius, scale 0.86, no loop edge).
      o.ambient = 0.8;
      o.light_power = 0;
    }
    return o;
  }
  // 8-bit left image at the pose; optional ground-truth inverse depth (1 / z, 0 = no surface).
  // `right`: the right image (the rig's 0.15 m baseline; rectified, as the lenses are ideal).
  cv::Mat Render(const SE3& world_from_cam, ImageF* idepth = nullptr, uint64_t seed = 1, int64_t index = 0,
                 cv::Mat* right = nullptr) const {
    const sim::StereoFrame f =
        renderer.Render(sim::FixedMotion(ToIso(world_from_cam)), 0, seed, index, kParallelRender);
    if (idepth) {
      *idepth = ImageF(cam.width, cam.height, 0.f);
      for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
          const float z = f.depth.at<float>(y, x);
          if (z > 0) (*idepth)(x, y) = 1.f / z;
        }
    }
    if (right) *right = f.right;
    return f.left;
  }
  std::optional<tbb::global_control> serial_;  // only during construction (declared first)
  sim::Scene scene;
  sim::StereoRenderer renderer;
  PinholeCamera cam;
};

// Gantry orbit around the tank centre (arm radius 0.75 m, head 0.55 m up, pitched 40 deg down,
// no head-yaw sweep). Returns the pose at arm angle `deg` (degrees from the start angle).
inline SE3 GantryPose(double deg, double start_deg = -110, double pitch_deg = 40) {
  sim::GantryOptions g;
  g.arm_yaw_start_deg = start_deg;
  g.arm_yaw_end_deg = start_deg + 360;
  g.head_yaw_sweep_deg = 0;
  g.head_pitch_deg = pitch_deg;
  g.duration = 1;
  const sim::GantryMotion m(g);
  // Invert the gantry's minimum-jerk profile so arm angles are uniform in `deg`.
  const double target = deg / 360.0;
  double lo = 0, hi = 1;
  for (int i = 0; i < 60; ++i) {
    const double s = 0.5 * (lo + hi);
    (s * s * s * (10 - 15 * s + 6 * s * s) < target ? lo : hi) = s;
  }
  return ToSE3(m.WorldFromHead(0.5 * (lo + hi)));
}

// Umeyama alignment (with scale) of est onto gt; returns RMSE of the aligned positions.
inline double AlignedRmse(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                          double* scale_out = nullptr, Sim3* gt_from_est = nullptr) {
  const size_t n = est.size();
  Eigen::Matrix3Xd A(3, n), B(3, n);
  for (size_t i = 0; i < n; ++i) {
    A.col(static_cast<Eigen::Index>(i)) = est[i];
    B.col(static_cast<Eigen::Index>(i)) = gt[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
  const double s = T.topLeftCorner<3, 3>().determinant() > 0 ? std::cbrt(T.topLeftCorner<3, 3>().determinant()) : 0;
  if (scale_out) *scale_out = s;
  if (gt_from_est)
    *gt_from_est = Sim3(Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>() / s)), T.topRightCorner<3, 1>(), s);
  double sse = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = T.topLeftCorner<3, 3>() * est[i] + T.topRightCorner<3, 1>();
    sse += (p - gt[i]).squaredNorm();
  }
  return std::sqrt(sse / static_cast<double>(n));
}

}  // namespace serdp::lsdslam::test
