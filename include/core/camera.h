#pragma once
// Pinhole camera with radial-tangential (OpenCV "plumb bob") distortion, and the stereo
// calibration file formats users expect: OpenCV FileStorage stereo YAML (K1 D1 K2 D2 R T
// E F, image size) and ROS camera_info YAML. See docs/formats.md.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>

namespace serdp {

struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // OpenCV order: k1 k2 p1 p2 k3.
  std::array<double, 5> dist{0, 0, 0, 0, 0};

  Eigen::Matrix3d K() const;
  bool HasDistortion() const;
  // Normalized (x/z, y/z) -> distorted normalized coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xn) const;
  // Inverse of Distort by fixed-point iteration (as cv::undistortPoints).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xd) const;
  // Camera-frame point (z forward) -> pixel, with distortion. z must be > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const;
  // Pixel -> unit-depth ray (z = 1) in the camera frame, removing distortion.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& px) const;
  // Throws InvalidArgument when sizes or focal lengths are not positive.
  void Validate() const;
};

// Two cameras; X_right = R * X_left + T (the cv::stereoCalibrate convention), metres.
struct StereoCalibration {
  CameraIntrinsics left, right;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();

  double Baseline() const { return T.norm(); }
  Eigen::Matrix3d Essential() const;
  Eigen::Matrix3d Fundamental() const;
  void Validate() const;
};

// OpenCV FileStorage YAML with image_width, image_height, K1, D1, K2, D2, R, T, E, F.
// The reader also accepts M1/M2 for K1/K2 and an `image_size` or `size` [w, h] pair.
StereoCalibration ReadStereoCalibration(const std::filesystem::path& path);
void WriteStereoCalibration(const std::filesystem::path& path, const StereoCalibration& calib);

// ROS camera_info YAML (camera_calibration_parsers keys). R and P are written for a
// stereo pair when given (rectification), identity/K otherwise.
CameraIntrinsics ReadRosCameraInfo(const std::filesystem::path& path);
void WriteRosCameraInfo(const std::filesystem::path& path, const CameraIntrinsics& cam,
                        const std::string& camera_name,
                        const Eigen::Matrix3d& rectification = Eigen::Matrix3d::Identity(),
                        const Eigen::Matrix<double, 3, 4>* projection = nullptr);

}  // namespace serdp
