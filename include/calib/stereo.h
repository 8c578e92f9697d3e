#pragma once
// Stereo calibration from chessboard image pairs (Zhang's method through OpenCV):
// per-camera pinhole + radial-tangential intrinsics, then the stereo extrinsics, with
// per-view reprojection errors and outlier views reported.
#include <filesystem>
#include <string>
#include <vector>

#include "calib/board.h"
#include "core/camera.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::calib {

struct StereoCalibOptions {
  ChessboardSpec board;
  DetectOptions detect;
  // A view is reported as an outlier when its worst RMS error (left, right or stereo)
  // exceeds both outlier_factor * median view error and outlier_min_px.
  double outlier_factor = 3.0;
  double outlier_min_px = 0.5;
  // Recalibrate once without the outlier views (default: only report them).
  bool drop_outliers = false;
  // Refine the intrinsics in the joint stereo solve (default: keep the per-camera ones).
  bool refine_intrinsics_in_stereo = false;
  // Minimum number of pairs in which both boards are found.
  int min_views = 3;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ViewReport {
  std::string left_path, right_path;
  bool detected = false;  // board found in both images
  bool used = false;      // part of the final solve
  bool outlier = false;
  double left_rms_px = 0;  // per-camera calibration error of this view
  double right_rms_px = 0;
  double stereo_rms_px = 0;  // joint stereo solve (mean of both images)
};

struct StereoCalibResult {
  StereoCalibration calib;
  double left_rms_px = 0;  // calibrateCamera RMS over the used views
  double right_rms_px = 0;
  double stereo_rms_px = 0;  // stereoCalibrate RMS
  int used_views = 0;
  std::vector<ViewReport> views;
};

// Sorted file list matching a shell glob ("DIR/left*.jpg"). Throws IoError when nothing matches.
std::vector<std::filesystem::path> ExpandGlob(const std::string& pattern);

// Calibrates from left/right image files paired by position in the lists. Throws
// InvalidArgument (list sizes differ, too few detected pairs), IoError (unreadable image),
// FormatError (images of different sizes).
StereoCalibResult CalibrateStereo(const std::vector<std::filesystem::path>& left,
                                  const std::vector<std::filesystem::path>& right, const StereoCalibOptions& options);

// Writes one ROS camera_info YAML per camera (left.yaml, right.yaml) into dir, with the
// rectification R and projection P of cv::stereoRectify.
void WriteRosStereoCameraInfo(const std::filesystem::path& dir, const StereoCalibration& calib);

}  // namespace serdp::calib
