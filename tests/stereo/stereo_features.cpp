#include "stereo_features.h"

#include <Eigen/Cholesky>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>
#include <map>

namespace serdp::lsdslam::stereo {
namespace {

std::vector<float> Patch(const cv::Mat& img, const cv::Point2f& c, int r) {
  cv::Mat p;
  cv::getRectSubPix(img, cv::Size(2 * r + 1, 2 * r + 1), c, p, CV_32F);
  std::vector<float> v(p.begin<float>(), p.end<float>());
  double mean = 0;
  for (float x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double n2 = 0;
  for (float& x : v) {
    x -= static_cast<float>(mean);
    n2 += static_cast<double>(x) * x;
  }
  if (n2 <= 1e-9) return {};  // flat: no information
  const float inv = static_cast<float>(1.0 / std::sqrt(n2));
  for (float& x : v) x *= inv;
  return v;
}

double Ncc(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.empty() || a.size() != b.size()) return -1;
  double s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += static_cast<double>(a[k]) * b[k];
  return s;
}

std::vector<cv::Point2f> Corners(const cv::Mat& img, const StereoFeatureOptions& o) {
  const double scale = img.cols / 320.0;
  std::vector<cv::Point2f> c;
  cv::goodFeaturesToTrack(img, c, o.max_corners, o.corner_quality, o.min_distance_px * scale, cv::noArray(), 5);
  if (c.empty()) return c;
  const int w = std::max(1, static_cast<int>(std::lround(o.corner_window_px * scale)));
  cv::cornerSubPix(img, c, cv::Size(w, w), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
  return c;
}

// Unique assignment by score: each candidate pair (i, j, score), best first, both sides once.
struct Cand {
  int i, j;
  double score;
};
std::vector<std::pair<int, int>> Assign(std::vector<Cand> c) {
  std::sort(c.begin(), c.end(), [](const Cand& x, const Cand& y) { return x.score > y.score; });
  std::map<int, bool> used_i, used_j;
  std::vector<std::pair<int, int>> out;
  for (const Cand& k : c) {
    if (used_i[k.i] || used_j[k.j]) continue;
    used_i[k.i] = used_j[k.j] = true;
    out.push_back({k.i, k.j});
  }
  return out;
}

// Best candidate per i that passes min_ncc and beats the second best by the margin.
void KeepDistinct(const std::vector<Cand>& all, int n_i, const StereoFeatureOptions& o, std::vector<Cand>* out) {
  std::vector<Cand> best(static_cast<size_t>(n_i), Cand{-1, -1, -2}), second = best;
  for (const Cand& c : all) {
    Cand& b = best[static_cast<size_t>(c.i)];
    if (c.score > b.score) {
      second[static_cast<size_t>(c.i)] = b;
      b = c;
    } else if (c.score > second[static_cast<size_t>(c.i)].score) {
      second[static_cast<size_t>(c.i)] = c;
    }
  }
  for (int i = 0; i < n_i; ++i) {
    const Cand& b = best[static_cast<size_t>(i)];
    if (b.j >= 0 && b.score >= o.min_ncc && b.score - second[static_cast<size_t>(i)].score >= o.min_ncc_margin)
      out->push_back(b);
  }
}

// Sub-pixel x in `right` on row y where the left patch at (x, y) matches best, searched within
// +-sr px of xr_guess; the NCC score in *score.
double RowMatch(const cv::Mat& left, const cv::Mat& right, const cv::Point2f& l, double xr_guess, int hr, int sr,
                double* score) {
  cv::Mat tpl, strip, res;
  cv::getRectSubPix(left, cv::Size(2 * hr + 1, 2 * hr + 1), l, tpl, CV_32F);
  const double x0 = std::round(xr_guess);
  cv::getRectSubPix(right, cv::Size(2 * (hr + sr) + 1, 2 * hr + 1), cv::Point2f(static_cast<float>(x0), l.y), strip,
                    CV_32F);
  cv::matchTemplate(strip, tpl, res, cv::TM_CCOEFF_NORMED);
  cv::Point mx;
  double best = 0;
  cv::minMaxLoc(res, nullptr, &best, nullptr, &mx);
  double off = mx.x - sr;
  if (mx.x > 0 && mx.x < res.cols - 1) {
    const float c0 = res.at<float>(0, mx.x - 1), c1 = res.at<float>(0, mx.x), c2 = res.at<float>(0, mx.x + 1);
    const float den = c0 - 2 * c1 + c2;
    if (den < 0) off += 0.5 * (c0 - c2) / den;
  }
  *score = best;
  return x0 + off;
}

Eigen::Vector3d Project(const Eigen::Vector3d& q, const StereoGeometry& g) {
  const double iz = 1.0 / q.z();
  return {g.f * q.x() * iz + g.cx, g.f * q.y() * iz + g.cy, g.f * (q.x() - g.baseline) * iz + g.cx};
}

struct Match {
  int a, b;
};

// Residuals of both directions (a's points into b, b's into a): 6 per match.
Eigen::VectorXd Residuals(const SE3& b_from_a, const StereoFeatures& a, const StereoFeatures& b,
                          const std::vector<Match>& m, const StereoGeometry& g) {
  Eigen::VectorXd r(static_cast<Eigen::Index>(6 * m.size()));
  const SE3 a_from_b = b_from_a.Inverse();
  for (size_t k = 0; k < m.size(); ++k) {
    const Eigen::Vector3d qb = b_from_a * a.p[static_cast<size_t>(m[k].a)];
    const Eigen::Vector3d qa = a_from_b * b.p[static_cast<size_t>(m[k].b)];
    const Eigen::Index o = static_cast<Eigen::Index>(6 * k);
    r.segment<3>(o) = qb.z() > 1e-6 ? Eigen::Vector3d(Project(qb, g) - b.xyr[static_cast<size_t>(m[k].b)])
                                    : Eigen::Vector3d::Constant(1e3);
    r.segment<3>(o + 3) = qa.z() > 1e-6 ? Eigen::Vector3d(Project(qa, g) - a.xyr[static_cast<size_t>(m[k].a)])
                                        : Eigen::Vector3d::Constant(1e3);
  }
  return r;
}

// Gauss-Newton on T = Exp(d) T0 (numeric Jacobian); returns J^T J at the solution.
Matrix6d Refine(SE3* T, const StereoFeatures& a, const StereoFeatures& b, const std::vector<Match>& m,
                const StereoGeometry& g) {
  Matrix6d H = Matrix6d::Zero();
  for (int it = 0; it < 10; ++it) {
    const Eigen::VectorXd r0 = Residuals(*T, a, b, m, g);
    Eigen::MatrixXd J(r0.size(), 6);
    const double eps = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vector6d d = Vector6d::Zero();
      d(k) = eps;
      J.col(k) = (Residuals(SE3::Exp(d) * *T, a, b, m, g) - Residuals(SE3::Exp(-d) * *T, a, b, m, g)) / (2 * eps);
    }
    H = J.transpose() * J;
    const Vector6d step = -H.ldlt().solve(J.transpose() * r0);
    *T = SE3::Exp(step) * *T;
    if (step.norm() < 1e-9) break;
  }
  return H;
}

}  // namespace

StereoFeatures ExtractStereoFeatures(const cv::Mat& left_in, const cv::Mat& right_in, const StereoGeometry& g,
                                     const StereoFeatureOptions& o) {
  cv::Mat left, right;
  left_in.convertTo(left, CV_32F);
  right_in.convertTo(right, CV_32F);
  const std::vector<cv::Point2f> cl = Corners(left, o), cr = Corners(right, o);
  std::vector<std::vector<float>> pl(cl.size()), pr(cr.size());
  for (size_t i = 0; i < cl.size(); ++i) pl[i] = Patch(left, cl[i], o.patch_radius);
  for (size_t j = 0; j < cr.size(); ++j) pr[j] = Patch(right, cr[j], o.patch_radius);
  std::vector<Cand> all;
  for (size_t i = 0; i < cl.size(); ++i)
    for (size_t j = 0; j < cr.size(); ++j) {
      const double d = cl[i].x - cr[j].x;
      if (std::abs(cl[i].y - cr[j].y) > o.stereo_max_dy_px || d < 0.5 || d > g.max_disparity) continue;
      all.push_back({static_cast<int>(i), static_cast<int>(j), Ncc(pl[i], pr[j])});
    }
  std::vector<Cand> kept;
  KeepDistinct(all, static_cast<int>(cl.size()), o, &kept);
  StereoFeatures out;
  out.left = left;
  out.right = right;
  for (const auto& [i, j] : Assign(kept)) {
    const cv::Point2f& l = cl[static_cast<size_t>(i)];
    const cv::Point2f& r = cr[static_cast<size_t>(j)];
    double xr = r.x, y = 0.5 * (l.y + r.y);
    if (o.row_subpixel) {
      double sc = 0;
      xr = RowMatch(left, right, l, r.x, o.patch_radius, 3, &sc);
      y = l.y;
    }
    const double z = g.f * g.baseline / (l.x - xr);
    out.xyr.push_back({l.x, y, xr});
    out.p.push_back({(l.x - g.cx) * z / g.f, (y - g.cy) * z / g.f, z});
    out.patch.push_back(pl[static_cast<size_t>(i)]);
  }
  return out;
}

FeatureRelativePose EstimateRelativePose(const StereoFeatures& a, const StereoFeatures& b, const StereoGeometry& g,
                                         const SE3& prior, const StereoFeatureOptions& o) {
  FeatureRelativePose res;
  const double radius = o.search_radius_px * (2 * g.cx + 1) / 320.0;
  std::vector<Cand> all;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector3d q = prior * a.p[i];
    if (q.z() <= 1e-6) continue;
    const Eigen::Vector3d u = Project(q, g);
    for (size_t j = 0; j < b.size(); ++j) {
      const Eigen::Vector3d d = b.xyr[j] - u;
      if (std::abs(d.x()) > radius || std::abs(d.y()) > radius || std::abs(d.z()) > radius) continue;
      all.push_back({static_cast<int>(i), static_cast<int>(j), Ncc(a.patch[i], b.patch[j])});
    }
  }
  std::vector<Cand> kept;
  KeepDistinct(all, static_cast<int>(a.size()), o, &kept);
  std::vector<Match> m;
  for (const auto& [i, j] : Assign(kept)) m.push_back({i, j});
  StereoFeatures tracked;  // a's points tracked into b (temporal_klt)
  if (o.temporal_klt && !a.left.empty() && !b.left.empty()) {
    m.clear();
    std::vector<cv::Point2f> pa, pb, back;
    std::vector<double> xr_guess;
    std::vector<int> idx;
    for (size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d q = prior * a.p[i];
      if (q.z() <= 1e-6) continue;
      const Eigen::Vector3d u = Project(q, g);
      pa.emplace_back(static_cast<float>(a.xyr[i].x()), static_cast<float>(a.xyr[i].y()));
      pb.emplace_back(static_cast<float>(u.x()), static_cast<float>(u.y()));
      xr_guess.push_back(u.z());
      idx.push_back(static_cast<int>(i));
    }
    if (!pa.empty()) {
      cv::Mat a8, b8;
      a.left.convertTo(a8, CV_8U);
      b.left.convertTo(b8, CV_8U);
      std::vector<uchar> st, st2;
      std::vector<float> err;
      const int win = 2 * o.patch_radius + 3;
      const cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
      cv::calcOpticalFlowPyrLK(a8, b8, pa, pb, st, err, cv::Size(win, win), 1, tc, cv::OPTFLOW_USE_INITIAL_FLOW);
      back = pa;
      cv::calcOpticalFlowPyrLK(b8, a8, pb, back, st2, err, cv::Size(win, win), 1, tc, cv::OPTFLOW_USE_INITIAL_FLOW);
      for (size_t k = 0; k < pa.size(); ++k) {
        if (!st[k] || !st2[k] || cv::norm(back[k] - pa[k]) > 0.5) continue;
        double sc = 0;
        const double xr =
            RowMatch(b.left, b.right, pb[k], xr_guess[k], o.patch_radius, static_cast<int>(std::ceil(radius)), &sc);
        const double disp = pb[k].x - xr;
        if (sc < o.min_ncc || disp < 0.5) continue;
        const double z = g.f * g.baseline / disp;
        m.push_back({idx[k], static_cast<int>(tracked.size())});
        tracked.xyr.push_back({pb[k].x, pb[k].y, xr});
        tracked.p.push_back({(pb[k].x - g.cx) * z / g.f, (pb[k].y - g.cy) * z / g.f, z});
      }
    }
  }
  const StereoFeatures& bf = tracked.p.empty() ? b : tracked;
  res.matches = static_cast<int>(m.size());
  if (res.matches < o.min_inliers) return res;
  // RANSAC on a's points against b's left pixels, seeded by the prior.
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (const Match& k : m) {
    const Eigen::Vector3d& p = a.p[static_cast<size_t>(k.a)];
    const Eigen::Vector3d& x = bf.xyr[static_cast<size_t>(k.b)];
    obj.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    img.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()));
  }
  const cv::Matx33d K(g.f, 0, g.cx, 0, g.f, g.cy, 0, 0, 1);
  cv::Mat R0(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  const Eigen::Matrix3d pr = prior.rotationMatrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R0.at<double>(r, c) = pr(r, c);
  cv::Rodrigues(R0, rvec);
  for (int r = 0; r < 3; ++r) tvec.at<double>(r) = prior.translation()(r);
  std::vector<int> inl;
  if (!cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, true, 200, static_cast<float>(2 * o.inlier_px), 0.999,
                          inl, cv::SOLVEPNP_ITERATIVE) ||
      static_cast<int>(inl.size()) < o.min_inliers)
    return res;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
  SE3 T(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  // Refine on the stereo residuals of both directions; inliers re-selected once at a wider
  // and then at the final threshold.
  std::vector<Match> in;
  for (int k : inl) in.push_back(m[static_cast<size_t>(k)]);
  Matrix6d H = Refine(&T, a, bf, in, g);
  for (double thr : {2 * o.inlier_px, o.inlier_px}) {
    const Eigen::VectorXd r = Residuals(T, a, bf, m, g);
    in.clear();
    for (size_t k = 0; k < m.size(); ++k)
      if (r.segment<6>(static_cast<Eigen::Index>(6 * k)).cwiseAbs().maxCoeff() < thr) in.push_back(m[k]);
    if (static_cast<int>(in.size()) < o.min_inliers) return res;
    H = Refine(&T, a, bf, in, g);
  }
  const Eigen::VectorXd r = Residuals(T, a, bf, in, g);
  const double dof = std::max(1.0, static_cast<double>(r.size()) - 6.0);
  const double sigma2 = std::max(r.squaredNorm() / dof, 0.05 * 0.05);
  res.ok = true;
  res.b_from_a = T;
  res.inliers = static_cast<int>(in.size());
  res.rms_px = std::sqrt(r.squaredNorm() / static_cast<double>(r.size()));
  // Each point's two directions are not independent measurements: half the information.
  res.information = 0.5 * H / sigma2;
  return res;
}

}  // namespace serdp::lsdslam::stereo
