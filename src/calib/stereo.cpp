#include "calib/stereo.h"

#include <glob.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/stats.h"
#include "core/yaml.h"

namespace serdp::calib {

void StereoCalibOptions::Validate() const {
  board.Validate();
  detect.Validate();
  SERDP_CHECK_ARG(outlier_factor > 1, "outlier_factor must be > 1, got ", outlier_factor);
  SERDP_CHECK_ARG(outlier_min_px >= 0, "outlier_min_px must be >= 0, got ", outlier_min_px);
  SERDP_CHECK_ARG(min_views >= 3, "min_views must be >= 3, got ", min_views);
}

void StereoCalibOptions::Describe(YamlWriter& y) const {
  y.Begin("board").Field("cols", board.cols).Field("rows", board.rows).Field("square", board.square).End();
  y.Section("detect", detect);
  y.Field("outlier_factor", outlier_factor);
  y.Field("outlier_min_px", outlier_min_px);
  y.Field("drop_outliers", drop_outliers);
  y.Field("refine_intrinsics_in_stereo", refine_intrinsics_in_stereo);
  y.Field("min_views", min_views);
}

std::vector<std::filesystem::path> ExpandGlob(const std::string& pattern) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::filesystem::path> out;
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  globfree(&g);
  if (out.empty()) throw IoError("no file matches '" + pattern + "'");
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

cv::Mat ReadGray(const std::filesystem::path& p) {
  cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw IoError("cannot read image " + p.string());
  return img;
}

CameraIntrinsics ToIntrinsics(const cv::Mat& k, const cv::Mat& d, cv::Size size) {
  CameraIntrinsics c;
  c.width = size.width;
  c.height = size.height;
  c.fx = k.at<double>(0, 0);
  c.fy = k.at<double>(1, 1);
  c.cx = k.at<double>(0, 2);
  c.cy = k.at<double>(1, 2);
  for (int i = 0; i < 5 && i < static_cast<int>(d.total()); ++i) c.dist[static_cast<size_t>(i)] = d.at<double>(i);
  return c;
}

// A view is as bad as its worst error: either camera alone, or the pair (a mismatched or
// unsynchronised pair only shows in the stereo error).
double ViewError(const ViewReport& v) { return std::max({v.left_rms_px, v.right_rms_px, v.stereo_rms_px}); }

struct Detected {
  std::vector<std::vector<cv::Point2f>> left, right;
  std::vector<size_t> view;  // index into the report list
};

void Solve(const Detected& det, const std::vector<cv::Point3f>& obj_pts, cv::Size size,
           const StereoCalibOptions& options, StereoCalibResult* res) {
  const std::vector<std::vector<cv::Point3f>> obj(det.left.size(), obj_pts);
  const auto crit = cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9);
  cv::Mat k1, d1, k2, d2, per1, per2, std_i, std_e;
  std::vector<cv::Mat> rv, tv;
  res->left_rms_px = cv::calibrateCamera(obj, det.left, size, k1, d1, rv, tv, std_i, std_e, per1, 0, crit);
  res->right_rms_px = cv::calibrateCamera(obj, det.right, size, k2, d2, rv, tv, std_i, std_e, per2, 0, crit);
  cv::Mat r, t, e, f, per_s;
  const int flags = options.refine_intrinsics_in_stereo ? cv::CALIB_USE_INTRINSIC_GUESS : cv::CALIB_FIX_INTRINSIC;
  res->stereo_rms_px =
      cv::stereoCalibrate(obj, det.left, det.right, k1, d1, k2, d2, size, r, t, e, f, per_s, flags, crit);
  res->calib.left = ToIntrinsics(k1, d1, size);
  res->calib.right = ToIntrinsics(k2, d2, size);
  cv::cv2eigen(r, res->calib.R);
  cv::cv2eigen(t.reshape(1, 3), res->calib.T);
  res->used_views = static_cast<int>(det.left.size());
  for (auto& v : res->views) v.used = false;
  for (size_t i = 0; i < det.view.size(); ++i) {
    ViewReport& v = res->views[det.view[i]];
    v.used = true;
    v.left_rms_px = per1.at<double>(static_cast<int>(i));
    v.right_rms_px = per2.at<double>(static_cast<int>(i));
    v.stereo_rms_px = 0.5 * (per_s.at<double>(static_cast<int>(i), 0) + per_s.at<double>(static_cast<int>(i), 1));
  }
}

}  // namespace

StereoCalibResult CalibrateStereo(const std::vector<std::filesystem::path>& left,
                                  const std::vector<std::filesystem::path>& right, const StereoCalibOptions& options) {
  options.Validate();
  SERDP_CHECK_ARG(left.size() == right.size(), "stereo calibration needs as many left as right images, got ",
                  left.size(), " left and ", right.size(), " right");
  StereoCalibResult res;
  Detected det;
  cv::Size size;
  for (size_t i = 0; i < left.size(); ++i) {
    ViewReport v;
    v.left_path = left[i].string();
    v.right_path = right[i].string();
    const cv::Mat l = ReadGray(left[i]), r = ReadGray(right[i]);
    if (size.area() == 0) size = l.size();
    if (l.size() != size || r.size() != size)
      throw FormatError("image size differs from the first image (" + std::to_string(size.width) + "x" +
                        std::to_string(size.height) + "): " + left[i].string() + " / " + right[i].string());
    std::vector<cv::Point2f> cl, cr;
    v.detected = DetectChessboard(l, options.board, &cl, options.detect) &&
                 DetectChessboard(r, options.board, &cr, options.detect);
    if (v.detected) {
      det.left.push_back(cl);
      det.right.push_back(cr);
      det.view.push_back(res.views.size());
    } else {
      spdlog::warn("chessboard not found in both images of pair {} ({}, {})", i, v.left_path, v.right_path);
    }
    res.views.push_back(v);
  }
  SERDP_CHECK_ARG(static_cast<int>(det.left.size()) >= options.min_views, "stereo calibration needs the ",
                  options.board.cols, "x", options.board.rows, " board in both images of at least ", options.min_views,
                  " pairs; found it in ", det.left.size(), " of ", left.size());
  const auto obj = BoardObjectPoints(options.board);
  Solve(det, obj, size, options, &res);

  std::vector<double> errs;
  for (const auto& v : res.views)
    if (v.used) errs.push_back(ViewError(v));
  const double thresh = std::max(options.outlier_min_px, options.outlier_factor * (errs.empty() ? 0 : Median(errs)));
  Detected kept;
  for (size_t i = 0; i < det.view.size(); ++i) {
    ViewReport& v = res.views[det.view[i]];
    v.outlier = ViewError(v) > thresh;
    if (v.outlier) {
      spdlog::warn("outlier view {}: left {:.3f} right {:.3f} stereo {:.3f} px (threshold {:.3f} px)", v.left_path,
                   v.left_rms_px, v.right_rms_px, v.stereo_rms_px, thresh);
    } else {
      kept.left.push_back(det.left[i]);
      kept.right.push_back(det.right[i]);
      kept.view.push_back(det.view[i]);
    }
  }
  if (options.drop_outliers && kept.left.size() < det.left.size() &&
      static_cast<int>(kept.left.size()) >= options.min_views) {
    std::vector<bool> was_outlier;
    for (const auto& v : res.views) was_outlier.push_back(v.outlier);
    Solve(kept, obj, size, options, &res);
    for (size_t i = 0; i < res.views.size(); ++i) res.views[i].outlier = was_outlier[i];
  }
  spdlog::info("stereo calibration: {} views, RMS left {:.3f} right {:.3f} stereo {:.3f} px, baseline {:.4f} m",
               res.used_views, res.left_rms_px, res.right_rms_px, res.stereo_rms_px, res.calib.Baseline());
  return res;
}

void WriteRosStereoCameraInfo(const std::filesystem::path& dir, const StereoCalibration& c) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw CantCreateError("cannot create directory " + dir.string() + ": " + ec.message());
  cv::Mat k1, k2, d1(1, 5, CV_64F), d2(1, 5, CV_64F), r, t;
  cv::eigen2cv(c.left.K(), k1);
  cv::eigen2cv(c.right.K(), k2);
  for (int i = 0; i < 5; ++i) {
    d1.at<double>(i) = c.left.dist[static_cast<size_t>(i)];
    d2.at<double>(i) = c.right.dist[static_cast<size_t>(i)];
  }
  cv::eigen2cv(c.R, r);
  cv::eigen2cv(c.T, t);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(k1, d1, k2, d2, cv::Size(c.left.width, c.left.height), r, t, r1, r2, p1, p2, q,
                    cv::CALIB_ZERO_DISPARITY, 0);
  Eigen::Matrix3d er1, er2;
  Eigen::Matrix<double, 3, 4> ep1, ep2;
  cv::cv2eigen(r1, er1);
  cv::cv2eigen(r2, er2);
  cv::cv2eigen(p1, ep1);
  cv::cv2eigen(p2, ep2);
  WriteRosCameraInfo(dir / "left.yaml", c.left, "left", er1, &ep1);
  WriteRosCameraInfo(dir / "right.yaml", c.right, "right", er2, &ep2);
}

}  // namespace serdp::calib
