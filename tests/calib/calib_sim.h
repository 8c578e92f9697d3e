#pragma once
// Test-side simulation of camera-sonar calibration observations: a chessboard target with
// a reflector at its origin placed inside the sonar's field of view, imaged by a pinhole +
// radtan camera (corners with pixel noise -> solvePnP) and measured by the sonar as
// (range, bearing) with noise, the elevation lost.
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "calib/board.h"
#include "calib/camera_sonar.h"
#include "core/camera.h"

namespace serdp::calib::test {

constexpr double kDeg = M_PI / 180.0;

inline Eigen::Matrix3d Euler(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

struct SimScene {
  CameraIntrinsics cam;
  SonarExtrinsic truth;
  ChessboardSpec board{9, 6, 0.03};
  double aperture = 12 * kDeg;
  double pixel_sigma = 0.3;    // corner detection noise (px)
  double range_sigma = 0.003;  // reflector range noise (m)
  double range_resolution = 0.0025;
  double bearing_sigma = 0.15 * kDeg;
  // 0: reflector anywhere within the aperture (uniform, +-0.45 aperture). > 0: each pose is
  // the frame of the strongest reflector return while the target is swept through the
  // beam, so its elevation is on the beam axis with this spread.
  double peak_elevation_sigma = 0;
  double min_range = 0.9, max_range = 2.4;  // reflector ranges (m)

  SimScene() {
    cam.width = 1920;
    cam.height = 1080;
    cam.fx = 1500;
    cam.fy = 1500;
    cam.cx = 960;
    cam.cy = 540;
    cam.dist = {-0.1, 0.05, 0.001, -0.0005, 0};
    // Sonar below and slightly ahead of the left camera, pitched down a little.
    truth.R = Euler(-5 * kDeg, 2 * kDeg, 1 * kDeg);
    const Eigen::Vector3d sonar_in_cam(0.08, 0.18, 0.05);
    truth.t = -truth.R * sonar_in_cam;
  }
};

// One observation with the reflector at `where` in the sonar and the board rotated by
// `tilt` (board z away from the camera when tilt = I); false when the board is not fully
// visible or does not face the camera.
inline bool MakeObservation(const SimScene& s, const SonarPolar& where, const Eigen::Matrix3d& tilt, std::mt19937& rng,
                            TargetObservation* o) {
  const Eigen::Vector3d origin_cam = s.truth.ToCamera(SonarPolarToCartesian(where));
  const Eigen::Matrix3d r_ct = tilt;
  const auto obj = BoardObjectPoints(s.board);
  std::normal_distribution<double> px(0, s.pixel_sigma > 0 ? s.pixel_sigma : 1);
  const double pscale = s.pixel_sigma > 0 ? 1 : 0;
  std::vector<cv::Point2f> img;
  for (const auto& p : obj) {
    const Eigen::Vector3d x = r_ct * Eigen::Vector3d(p.x, p.y, p.z) + origin_cam;
    if (x.z() < 0.2) return false;
    const Eigen::Vector2d uv = s.cam.Project(x);
    if (uv.x() < 20 || uv.y() < 20 || uv.x() > s.cam.width - 20 || uv.y() > s.cam.height - 20) return false;
    img.emplace_back(static_cast<float>(uv.x() + pscale * px(rng)), static_cast<float>(uv.y() + pscale * px(rng)));
  }
  if (r_ct.col(2).dot(origin_cam.normalized()) < 0.3) return false;
  cv::Mat k, d(1, 5, CV_64F), rvec, tvec;
  cv::eigen2cv(s.cam.K(), k);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = s.cam.dist[static_cast<size_t>(i)];
  cv::solvePnP(obj, img, k, d, rvec, tvec);
  std::vector<cv::Point2f> back;
  cv::projectPoints(obj, rvec, tvec, k, d, back);
  double se = 0;
  for (size_t i = 0; i < img.size(); ++i) se += std::pow(cv::norm(img[i] - back[i]), 2);
  cv::Mat rm;
  cv::Rodrigues(rvec, rm);
  cv::cv2eigen(rm, o->R_cam_target);
  cv::cv2eigen(tvec.reshape(1, 3), o->t_cam_target);
  o->pnp_rms_px = std::sqrt(se / static_cast<double>(img.size()));
  std::normal_distribution<double> nr(0, s.range_sigma > 0 ? s.range_sigma : 1),
      nb(0, s.bearing_sigma > 0 ? s.bearing_sigma : 1);
  const double r = where.range + (s.range_sigma > 0 ? nr(rng) : 0);
  o->range = std::round(r / s.range_resolution) * s.range_resolution;
  o->bearing = where.bearing + (s.bearing_sigma > 0 ? nb(rng) : 0);
  return true;
}

// n observations spread over the sonar field of view (range as SimScene says, bearing
// +-25 deg, elevation as SimScene::peak_elevation_sigma says) with random board tilts of
// up to +-35 deg (+-20 deg roll).
inline std::vector<TargetObservation> SimulateObservations(const SimScene& s, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ur(s.min_range, s.max_range), ub(-25 * kDeg, 25 * kDeg),
      ue(-0.45 * s.aperture, 0.45 * s.aperture), tilt(-35 * kDeg, 35 * kDeg), roll(-20 * kDeg, 20 * kDeg);
  std::normal_distribution<double> pe(0, s.peak_elevation_sigma > 0 ? s.peak_elevation_sigma : 1);
  std::vector<TargetObservation> out;
  for (int attempt = 0; static_cast<int>(out.size()) < n && attempt < 100000; ++attempt) {
    TargetObservation o;
    o.frame = static_cast<int>(out.size());
    const double el = s.peak_elevation_sigma > 0 ? pe(rng) : ue(rng);
    if (MakeObservation(s, {ur(rng), ub(rng), el}, Euler(tilt(rng), tilt(rng), roll(rng)), rng, &o)) out.push_back(o);
  }
  return out;
}

}  // namespace serdp::calib::test
