// Issue 16 item 5: the monocular two-view initialisation (lsdslam/stereo/two_view_init.h) on the
// simulated orbit under the default head lights, against the simulator's ground truth: the
// relative pose's direction and rotation, and the first frame's inverse depth up to scale.
#include "lsdslam/stereo/two_view_init.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/dataset.h"
#include "sim/sensor_head.h"
#include "slam_test_util.h"
#include "test_util_sim.h"

namespace serdp::lsdslam::stereo {
namespace {

using namespace testing;
namespace fs = std::filesystem;

// The suite's mono orbit (slam_scenes_test.cpp) without lens distortion, so that the raw left
// image is the pinhole image the ground-truth depth belongs to; 90 frames (3 s).
const fs::path& Dataset() {
  return serdp::test::SimDataset("two_view_init", [](sim::DatasetOptions& o) {
    o.head.sonar_rate = 0;
    o.head.cameras.fps = 30;
    o.head.cameras.dist = {0, 0, 0, 0, 0};
    o.frames = 90;
    o.write_depth = true;
  });
}

cv::Mat Grey(const cv::Mat& m) {
  if (m.channels() == 1) return m;
  cv::Mat g;
  cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
  return g;
}

double Quantile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

TEST(TwoViewInit, PoseAndDepthOnTheOrbit) {
  auto src = OpenEurocSource(Dataset() / "mav0");
  const auto calib = src->Calibration();
  ASSERT_TRUE(calib);
  ASSERT_FALSE(calib->left.HasDistortion());
  const CameraIntrinsics& k = calib->left;
  const PinholeCamera cam{k.width, k.height, k.fx, k.fy, k.cx, k.cy};
  TwoViewInitializer init(cam);
  int n = 0;
  while (auto f = src->Next()) {
    ++n;
    if (init.Add(Grey(f->left))) break;
  }
  ASSERT_TRUE(init.done()) << init.Describe();
  spdlog::info("two-view: {}", init.Describe());
  const int second = init.second_index();
  EXPECT_EQ(second, n - 1);
  EXPECT_GT(second, 10);  // the slow start: the first frames have no parallax

  // Pose against the ground truth (left camera, world_from_cam).
  const Trajectory gt = ReadTumTrajectory(Dataset() / "groundtruth.tum");
  ASSERT_GT(gt.size(), static_cast<size_t>(second));
  const Eigen::Isometry3d true_2_from_1 = gt[static_cast<size_t>(second)].Pose().inverse() * gt[0].Pose();
  const SE3 est = init.second_from_first();
  const double t_angle =
      std::acos(std::clamp(est.translation().normalized().dot(true_2_from_1.translation().normalized()), -1.0, 1.0)) *
      180 / M_PI;
  const Eigen::AngleAxisd r_err(Eigen::Matrix3d(est.rotationMatrix().transpose() * true_2_from_1.rotation()));
  spdlog::info(
      "two-view: translation direction off by {:.3f} deg, rotation by {:.4f} deg (true rotation {:.3f} deg, "
      "estimated {:.3f}; true t {} {} {}, estimated {} {} {})",
      t_angle, r_err.angle() * 180 / M_PI, Eigen::AngleAxisd(true_2_from_1.rotation()).angle() * 180 / M_PI,
      Eigen::AngleAxisd(est.rotationMatrix()).angle() * 180 / M_PI, true_2_from_1.translation().normalized().x(),
      true_2_from_1.translation().normalized().y(), true_2_from_1.translation().normalized().z(), est.translation().x(),
      est.translation().y(), est.translation().z());
  EXPECT_NEAR(est.translation().norm(), 1.0, 1e-6);
  // Measured 0.83 deg (direction) and 3.3 deg (rotation: 16.0 estimated for 14.0 true) at 12.6
  // deg of parallax: the rotation is the weak part; the depth below is what the SLAM uses.
  EXPECT_LT(t_angle, 3.0);
  EXPECT_LT(r_err.angle() * 180 / M_PI, 5.0);

  // Inverse depth of frame 0 against the ground truth (uint16 z in 0.1 mm), up to one scale.
  std::vector<fs::path> depths;
  for (const auto& e : fs::directory_iterator(Dataset() / "mav0" / "depth0" / "data")) depths.push_back(e.path());
  ASSERT_FALSE(depths.empty());
  std::sort(depths.begin(), depths.end());
  const cv::Mat z = cv::imread(depths.front().string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(z.type(), CV_16UC1);
  const DepthMeasurementImage& d = init.depth();
  std::vector<double> ratio;
  double sum = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const int zz = z.at<uint16_t>(y, x);
      if (!(d.var(x, y) > 0) || zz == 0) continue;
      ratio.push_back(d.idepth(x, y) * zz * 1e-4);  // estimated / true inverse depth
      sum += d.idepth(x, y);
    }
  const double density = static_cast<double>(ratio.size()) / (cam.width * cam.height);
  ASSERT_GT(density, 0.1);
  EXPECT_NEAR(sum / static_cast<double>(ratio.size()), 1.0, 1e-3);  // mean inverse depth 1, as a mono keyframe
  const double scale = Quantile(ratio, 0.5);
  std::vector<double> err;
  for (double r : ratio) err.push_back(std::abs(r / scale - 1));
  const double med = Quantile(err, 0.5), p90 = Quantile(err, 0.9);
  spdlog::info("two-view depth: density {:.3f}, |relative error| median {:.4f}, p90 {:.4f}", density, med, p90);
  EXPECT_LT(med, 0.04);
  EXPECT_LT(p90, 0.12);
}

// No motion, no parallax: the same frame again and again never makes a pair.
TEST(TwoViewInit, NoPairWithoutParallax) {
  auto src = OpenEurocSource(Dataset() / "mav0");
  const CameraIntrinsics k = src->Calibration()->left;
  TwoViewInitializer init(PinholeCamera{k.width, k.height, k.fx, k.fy, k.cx, k.cy});
  const cv::Mat img = Grey(src->Next()->left);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(init.Add(img));
  EXPECT_FALSE(init.done());
  EXPECT_THROW(init.Add(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))), InvalidArgument);
}

// The warp moves a plane at z = 2 seen by one camera into a camera 0.5 m behind it (z = 2.5).
TEST(TwoViewInit, WarpInverseDepthMovesAPlane) {
  const PinholeCamera cam{64, 48, 50, 50, 31.5, 23.5};
  ImageF id(64, 48, 0.5f), var(64, 48, 0.01f);
  const Sim3 target_from_source(SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.5)));
  const DepthMeasurementImage m = WarpInverseDepth(cam, id, var, cam, target_from_source, false);
  int n = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      if (!(m.var(x, y) > 0)) continue;
      ++n;
      EXPECT_NEAR(m.idepth(x, y), 0.4f, 1e-5);
      EXPECT_NEAR(m.var(x, y), 0.01f * std::pow(0.4f / 0.5f, 4.f), 1e-6);
    }
  EXPECT_GT(n, 64 * 48 / 2);  // the image shrinks by 2 / 2.5: holes between, none outside
  const DepthMeasurementImage u = WarpInverseDepth(cam, id, var, cam, target_from_source, true);
  for (size_t i = 0; i < u.var.data.size(); ++i)
    if (u.var.data[i] > 0) {
      EXPECT_NEAR(u.idepth.data[i], 1.f, 1e-5);
    }
}

}  // namespace
}  // namespace serdp::lsdslam::stereo
