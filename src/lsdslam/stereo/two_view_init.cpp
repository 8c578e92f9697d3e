#include "lsdslam/stereo/two_view_init.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/camera.h"
#include "core/error.h"
#include "core/stats.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/rectifier.h"
#include "lsdslam/stereo/sgm.h"

namespace serdp::lsdslam::stereo {
namespace {

CameraIntrinsics Intrinsics(const PinholeCamera& c) {
  CameraIntrinsics i;
  i.width = c.width;
  i.height = c.height;
  i.fx = c.fx;
  i.fy = c.fy;
  i.cx = c.cx;
  i.cy = c.cy;
  return i;
}

ImageF ToImageF(const cv::Mat& m) {
  ImageF out(m.cols, m.rows, 0.f);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const float v = m.at<float>(y, x);
      out(x, y) = std::isfinite(v) ? v : 0.f;
    }
  return out;
}

}  // namespace

void TwoViewInitOptions::Validate() const {
  SERDP_CHECK_ARG(max_corners >= 8, "TwoViewInitOptions.max_corners must be >= 8");
  SERDP_CHECK_ARG(min_parallax_deg > 0 && min_parallax_deg < 90, "TwoViewInitOptions.min_parallax_deg in (0, 90)");
  SERDP_CHECK_ARG(min_inlier_share >= 0 && min_inlier_share <= 1, "TwoViewInitOptions.min_inlier_share in [0, 1]");
  SERDP_CHECK_ARG(min_inliers >= 8, "TwoViewInitOptions.min_inliers must be >= 8");
  SERDP_CHECK_ARG(ransac_px > 0 && std::isfinite(ransac_px), "TwoViewInitOptions.ransac_px must be > 0");
  SERDP_CHECK_ARG(sigma_d_px > 0 && std::isfinite(sigma_d_px), "TwoViewInitOptions.sigma_d_px must be > 0");
  SERDP_CHECK_ARG(min_density >= 0 && min_density <= 1, "TwoViewInitOptions.min_density in [0, 1]");
}

DepthMeasurementImage WarpInverseDepth(const PinholeCamera& source, const ImageF& idepth, const ImageF& var,
                                       const PinholeCamera& target, const Sim3& target_from_source, bool normalize) {
  DepthMeasurementImage m;
  m.idepth = ImageF(target.width, target.height, 0.f);
  m.var = ImageF(target.width, target.height, 0.f);
  const double s = target_from_source.scale();
  for (int y = 0; y < source.height; ++y)
    for (int x = 0; x < source.width; ++x) {
      const float d = idepth(x, y), v = var(x, y);
      if (!(v > 0) || !(d > 0) || !std::isfinite(d) || !std::isfinite(v)) continue;
      const Eigen::Vector3d p = target_from_source * (source.Ray(x, y) / d);
      if (!(p.z() > 1e-9)) continue;
      const Eigen::Vector2d uv = target.Project(p);
      const long u = std::lround(uv.x()), w = std::lround(uv.y());
      if (u < 0 || w < 0 || u >= target.width || w >= target.height) continue;
      const int ui = static_cast<int>(u), wi = static_cast<int>(w);
      const double d_new = 1.0 / p.z(), ratio = d_new / (d / s);
      if (m.var(ui, wi) > 0 && m.idepth(ui, wi) >= d_new) continue;  // a nearer point is there already
      m.idepth(ui, wi) = static_cast<float>(d_new);
      m.var(ui, wi) = static_cast<float>(v / (s * s) * ratio * ratio * ratio * ratio);
    }
  if (!normalize) return m;
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < m.var.data.size(); ++i)
    if (m.var.data[i] > 0) {
      sum += m.idepth.data[i];
      ++n;
    }
  const float f = n ? static_cast<float>(n / sum) : 1.f;
  for (size_t i = 0; i < m.var.data.size(); ++i) {
    m.idepth.data[i] *= f;
    m.var.data[i] *= f * f;
  }
  return m;
}

struct TwoViewInitializer::Impl {
  PinholeCamera cam;
  TwoViewInitOptions opt;
  cv::Mat K, first, prev;
  std::vector<cv::Point2f> p0, cur;  // corners in the first frame and where they are now
  int frames = 0, second = -1;
  bool ok = false;
  SE3 second_from_first;
  DepthMeasurementImage depth;
  char why[256] = "no frame";

  void Track(const cv::Mat& img) {
    if (cur.empty()) return;
    std::vector<cv::Point2f> next, back;
    std::vector<unsigned char> st, st_back;
    std::vector<float> err;
    const cv::Size win(21, 21);
    cv::calcOpticalFlowPyrLK(prev, img, cur, next, st, err, win, 3);
    cv::calcOpticalFlowPyrLK(img, prev, next, back, st_back, err, win, 3);
    const float max_fb = 0.5f * static_cast<float>(cam.width) / 320.f;
    size_t k = 0;
    for (size_t i = 0; i < cur.size(); ++i) {
      const cv::Point2f d = back[i] - cur[i];
      const bool in = next[i].x >= 0 && next[i].y >= 0 && next[i].x < static_cast<float>(cam.width - 1) &&
                      next[i].y < static_cast<float>(cam.height - 1);
      if (!st[i] || !st_back[i] || !in || d.dot(d) > max_fb * max_fb) continue;
      p0[k] = p0[i];
      cur[k] = next[i];
      ++k;
    }
    p0.resize(k);
    cur.resize(k);
  }

  // Essential matrix, pose, parallax; on success the dense depth of the first frame.
  bool TryPair(const cv::Mat& img) {
    if (static_cast<int>(cur.size()) < opt.min_inliers) {
      std::snprintf(why, sizeof why, "frame %d: %zu corners left", frames - 1, cur.size());
      return false;
    }
    cv::Mat mask, R, t, X;
    const double thr = opt.ransac_px * cam.width / 320.0;
    const cv::Mat E = cv::findEssentialMat(p0, cur, K, cv::RANSAC, 0.999, thr, mask);
    if (E.rows != 3 || E.cols != 3) return false;
    const int n = cv::recoverPose(E, p0, cur, K, R, t, 1e3, mask, X);
    Eigen::Matrix3d Re;
    Eigen::Vector3d te;
    for (int r = 0; r < 3; ++r) {
      te(r) = t.at<double>(r);
      for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
    }
    const Eigen::Vector3d c1 = -Re.transpose() * te;  // second camera centre in the first frame
    std::vector<double> angle;
    std::vector<Eigen::Vector3d> inl;  // triangulated inliers, first-camera coordinates
    std::vector<cv::Point2f> pts;      // and their pixels in the first frame
    for (int i = 0; i < X.cols; ++i) {
      if (!mask.at<unsigned char>(i)) continue;
      const double w = X.at<double>(3, i);
      const Eigen::Vector3d p(X.at<double>(0, i) / w, X.at<double>(1, i) / w, X.at<double>(2, i) / w);
      const double a = std::acos(std::clamp(p.normalized().dot((p - c1).normalized()), -1.0, 1.0));
      angle.push_back(a * 180.0 / M_PI);
      inl.push_back(p);
      pts.push_back(p0[static_cast<size_t>(i)]);
    }
    const double parallax = Quantile(angle, 0.5), share = static_cast<double>(n) / static_cast<double>(cur.size());
    std::snprintf(why, sizeof why, "frame %d: %zu corners, %d inliers (%.2f), parallax %.2f deg", frames - 1,
                  cur.size(), n, share, parallax);
    if (n < opt.min_inliers || share < opt.min_inlier_share || !(parallax >= opt.min_parallax_deg)) return false;
    // Horizontal enough for a left-right rectification (the rectifier's assumption).
    if (std::abs(c1.x()) < std::abs(c1.y())) {
      spdlog::debug("two-view: {}: not horizontal", why);
      return false;
    }
    const bool first_left = c1.x() > 0;
    StereoCalibration calib;
    calib.left = calib.right = Intrinsics(cam);
    calib.R = first_left ? Re : Eigen::Matrix3d(Re.transpose());
    calib.T = first_left ? te : Eigen::Vector3d(-Re.transpose() * te);
    RectifierOptions ro;
    ro.alpha = opt.rectify_alpha;
    const StereoRectifier rect(calib, ro);
    const RectifiedGeometry& g = rect.Geometry();
    cv::Mat lr, rr;
    rect.Rectify(first_left ? first : img, first_left ? img : first, &lr, &rr);
    // Range from the triangulated corners (nearest 2 % at 0.7 of their depth), in rectified-left depth.
    const Sim3 rect_from_first =
        first_left ? Sim3(SE3(g.R_left, Eigen::Vector3d::Zero())) : Sim3(SE3(g.R_left * Re, g.R_left * te));
    std::vector<double> zr;
    for (const Eigen::Vector3d& p : inl) zr.push_back((rect_from_first * p).z());
    const double znear = Quantile(zr, 0.02);
    if (!(znear > 0)) return false;
    SgmOptions sgm;
    // At most half the width: a wide range on a large pair is matched at half resolution.
    sgm.max_disparity = std::clamp(static_cast<int>(std::ceil(g.f * g.baseline / (0.7 * znear))) + 4, 16,
                                   std::max(16, g.width / 2 - 12));
    sgm.sigma_d_px = static_cast<float>(opt.sigma_d_px);
    const DisparityMap dm = ComputeSgmDisparity(lr, rr, sgm);
    StereoDepthModel model;
    model.focal_px = g.f;
    model.baseline_m = g.baseline;
    model.sigma_d_px = opt.sigma_d_px;
    const InverseDepthMap inv = DisparityToInverseDepth(dm, model);
    const PinholeCamera rc{g.width, g.height, g.f, g.f, g.cx, g.cy};
    DepthMeasurementImage d =
        WarpInverseDepth(rc, ToImageF(inv.idepth), ToImageF(inv.variance), cam, rect_from_first.Inverse(), false);
    // Check against the triangulated corners (same unit baseline) before normalising.
    std::vector<double> ratio;
    int valid = 0;
    for (float v : d.var.data) valid += v > 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const int x = static_cast<int>(std::lround(pts[i].x)), y = static_cast<int>(std::lround(pts[i].y));
      if (x < 0 || y < 0 || x >= cam.width || y >= cam.height || !(d.var(x, y) > 0)) continue;
      ratio.push_back(std::abs(d.idepth(x, y) * inl[i].z() - 1.0));
    }
    const double density = static_cast<double>(valid) / static_cast<double>(cam.width * cam.height);
    const double agree = Quantile(ratio, 0.5);
    std::snprintf(why, sizeof why,
                  "frame %d: %zu corners, %d inliers (%.2f), parallax %.2f deg, dense depth on %.2f of the pixels, "
                  "median |dense / triangulated - 1| %.3f over %zu corners",
                  frames - 1, cur.size(), n, share, parallax, density, agree, ratio.size());
    if (density < opt.min_density || !(agree < 0.05)) {
      spdlog::debug("two-view: rejected {}", why);
      return false;
    }
    depth = WarpInverseDepth(cam, d.idepth, d.var, cam, Sim3(), true);
    second_from_first = SE3(Re, te);
    second = frames - 1;
    return true;
  }
};

TwoViewInitializer::TwoViewInitializer(const PinholeCamera& camera, const TwoViewInitOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Validate();
  camera.Validate(1);
  impl_->cam = camera;
  impl_->opt = options;
  impl_->K = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}

TwoViewInitializer::~TwoViewInitializer() = default;

bool TwoViewInitializer::Add(const cv::Mat& grey8) {
  Impl& s = *impl_;
  if (s.ok) return true;
  SERDP_CHECK_ARG(grey8.type() == CV_8UC1 && grey8.cols == s.cam.width && grey8.rows == s.cam.height,
                  "TwoViewInitializer: 8-bit grey image of the camera's size expected");
  ++s.frames;
  if (s.frames == 1) {
    s.first = grey8.clone();
    cv::goodFeaturesToTrack(grey8, s.p0, s.opt.max_corners, 0.01, std::max(3.0, s.cam.width / 64.0));
    s.cur = s.p0;
  } else {
    s.Track(grey8);
    try {
      s.ok = s.TryPair(grey8);
    } catch (const InvalidArgument& e) {  // a degenerate pair (rectification, range): try the next frame
      std::snprintf(s.why, sizeof s.why, "frame %d: %s", s.frames - 1, e.what());
    }
  }
  s.prev = grey8.clone();
  return s.ok;
}

bool TwoViewInitializer::done() const { return impl_->ok; }
const DepthMeasurementImage& TwoViewInitializer::depth() const { return impl_->depth; }
SE3 TwoViewInitializer::second_from_first() const { return impl_->second_from_first; }
int TwoViewInitializer::second_index() const { return impl_->second; }
std::string TwoViewInitializer::Describe() const { return impl_->why; }

}  // namespace serdp::lsdslam::stereo
