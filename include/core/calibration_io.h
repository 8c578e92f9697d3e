#pragma once
// Stereo calibrations from the files users have: OpenCV stereo YAML (core), a ROS
// camera_info pair (left + right, with R and P), and EuRoC sensor.yaml files (cam0/cam1 with
// T_BS body-from-sensor extrinsics). All return X_right = R X_left + T (metres).
#include <filesystem>
#include <string>

#include "core/camera.h"

namespace serdp {

// EuRoC: two sensor.yaml files (intrinsics [fu fv cu cv], radial-tangential distortion,
// resolution, T_BS). The extrinsic is T_cam1_cam0 = inv(T_B_cam1) * T_B_cam0.
StereoCalibration ReadEurocStereoCalibration(const std::filesystem::path& cam0_yaml,
                                             const std::filesystem::path& cam1_yaml);

// ROS camera_info pair of a calibrated stereo rig: uses K, D, R (rectification) and P of
// each; the baseline comes from the right P (P[0][3] = -fx' * B).
StereoCalibration ReadRosStereoPair(const std::filesystem::path& left_yaml, const std::filesystem::path& right_yaml);

// One string selects the source (docs/stereo.md):
//   "LEFT.yaml,RIGHT.yaml"         ROS camera_info pair
//   a folder holding cam0/ and cam1/ sensor.yaml (EuRoC mav0), or a cam0/sensor.yaml path
//   anything else                   OpenCV stereo YAML (K1 D1 K2 D2 R T)
// Throws IoError (missing) or FormatError (unparseable) naming the file.
StereoCalibration LoadStereoCalibration(const std::string& spec);

// target.yaml, the calibration target of a recorded sequence (serdp_sim writes it beside a
// calibration-target data set): chessboard inner_corners_cols, inner_corners_rows,
// square_size (m), and reflector_board [x y z] (m, board frame; optional, default 0).
struct TargetDescription {
  int cols = 0, rows = 0;
  double square = 0;
  Eigen::Vector3d reflector = Eigen::Vector3d::Zero();
};
// Throws IoError (missing) or FormatError (unparseable, keys missing) naming the file.
TargetDescription ReadTargetDescription(const std::filesystem::path& path);

// OpenCV stereo YAML given as text (the .mov `serdp_calibration` tag); `what` names it in errors.
StereoCalibration ParseStereoCalibration(const std::string& yaml_text, const std::string& what);

}  // namespace serdp
