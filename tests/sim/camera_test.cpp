// Camera rendering against analytic ground truth: fiducial corner through the saved
// calibration, depth, disparity and left/right photometric consistency.
#include "core/camera.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "sim/camera_renderer.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "test_util.h"

namespace serdp::sim {
namespace {

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = LookRotation(target - eye);
  p.translation() = eye;
  return p;
}

SceneSpec FastTank() {
  SceneSpec s = DefaultTankScene();
  s.tank.texture_resolution = 0.002;
  return s;
}

TEST(SimCamera, FiducialCornerProjectsThroughSavedCalibration) {
  Scene scene(FastTank());
  StereoRigOptions opt;
  opt.width = 480;
  opt.height = 360;
  StereoRenderer r(scene, opt);
  const auto dir = test::TempDir("fiducial");
  WriteStereoCalibration(dir / "calibration.yaml", r.calibration());
  const StereoCalibration saved = ReadStereoCalibration(dir / "calibration.yaml");
  ASSERT_TRUE(saved.left.HasDistortion());
  // Several viewpoints; the corner is off-centre so distortion matters.
  const std::vector<Eigen::Isometry3d> poses = {LookAt({0.45, -0.35, 0.45}, {0.05, 0.08, 0}),
                                                LookAt({-0.4, -0.3, 0.5}, {0.1, -0.05, 0}),
                                                LookAt({0.2, 0.55, 0.4}, {-0.06, 0.0, 0})};
  double worst = 0;
  for (const auto& world_from_left : poses) {
    const StereoFrame f = r.Render(FixedMotion(world_from_left), 0, 7, 0);
    for (int cam = 0; cam < 2; ++cam) {
      Eigen::Isometry3d cam_from_world = world_from_left.inverse();
      if (cam == 1) {
        Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
        right_from_left.linear() = saved.R;
        right_from_left.translation() = saved.T;
        cam_from_world = right_from_left * cam_from_world;
      }
      const Eigen::Vector2d px =
          (cam == 0 ? saved.left : saved.right).Project(cam_from_world * Eigen::Vector3d::Zero());
      ASSERT_GT(px.x(), 20);
      ASSERT_LT(px.x(), opt.width - 20);
      // Start the detector 2 px off and let it converge on the rendered X-junction.
      std::vector<cv::Point2f> corners{cv::Point2f(static_cast<float>(px.x() + 2), static_cast<float>(px.y() - 1.5))};
      cv::Mat gray = cam == 0 ? f.left : f.right;
      cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
      const double err = std::hypot(corners[0].x - px.x(), corners[0].y - px.y());
      worst = std::max(worst, err);
      EXPECT_LT(err, 0.5) << "camera " << cam << " projected " << px.transpose();
    }
  }
  RecordProperty("worst_corner_error_px", std::to_string(worst));
  std::printf("fiducial corner: worst reprojection error %.3f px\n", worst);
}

TEST(SimCamera, DepthMatchesAnalyticDistance) {
  // Floor only, camera looking straight down: every pixel sees the plane z = floor_z.
  SceneSpec s = FastTank();
  s.objects.clear();
  ObjectSpec sphere;
  sphere.type = ObjectType::kSphere;
  sphere.radius = 0.05;
  sphere.pose.translation() = Eigen::Vector3d(0.15, 0.05, s.tank.floor_z + 0.05);
  s.objects.push_back(sphere);
  Scene scene(s);
  StereoRigOptions opt;
  opt.width = 320;
  opt.height = 240;
  StereoRenderer r(scene, opt);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = LookRotation(Eigen::Vector3d(0.001, 0, -1));
  pose.translation() = Eigen::Vector3d(0.1, 0.1, 0.45);
  cv::Mat rad, depth;
  r.RenderLinear(pose, 0, &rad, &depth);
  const CameraIntrinsics& k = r.calibration().left;
  double worst_floor = 0, worst_sphere = 0;
  int n_sphere = 0;
  const Eigen::Vector3d c_cam = pose.inverse() * sphere.pose.translation();
  for (int y = 0; y < opt.height; ++y)
    for (int x = 0; x < opt.width; ++x) {
      const Eigen::Vector3d ray = k.Unproject(Eigen::Vector2d(x, y));  // z = 1
      // Analytic sphere hit (camera frame), else the floor plane.
      const Eigen::Vector3d d = ray.normalized();
      const double b = d.dot(c_cam), disc = b * b - (c_cam.squaredNorm() - 0.05 * 0.05);
      double z;
      if (disc >= 0) {
        z = (b - std::sqrt(disc)) * d.z();
        worst_sphere = std::max(worst_sphere, std::abs(depth.at<float>(y, x) - z));
        ++n_sphere;
      } else {
        const Eigen::Vector3d dw = pose.linear() * ray;
        z = (s.tank.floor_z - pose.translation().z()) / dw.z();  // ray has z = 1
        worst_floor = std::max(worst_floor, std::abs(depth.at<float>(y, x) - z));
      }
    }
  EXPECT_GT(n_sphere, 100);
  EXPECT_LT(worst_floor, 2e-5);   // float storage of ~0.47 m
  EXPECT_LT(worst_sphere, 2e-4);  // pixels at the limb have steep depth
  std::printf("depth: worst floor error %.2e m, sphere %.2e m (%d px)\n", worst_floor, worst_sphere, n_sphere);
}

StereoRigOptions Pinhole() {
  StereoRigOptions opt;
  opt.width = 320;
  opt.height = 240;
  opt.dist = {0, 0, 0, 0, 0};
  opt.read_noise = 0;
  opt.shot_noise = 0;
  opt.gain_jitter = 0;
  return opt;
}

TEST(SimCamera, DisparityIsFocalTimesBaselineOverDepth) {
  Scene scene(FastTank());
  const StereoRigOptions opt = Pinhole();
  StereoRenderer r(scene, opt);
  const Eigen::Isometry3d pose = LookAt({0.5, -0.4, 0.45}, {0.1, 0.15, 0});
  const StereoFrame f = r.Render(FixedMotion(pose), 0, 1, 0);
  const StereoCalibration& c = r.calibration();
  double worst_rel = 0, worst_geom = 0;
  for (int y = 0; y < opt.height; y += 3)
    for (int x = 0; x < opt.width; x += 3) {
      const float z = f.depth.at<float>(y, x);
      ASSERT_GT(z, 0);
      const double d = f.disparity.at<float>(y, x);
      worst_rel = std::max(worst_rel, std::abs(d - c.left.fx * opt.baseline / z) / d);
      // The 3D point seen by the left pixel projects into the right image at x - d.
      const Eigen::Vector3d p = c.left.Unproject(Eigen::Vector2d(x, y)) * z;
      const Eigen::Vector2d pr = c.right.Project(c.R * p + c.T);
      worst_geom = std::max(worst_geom, std::abs((x - pr.x()) - d) + std::abs(pr.y() - y));
    }
  EXPECT_LT(worst_rel, 1e-6);
  EXPECT_LT(worst_geom, 1e-3);
}

TEST(SimCamera, LeftRightConsistencyWithGroundTruthDisparity) {
  Scene scene(FastTank());
  const StereoRigOptions opt = Pinhole();
  StereoRenderer r(scene, opt);
  const Eigen::Isometry3d pose = LookAt({0.5, -0.4, 0.45}, {0.1, 0.15, 0});
  const StereoFrame f = r.Render(FixedMotion(pose), 0, 1, 0);
  cv::Mat mapx(f.left.size(), CV_32F), mapy(f.left.size(), CV_32F);
  for (int y = 0; y < f.left.rows; ++y)
    for (int x = 0; x < f.left.cols; ++x) {
      mapx.at<float>(y, x) = static_cast<float>(x) - f.disparity.at<float>(y, x);
      mapy.at<float>(y, x) = static_cast<float>(y);
    }
  cv::Mat warped, right_rad, right_depth, warped_depth;
  cv::remap(f.right, warped, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  // Occlusion mask from the right camera's own depth (R = I, so z agrees for a shared point).
  r.RenderLinear(pose, 1, &right_rad, &right_depth);
  cv::remap(right_depth, warped_depth, mapx, mapy, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  std::vector<double> res;
  double sum_grad = 0;
  int occluded = 0;
  for (int y = 1; y < f.left.rows - 1; ++y)
    for (int x = 1; x < f.left.cols - 1; ++x) {
      if (mapx.at<float>(y, x) < 1) continue;
      if (std::abs(warped_depth.at<float>(y, x) - f.depth.at<float>(y, x)) > 0.01 * f.depth.at<float>(y, x)) {
        ++occluded;
        continue;
      }
      res.push_back(std::abs(static_cast<double>(warped.at<uint8_t>(y, x)) - f.left.at<uint8_t>(y, x)));
      sum_grad += std::abs(f.left.at<uint8_t>(y, x + 1) - f.left.at<uint8_t>(y, x - 1)) / 2.0;
    }
  ASSERT_GT(res.size(), 0.5 * f.left.total());
  std::sort(res.begin(), res.end());
  const double median = res[res.size() / 2], p90 = res[res.size() * 9 / 10];
  double mean = 0;
  for (double v : res) mean += v;
  mean /= res.size();
  const double mean_grad = sum_grad / res.size();
  std::printf("left/right residual: median %.2f p90 %.2f mean %.2f (mean |gradient| %.2f, %d occluded px)\n", median,
              p90, mean, mean_grad, occluded);
  EXPECT_LE(median, 1.0);
  EXPECT_LE(p90, 4.0);
  EXPECT_LT(mean, 2.5);
  // The check is meaningful only if the images have texture: a one-pixel shift is visible.
  EXPECT_GT(mean_grad, 2 * mean);
}

TEST(SimCamera, TurbidityDimsAndVeils) {
  Scene scene(FastTank());
  StereoRigOptions clear = Pinhole();
  StereoRigOptions murky = clear;
  murky.turbidity = 1.5;
  const Eigen::Isometry3d pose = LookAt({0.5, -0.4, 0.45}, {0.1, 0.15, 0});
  cv::Mat a, b;
  StereoRenderer(scene, clear).RenderLinear(pose, 0, &a, nullptr);
  StereoRenderer(scene, murky).RenderLinear(pose, 0, &b, nullptr);
  cv::Mat ga, gb;
  cv::Laplacian(a, ga, CV_32F);
  cv::Laplacian(b, gb, CV_32F);
  // Contrast (texture energy) drops with attenuation; backscatter lifts the darkest pixels.
  EXPECT_LT(cv::norm(gb), 0.6 * cv::norm(ga));
  double min_a, min_b;
  cv::minMaxLoc(a, &min_a);
  cv::minMaxLoc(b, &min_b);
  EXPECT_GT(min_b, min_a);
}

}  // namespace
}  // namespace serdp::sim
