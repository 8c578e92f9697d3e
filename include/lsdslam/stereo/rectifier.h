#pragma once
// Stereo rectification with maps computed once and reused for every frame.
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::lsdslam::stereo {

struct RectifierOptions {
  // cv::stereoRectify alpha: 0 keeps only valid pixels (no black borders), 1 keeps all.
  double alpha = 0.0;
  // Output size; 0 = the calibration's image size.
  int width = 0, height = 0;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// The rectified pinhole pair: both cameras share K = [f 0 cx; 0 f cy], the right one sits at
// x = +baseline in the rectified left frame. Principal points are equal (CALIB_ZERO_DISPARITY),
// so depth = f * baseline / disparity with no offset.
struct RectifiedGeometry {
  int width = 0, height = 0;
  double f = 0, cx = 0, cy = 0;
  double baseline = 0;                                    // metres
  Eigen::Matrix3d R_left = Eigen::Matrix3d::Identity();   // rect_left_from_cam_left
  Eigen::Matrix3d R_right = Eigen::Matrix3d::Identity();  // rect_right_from_cam_right
  double FocalBaseline() const { return f * baseline; }
};

class StereoRectifier {
 public:
  explicit StereoRectifier(const StereoCalibration& calib, const RectifierOptions& options = {});

  const RectifiedGeometry& Geometry() const { return geometry_; }
  // Remaps both images (any type cv::remap accepts) with bilinear interpolation; a null output
  // skips its side (the input may then be empty). Input sizes must match the calibration;
  // throws InvalidArgument otherwise.
  void Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rect, cv::Mat* right_rect) const;

 private:
  StereoCalibration calib_;
  RectifiedGeometry geometry_;
  cv::Mat map_lx_, map_ly_, map_rx_, map_ry_;  // fixed-point maps (CV_16SC2 + CV_16UC1)
};

}  // namespace serdp::lsdslam::stereo
