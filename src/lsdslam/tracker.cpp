#include "lsdslam/tracker.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

#include "affine_brightness.h"

namespace serdp::lsdslam {

namespace {
// A valid neighbour within `r` px that is nearer by the margin and 3 sigma: (x, y) is on the
// occluded side of a depth edge.
bool NextToNearer(const ImageF& id, const ImageF& var, int x, int y, int r, float margin, bool both_sides) {
  const float rho = id(x, y), v = var(x, y);
  const int x0 = std::max(0, x - r), x1 = std::min(id.width - 1, x + r);
  const int y0 = std::max(0, y - r), y1 = std::min(id.height - 1, y + r);
  for (int yy = y0; yy <= y1; ++yy)
    for (int xx = x0; xx <= x1; ++xx) {
      const float vn = var(xx, yy);
      if (vn <= 0) continue;
      const float d = id(xx, yy) - rho * (1.f + margin);
      if (d > 0 && d * d > 9.f * (vn + v)) return true;
      const float f = rho * (1.f - margin) - id(xx, yy);  // the neighbour is farther
      if (both_sides && f > 0 && f * f > 9.f * (vn + v)) return true;
    }
  return false;
}
}  // namespace

std::shared_ptr<const TrackingReference> MakeTrackingReference(const Frame& keyframe, const DepthLevels& depth,
                                                               float occluded_margin, const Frame* right,
                                                               float baseline, float pixel_noise2,
                                                               bool occluded_both_sides) {
  if (baseline <= 0) right = nullptr;
  auto ref = std::make_shared<TrackingReference>();
  ref->frame_id = keyframe.id();
  ref->mean_idepth = depth.mean_idepth;
  for (int l = 0; l < kPyramidLevels; ++l) {
    const PinholeCamera& cam = keyframe.camera(l);
    const ImageF &id = depth.idepth[l], &var = depth.var[l], &img = keyframe.tracking_image(l);
    auto& pts = ref->points[l];
    for (int y = 2; y < cam.height - 2; ++y)
      for (int x = 2; x < cam.width - 2; ++x) {
        const float v = var(x, y), rho = id(x, y);
        if (v <= 0 || rho <= 1e-4f) continue;  // points at/behind infinity carry no translation info
        if (occluded_margin > 0 && NextToNearer(id, var, x, y, l <= 1 ? 2 : 1, occluded_margin, occluded_both_sides))
          continue;
        const Eigen::Vector3d ray = cam.Ray(x, y);
        pts.push_back({(ray / rho).cast<float>(), rho, v, img(x, y), y * cam.width + x});
        if (right) {
          const float fb = static_cast<float>(cam.fx) * baseline, ur = static_cast<float>(x) - fb * rho;
          bool ok = ur >= 1.f && ur < static_cast<float>(cam.width) - 2.f;
          if (ok) {
            const float r = img(x, y) - right->tracking_image(l).Interp(ur, static_cast<float>(y));
            const float g = right->tracking_gx(l).Interp(ur, static_cast<float>(y)) * fb;
            ok = r * r <= 9.f * (pixel_noise2 + v * g * g);
          }
          pts.back().right_ok = ok;
        }
      }
  }
  return ref;
}

namespace {

struct Eval {
  double cost = 0;  // sum of Huber costs
  int n = 0;        // residuals used
  int inside = 0, good = 0, bad = 0;
  double usage = 0;
  double abs_norm_res = 0;
  Matrix7d H = Matrix7d::Zero();
  Vector7d b = Vector7d::Zero();
  // Affine fit sums (target ~ a * ref + b).
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
};

constexpr float kDepthEdgeFac = 4.f;    // corners farther apart than 2 sigma: an edge
constexpr double kDepthOutlier = 10.0;  // |normalised depth residual| beyond 10 Huber widths: outlier

inline double HuberWeight(double rn, double k) { return std::abs(rn) <= k ? 1.0 : k / std::abs(rn); }
inline double HuberCost(double rn, double k) {
  const double a = std::abs(rn);
  return a <= k ? 0.5 * a * a : k * (a - 0.5 * k);
}

// Evaluates all residuals at T (target_from_ref) on one level; accumulates normal equations.
void Evaluate(const TrackingReference& ref, const Frame& target, const DepthLevels* tdepth, int level, const Sim3& T,
              float aff_a, float aff_b, const Options& opt, bool sim3, std::vector<uint8_t>* bad_flags, Eval* e) {
  const PinholeCamera& cam = target.camera(level);
  const ImageF &img = target.tracking_image(level), &gx = target.tracking_gx(level), &gy = target.tracking_gy(level);
  const Eigen::Matrix3f sR = (T.scale() * T.rotationMatrix()).cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  const double k_photo = sim3 ? opt.huber_d : 0.5 * opt.huber_d;
  const double k_depth = opt.huber_d;
  const float w_max = static_cast<float>(cam.width) - 2.f, h_max = static_cast<float>(cam.height) - 2.f;
  for (const auto& pt : ref.points[level]) {
    const Eigen::Vector3f q = sR * pt.p + t;
    if (q.z() <= 1e-6f) continue;
    const float iz = 1.f / q.z();
    const float u = fx * q.x() * iz + cx, v = fy * q.y() * iz + cy;
    if (!(u > 1.f && v > 1.f && u < w_max && v < h_max)) continue;
    ++e->inside;
    e->usage += std::min(1.f, pt.p.z() * iz);
    const float I = img.Interp(u, v);
    const float g_x = gx.Interp(u, v), g_y = gy.Interp(u, v);
    const float ref_i = aff_a * pt.intensity + aff_b;
    const float r = ref_i - I;
    // Good/bad classification (also used by the mapping to skip badly tracked pixels).
    const bool good = r * r < opt.max_diff_constant + opt.max_diff_grad_mult * (g_x * g_x + g_y * g_y);
    good ? ++e->good : ++e->bad;
    if (bad_flags) (*bad_flags)[pt.pixel] = good ? 0 : 1;
    e->sw += 1;
    e->sx += pt.intensity;
    e->sy += I;
    e->sxx += double(pt.intensity) * pt.intensity;
    e->sxy += double(pt.intensity) * I;
    e->syy += double(I) * I;
    // d pi / d q (2x3), then J = -g^T dpi/dq [I, -[q]x, q].
    const float du_dx = fx * iz, du_dz = -fx * q.x() * iz * iz;
    const float dv_dy = fy * iz, dv_dz = -fy * q.y() * iz * iz;
    const Eigen::Vector3f gq(g_x * du_dx, g_y * dv_dy, g_x * du_dz + g_y * dv_dz);  // g^T dpi/dq
    // Inverse-depth sensitivity: dq/drho = -(q - t) / rho.
    const Eigen::Vector3f dq_drho = -(q - t) / pt.idepth;
    const float dr_drho = -gq.dot(dq_drho);
    const double var_r = opt.camera_pixel_noise2 + pt.var * dr_drho * dr_drho;
    const double rn = r / std::sqrt(var_r);
    const double w = HuberWeight(rn, k_photo) / var_r;
    e->cost += HuberCost(rn, k_photo);
    e->abs_norm_res += std::abs(rn);
    ++e->n;
    Vector7d J;
    J.head<3>() = -gq.cast<double>();
    J.segment<3>(3) = -(q.cross(gq)).cast<double>();  // -(gq^T (-[q]x)) = -(q x gq)
    J(6) = -gq.dot(q);
    e->H.selfadjointView<Eigen::Upper>().rankUpdate(J, w);
    e->b += w * r * J;

    if (sim3 && tdepth) {
      const ImageF &td = tdepth->idepth[level], &tv = tdepth->var[level];
      const int ix = static_cast<int>(u), iy = static_cast<int>(v);
      const float v00 = tv(ix, iy), v10 = tv(ix + 1, iy), v01 = tv(ix, iy + 1), v11 = tv(ix + 1, iy + 1);
      const float d00 = td(ix, iy), d10 = td(ix + 1, iy), d01 = td(ix, iy + 1), d11 = td(ix + 1, iy + 1);
      // No depth residual across a depth discontinuity of the target map (the interpolated value
      // belongs to neither surface) nor for occluded points: there the residual is not zero at
      // the true pose, and such points pulled the alignment off by centimetres (tracking test).
      const float dmin = std::min({d00, d10, d01, d11}), dmax = std::max({d00, d10, d01, d11});
      const float vmax = std::max({v00, v10, v01, v11});
      const bool continuous = (dmax - dmin) * (dmax - dmin) < kDepthEdgeFac * vmax;
      if (v00 > 0 && v10 > 0 && v01 > 0 && v11 > 0 && continuous) {
        const float dx = u - ix, dy = v - iy;
        const float rho_t = (1 - dy) * ((1 - dx) * d00 + dx * d10) + dy * ((1 - dx) * d01 + dx * d11);
        const float var_t = (1 - dy) * ((1 - dx) * v00 + dx * v10) + dy * ((1 - dx) * v01 + dx * v11);
        const float drx = (1 - dy) * (d10 - d00) + dy * (d11 - d01), dry = (1 - dx) * (d01 - d00) + dx * (d11 - d10);
        const float rd = iz - rho_t;
        const float drd_drho = -iz * iz * dq_drho.z();
        const double var_d = var_t + pt.var * drd_drho * drd_drho;
        const double rdn = rd / std::sqrt(var_d);
        if (std::abs(rdn) > kDepthOutlier * k_depth) continue;  // occluded / not the same surface
        const double wd = HuberWeight(rdn, k_depth) / var_d;
        e->cost += HuberCost(rdn, k_depth);
        // d(1/qz)/dq = (0, 0, -iz^2); minus the target map's slope through the projection.
        const Eigen::Vector3f gd(-drx * du_dx, -dry * dv_dy, -iz * iz - drx * du_dz - dry * dv_dz);
        Vector7d Jd;
        Jd.head<3>() = gd.cast<double>();
        Jd.segment<3>(3) = (q.cross(gd)).cast<double>();
        Jd(6) = gd.dot(q);
        e->H.selfadjointView<Eigen::Upper>().rankUpdate(Jd, wd);
        e->b += wd * rd * Jd;
      }
    }
  }
  e->H = e->H.selfadjointView<Eigen::Upper>();
}

TrackingResult Align(const TrackingReference& ref, const Frame& target, const DepthLevels* tdepth, Sim3 T,
                     const Options& opt, AlignmentLevels levels, bool sim3) {
  TrackingResult res;
  float aff_a = 1.f, aff_b = 0.f;
  const int dof = sim3 ? 7 : 6;
  for (int level = levels.coarsest; level >= levels.finest; --level) {
    if (ref.points[level].empty()) continue;
    const int max_its = opt.max_iterations[level];
    const int level_pixels = target.width(level) * target.height(level);
    auto eval = [&](const Sim3& pose, Eval* e) {
      *e = Eval();
      Evaluate(ref, target, tdepth, level, pose, aff_a, aff_b, opt, sim3, nullptr, e);
      return e->inside >= opt.min_abs_good_per_all * level_pixels && e->n > 0;
    };
    Eval cur;
    if (!eval(T, &cur)) {
      res.diverged = true;
      res.target_from_ref = T;
      return res;
    }
    double lambda = opt.lambda_initial;
    for (int it = 0; it < max_its; ++it) {
      ++res.iterations;
      bool accepted = false, level_done = false;
      for (int tries = 0; tries < 20; ++tries) {
        Matrix7d H = cur.H;
        for (int i = 0; i < dof; ++i) H(i, i) *= 1.0 + lambda;
        Vector7d delta = Vector7d::Zero();
        delta.head(dof) = H.topLeftCorner(dof, dof).ldlt().solve(-cur.b.head(dof));
        if (!delta.allFinite()) {
          level_done = true;
          break;
        }
        const Sim3 Tn = Sim3::Exp(delta) * T;
        Eval next;
        if (!eval(Tn, &next)) {
          res.diverged = true;
          res.target_from_ref = T;
          return res;
        }
        if (next.cost / next.n < cur.cost / cur.n) {
          const double ratio = (next.cost / next.n) / (cur.cost / cur.n);
          T = Tn;
          cur = next;
          accepted = true;
          if (opt.use_affine_lighting) detail::UpdateAffineBrightness(cur, &aff_a, &aff_b);
          lambda = lambda <= 0.2 ? 0.0 : lambda * opt.lambda_success_fac;
          if (ratio > opt.convergence_eps) level_done = true;
          break;
        }
        if (delta.squaredNorm() <= opt.step_size_min) {
          level_done = true;
          break;
        }
        lambda = lambda == 0.0 ? 0.2 : lambda * std::pow(opt.lambda_fail_fac, tries);
      }
      if (level_done || !accepted) break;
    }
    // Final quality on this level (the finest one is what counts).
    std::vector<uint8_t> flags;
    if (level == 1) flags.assign(static_cast<size_t>(level_pixels), 0);
    Eval fin;
    Evaluate(ref, target, tdepth, level, T, aff_a, aff_b, opt, sim3, level == 1 ? &flags : nullptr, &fin);
    if (level == 1) res.bad_level1 = std::move(flags);
    res.good_per_all = static_cast<float>(fin.good) / level_pixels;
    res.good_per_good_bad = fin.good + fin.bad > 0 ? static_cast<float>(fin.good) / (fin.good + fin.bad) : 0.f;
    res.point_usage = static_cast<float>(fin.usage / std::max<size_t>(1, ref.points[level].size()));
    res.mean_residual = fin.n > 0 ? static_cast<float>(fin.abs_norm_res / fin.n) : 0.f;
    res.hessian = fin.H;
    if (!sim3) {
      res.hessian.row(6).setZero();
      res.hessian.col(6).setZero();
    }
  }
  res.target_from_ref = T;
  res.affine_a = aff_a;
  res.affine_b = aff_b;
  res.good =
      !res.diverged && res.good_per_all > opt.min_good_per_all && res.good_per_good_bad > opt.min_good_per_good_bad;
  return res;
}

}  // namespace

TrackingResult TrackSE3Reference(const TrackingReference& ref, const Frame& target, const SE3& init, const Options& opt,
                                 AlignmentLevels levels) {
  return Align(ref, target, nullptr, Sim3(init), opt, levels, false);
}

TrackingResult TrackSim3(const TrackingReference& ref, const Frame& target, const DepthLevels& target_depth,
                         const Sim3& init, const Options& opt, AlignmentLevels levels) {
  return Align(ref, target, &target_depth, init, opt, levels, true);
}

double ReciprocalMahalanobis(const TrackingResult& ab, const TrackingResult& ba) {
  const Sim3 loop = ab.target_from_ref * ba.target_from_ref;
  const Vector7d e = loop.Log();
  const Matrix7d cov_ab = (ab.hessian + Matrix7d::Identity() * 1e-6).inverse();
  const Matrix7d cov_ba = (ba.hessian + Matrix7d::Identity() * 1e-6).inverse();
  const Matrix7d Ad = ab.target_from_ref.Adjoint();
  const Matrix7d cov = cov_ab + Ad * cov_ba * Ad.transpose();
  return e.dot(cov.ldlt().solve(e));
}

}  // namespace serdp::lsdslam
