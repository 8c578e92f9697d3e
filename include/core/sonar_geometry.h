#pragma once
// Imaging-sonar geometry shared by simulator, calibration and fusion.
//
// Sonar frame (documented in docs/formats.md): z forward along zero bearing, x to
// starboard, y down -- the same axes as the camera, so a head whose sonar sits under the
// cameras has an extrinsic rotation near identity. Bearing theta is positive to
// starboard, elevation phi positive up:
//   x = r cos(phi) sin(theta),  y = -r sin(phi),  z = r cos(phi) cos(theta).
#include <Eigen/Core>
#include <filesystem>

namespace serdp {

struct SonarPolar {
  double range = 0;      // metres
  double bearing = 0;    // radians, + to starboard
  double elevation = 0;  // radians, + up
};

Eigen::Vector3d SonarPolarToCartesian(const SonarPolar& p);
SonarPolar SonarCartesianToPolar(const Eigen::Vector3d& x_sonar);

// Rigid transform from the left camera to the sonar: X_sonar = R * X_leftcamera + t.
struct SonarExtrinsic {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d ToSonar(const Eigen::Vector3d& x_cam) const { return R * x_cam + t; }
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& x_sonar) const { return R.transpose() * (x_sonar - t); }
};

// OpenCV FileStorage YAML with R (3x3) and t (3x1, metres).
SonarExtrinsic ReadSonarExtrinsic(const std::filesystem::path& path);
void WriteSonarExtrinsic(const std::filesystem::path& path, const SonarExtrinsic& e);

}  // namespace serdp
