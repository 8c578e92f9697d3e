#include "lsdslam/stereo/rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::lsdslam::stereo {
namespace {

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

Eigen::Matrix3d ToEigen3(const cv::Mat& m) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = m.at<double>(r, c);
  return out;
}

cv::Mat Dist(const CameraIntrinsics& c) { return cv::Mat(1, 5, CV_64F, const_cast<double*>(c.dist.data())).clone(); }

}  // namespace

void RectifierOptions::Validate() const {
  SERDP_CHECK_ARG(alpha == -1 || (alpha >= 0 && alpha <= 1), "rectifier alpha must be -1 or in [0, 1], got ", alpha);
  SERDP_CHECK_ARG(width >= 0 && height >= 0 && (width == 0) == (height == 0),
                  "rectifier output size must be both 0 or both positive, got ", width, "x", height);
}

void RectifierOptions::Describe(YamlWriter& y) const {
  y.Field("alpha", alpha);
  y.Field("width", width);
}

StereoRectifier::StereoRectifier(const StereoCalibration& calib, const RectifierOptions& options) : calib_(calib) {
  options.Validate();
  calib.Validate();
  SERDP_CHECK_ARG(calib.left.width == calib.right.width && calib.left.height == calib.right.height,
                  "left and right image sizes differ: ", calib.left.width, "x", calib.left.height, " vs ",
                  calib.right.width, "x", calib.right.height);
  const cv::Size in(calib.left.width, calib.left.height);
  const cv::Size out = options.width > 0 ? cv::Size(options.width, options.height) : in;
  cv::Mat R1, R2, P1, P2, Q;
  const cv::Mat T = (cv::Mat_<double>(3, 1) << calib.T.x(), calib.T.y(), calib.T.z());
  cv::stereoRectify(ToCv(calib.left.K()), Dist(calib.left), ToCv(calib.right.K()), Dist(calib.right), in, ToCv(calib.R),
                    T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, options.alpha, out);
  cv::initUndistortRectifyMap(ToCv(calib.left.K()), Dist(calib.left), R1, P1, out, CV_16SC2, map_lx_, map_ly_);
  cv::initUndistortRectifyMap(ToCv(calib.right.K()), Dist(calib.right), R2, P2, out, CV_16SC2, map_rx_, map_ry_);
  geometry_.width = out.width;
  geometry_.height = out.height;
  geometry_.f = P1.at<double>(0, 0);
  geometry_.cx = P1.at<double>(0, 2);
  geometry_.cy = P1.at<double>(1, 2);
  // P2(0,3) = -f * B for a horizontal rig (right camera at +x).
  geometry_.baseline = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
  geometry_.R_left = ToEigen3(R1);
  geometry_.R_right = ToEigen3(R2);
  SERDP_CHECK_ARG(geometry_.baseline > 0, "rectified baseline is not positive (", geometry_.baseline,
                  " m): is the right camera really to the right, and the rig horizontal?");
  spdlog::debug("rectified {}x{}: f {:.3f} px, c ({:.2f}, {:.2f}), baseline {:.5f} m", out.width, out.height,
                geometry_.f, geometry_.cx, geometry_.cy, geometry_.baseline);
}

void StereoRectifier::Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rect,
                              cv::Mat* right_rect) const {
  const auto check = [&](const cv::Mat& m) {
    SERDP_CHECK_ARG(m.cols == calib_.left.width && m.rows == calib_.left.height, "image size ", m.cols, "x", m.rows,
                    " does not match the calibration ", calib_.left.width, "x", calib_.left.height);
  };
  if (left_rect) check(left);
  if (right_rect) check(right);
  if (left_rect) cv::remap(left, *left_rect, map_lx_, map_ly_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  if (right_rect) cv::remap(right, *right_rect, map_rx_, map_ry_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

}  // namespace serdp::lsdslam::stereo
