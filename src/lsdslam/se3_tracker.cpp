// Fast SE(3) odometry (TrackSE3). Same model and LM schedule as the reference implementation
// in tracker.cpp (TrackSE3Reference), organised for speed:
//  - the target's intensity and gradients are interleaved per pixel ([I, gx, gy, 0]), so one
//    bilinear interpolation of four 4-float vectors gives all three values;
//  - an evaluation = a warp pass (projection 4 points at a time, gather and compaction into
//    structure-of-arrays buffers per point)
//    plus a 4-wide weight/cost pass; the normal equations are built only for accepted poses;
//  - the final evaluation of a level is the accepted one (no extra pass);
//  - buffers live in a per-thread workspace (no allocation once warmed up);
//  - with a right view (Options::tracking_right_baseline, Frame::right_view) the same points are
//    also warped into the right image at T_right = [I | (-b, 0, 0)] * T and both residual sets
//    enter one system; the quality figures (good / bad, usage, residual) stay the left view's.
#include <Eigen/Cholesky>
#include <xmmintrin.h>

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "affine_brightness.h"
#include "lsdslam/tracker.h"

namespace serdp::lsdslam {

namespace {

using A4 = Eigen::Array4f;

inline A4 Load(const float* p) { return Eigen::Map<const A4>(p); }
inline void Store(float* p, const A4& v) { Eigen::Map<A4>{p} = v; }

// Warped reference points of one evaluation (structure of arrays, padded to a multiple of 4 with
// entries whose residual and Jacobian are zero).
struct WarpBuffers {
  std::vector<float> qx, qy, qz, gx, gy, gz, r, idepth, var, w;
  std::vector<int> pixel;
  std::vector<uint8_t> good;
  int n = 0, padded = 0;
  int inside = 0, good_count = 0, bad_count = 0;
  double usage = 0, cost = 0, abs_norm_res = 0;
  double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0;  // affine fit sums (only when enabled)
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();

  void Reserve(size_t m) {
    m = (m + 3) / 4 * 4 + 4;
    if (qx.size() >= m) return;
    for (auto* v : {&qx, &qy, &qz, &gx, &gy, &gz, &r, &idepth, &var, &w}) v->resize(m);
    pixel.resize(m);
    good.resize(m);
  }
};

struct Workspace {
  std::array<std::vector<float>, kPyramidLevels> tex, tex_right;  // [I, gx, gy, 0] per pixel
  WarpBuffers bufs[2], right[2];
};

Workspace& ThreadWorkspace() {
  thread_local Workspace ws;
  return ws;
}

void Interleave(const Frame& f, int level, std::vector<float>* tex) {
  const ImageF &img = f.tracking_image(level), &gx = f.tracking_gx(level), &gy = f.tracking_gy(level);
  const size_t n = img.data.size();
  tex->resize(4 * n);
  float* t = tex->data();
  for (size_t i = 0; i < n; ++i) {
    t[4 * i] = img.data[i];
    t[4 * i + 1] = gx.data[i];
    t[4 * i + 2] = gy.data[i];
    t[4 * i + 3] = 0.f;
  }
}

struct LevelContext {
  const std::vector<TrackingReference::Point>* pts;
  const float* tex;
  int width, height;
  float fx, fy, cx, cy;
  float k_huber, pixel_noise2;
  float max_diff_constant, max_diff_grad_mult;
  bool affine_sums;
  bool right_view;  // warping into the right image: Point::right_ok points only
};

// Warp + residual pass at pose (R, t): fills the buffers with the points that land inside.
// The projection runs 4 points at a time (SSE, the scalar operations in the same order:
// (R0 x + (R1 y + R2 z)) + t as Eigen 3.4 evaluates R * p + t here, so the values are the scalar
// pass's: --sequential trajectories bit-identical); sampling and compaction per point, in order.
// The transposing loads read [x y z idepth] of a Point (p is its first member).
void Warp(const LevelContext& c, const Eigen::Matrix3f& R, const Eigen::Vector3f& t, float aff_a, float aff_b,
          WarpBuffers* B) {
  B->Reserve(c.pts->size());
  B->inside = B->good_count = B->bad_count = 0;
  B->usage = 0;
  B->sw = B->sx = B->sy = B->sxx = B->syy = 0;
  const float w_max = static_cast<float>(c.width) - 2.f, h_max = static_cast<float>(c.height) - 2.f;
  const int stride = 4 * c.width;
  int n = 0;
  float usage = 0;  // summed in float per block, then double
  double usage_d = 0;
  // One point that projects inside at (u, v) from q (iz = 1 / q.z).
  auto emit = [&](const TrackingReference::Point& pt, float qx, float qy, float qz, float iz, float u, float v) {
    const int ix = static_cast<int>(u), iy = static_cast<int>(v);
    const float dx = u - ix, dy = v - iy;
    const float* p = c.tex + static_cast<size_t>(iy) * stride + 4 * ix;
    const A4 s = (1.f - dy) * ((1.f - dx) * Load(p) + dx * Load(p + 4)) +
                 dy * ((1.f - dx) * Load(p + stride) + dx * Load(p + stride + 4));
    const float I = s[0], g_x = s[1], g_y = s[2];
    const float r = aff_a * pt.intensity + aff_b - I;
    const bool good = r * r < c.max_diff_constant + c.max_diff_grad_mult * (g_x * g_x + g_y * g_y);
    B->good_count += good;
    usage += std::min(1.f, pt.p.z() * iz);
    if ((n & 63) == 63) {
      usage_d += usage;
      usage = 0;
    }
    if (c.affine_sums) {
      B->sx += pt.intensity;
      B->sy += I;
      B->sxx += double(pt.intensity) * pt.intensity;
      B->syy += double(I) * I;
    }
    B->qx[n] = qx;
    B->qy[n] = qy;
    B->qz[n] = qz;
    B->gx[n] = g_x;
    B->gy[n] = g_y;
    B->r[n] = r;
    B->idepth[n] = pt.idepth;
    B->var[n] = pt.var;
    B->pixel[n] = pt.pixel;
    B->good[n] = good;
    ++n;
  };
  using Point = TrackingReference::Point;
  static_assert(offsetof(Point, p) == 0 && offsetof(Point, idepth) == 3 * sizeof(float) && sizeof(Point) >= 16,
                "the 4-wide loads read [x y z idepth] at the start of each Point");
  const std::vector<Point>& pts = *c.pts;
  const size_t np = pts.size();
  const __m128 r00 = _mm_set1_ps(R(0, 0)), r01 = _mm_set1_ps(R(0, 1)), r02 = _mm_set1_ps(R(0, 2));
  const __m128 r10 = _mm_set1_ps(R(1, 0)), r11 = _mm_set1_ps(R(1, 1)), r12 = _mm_set1_ps(R(1, 2));
  const __m128 r20 = _mm_set1_ps(R(2, 0)), r21 = _mm_set1_ps(R(2, 1)), r22 = _mm_set1_ps(R(2, 2));
  const __m128 tx = _mm_set1_ps(t.x()), ty = _mm_set1_ps(t.y()), tz = _mm_set1_ps(t.z());
  const __m128 fx = _mm_set1_ps(c.fx), fy = _mm_set1_ps(c.fy), cx = _mm_set1_ps(c.cx), cy = _mm_set1_ps(c.cy);
  const __m128 one = _mm_set1_ps(1.f), zmin = _mm_set1_ps(1e-6f);
  const __m128 wm = _mm_set1_ps(w_max), hm = _mm_set1_ps(h_max);
  alignas(16) float qx[4], qy[4], qz[4], iz[4], u[4], v[4];
  size_t i = 0;
  for (; i + 4 <= np; i += 4) {
    // [x y z idepth] of 4 points, transposed.
    __m128 x = _mm_loadu_ps(pts[i].p.data()), y = _mm_loadu_ps(pts[i + 1].p.data());
    __m128 z = _mm_loadu_ps(pts[i + 2].p.data()), w = _mm_loadu_ps(pts[i + 3].p.data());
    _MM_TRANSPOSE4_PS(x, y, z, w);
    const __m128 vqx =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(r00, x), _mm_add_ps(_mm_mul_ps(r01, y), _mm_mul_ps(r02, z))), tx);
    const __m128 vqy =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(r10, x), _mm_add_ps(_mm_mul_ps(r11, y), _mm_mul_ps(r12, z))), ty);
    const __m128 vqz =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(r20, x), _mm_add_ps(_mm_mul_ps(r21, y), _mm_mul_ps(r22, z))), tz);
    const __m128 viz = _mm_div_ps(one, vqz);
    const __m128 vu = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(fx, vqx), viz), cx);
    const __m128 vv = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(fy, vqy), viz), cy);
    const __m128 in =
        _mm_and_ps(_mm_and_ps(_mm_cmpgt_ps(vqz, zmin), _mm_and_ps(_mm_cmpgt_ps(vu, one), _mm_cmpgt_ps(vv, one))),
                   _mm_and_ps(_mm_cmplt_ps(vu, wm), _mm_cmplt_ps(vv, hm)));
    int mask = _mm_movemask_ps(in);
    if (c.right_view)
      for (int k = 0; k < 4; ++k)
        if (!pts[i + k].right_ok) mask &= ~(1 << k);
    if (!mask) continue;
    _mm_store_ps(qx, vqx);
    _mm_store_ps(qy, vqy);
    _mm_store_ps(qz, vqz);
    _mm_store_ps(iz, viz);
    _mm_store_ps(u, vu);
    _mm_store_ps(v, vv);
    for (int k = 0; k < 4; ++k)
      if (mask & (1 << k)) emit(pts[i + k], qx[k], qy[k], qz[k], iz[k], u[k], v[k]);
  }
  for (; i < np; ++i) {
    const auto& pt = pts[i];
    if (c.right_view && !pt.right_ok) continue;
    const Eigen::Vector3f q = R * pt.p + t;
    if (q.z() <= 1e-6f) continue;
    const float izs = 1.f / q.z();
    const float us = c.fx * q.x() * izs + c.cx, vs = c.fy * q.y() * izs + c.cy;
    if (!(us > 1.f && vs > 1.f && us < w_max && vs < h_max)) continue;
    emit(pt, q.x(), q.y(), q.z(), izs, us, vs);
  }
  B->n = B->inside = n;
  B->bad_count = n - B->good_count;
  B->usage = usage_d + usage;
  B->sw = n;
  B->padded = (n + 3) / 4 * 4;
  for (int j = n; j < B->padded; ++j) {
    B->qx[j] = B->qy[j] = 0.f;
    B->qz[j] = 1.f;
    B->gx[j] = B->gy[j] = B->r[j] = B->var[j] = 0.f;
    B->idepth[j] = 1.f;
  }
}

// Variance-normalised Huber weights and cost, 4 points at a time. Replaces gx, gy by the
// projected gradient g^T dpi/dq (gx, gy, gz) used by the Jacobian.
void Weights(const LevelContext& c, const Eigen::Vector3f& t, WarpBuffers* B) {
  const A4 fx = A4::Constant(c.fx), fy = A4::Constant(c.fy);
  const A4 tx = A4::Constant(t.x()), ty = A4::Constant(t.y()), tz = A4::Constant(t.z());
  const float k = c.k_huber;
  A4 cost = A4::Zero(), absr = A4::Zero();
  double cost_d = 0, absr_d = 0;
  for (int i = 0; i < B->padded; i += 4) {
    const A4 qx = Load(&B->qx[i]), qy = Load(&B->qy[i]), qz = Load(&B->qz[i]);
    const A4 iz = qz.inverse();
    const A4 gqx = Load(&B->gx[i]) * fx * iz, gqy = Load(&B->gy[i]) * fy * iz;
    const A4 gqz = -(gqx * qx + gqy * qy) * iz;
    // dr/drho = -g^T dpi/dq dq/drho with dq/drho = -(q - t) / rho.
    const A4 dr = (gqx * (qx - tx) + gqy * (qy - ty) + gqz * (qz - tz)) / Load(&B->idepth[i]);
    const A4 var_r = c.pixel_noise2 + Load(&B->var[i]) * dr * dr;
    const A4 inv_sd = var_r.rsqrt();
    const A4 a = (Load(&B->r[i]) * inv_sd).abs();
    const auto in = a <= k;
    Store(&B->w[i], in.select(A4::Ones(), k / a) * inv_sd * inv_sd);
    cost += in.select(0.5f * a * a, k * (a - 0.5f * k));
    absr += a;
    Store(&B->gx[i], gqx);
    Store(&B->gy[i], gqy);
    Store(&B->gz[i], gqz);
    if ((i & 255) == 252) {
      cost_d += cost.sum();
      absr_d += absr.sum();
      cost = absr = A4::Zero();
    }
  }
  B->cost = cost_d + cost.sum();
  B->abs_norm_res = absr_d + absr.sum();
}

// J^T W J and J^T W r with J = dr/d[v w] = -[g, q x g] (g = projected gradient).
void NormalEquations(WarpBuffers* B) {
  A4 acc[27];
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  auto flush = [&] {
    int k = 0;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) H(i, j) += acc[k++].sum();
    for (int i = 0; i < 6; ++i) b(i) += acc[k++].sum();
  };
  for (auto& a : acc) a = A4::Zero();
  for (int i = 0; i < B->padded; i += 4) {
    const A4 qx = Load(&B->qx[i]), qy = Load(&B->qy[i]), qz = Load(&B->qz[i]);
    const A4 gx = Load(&B->gx[i]), gy = Load(&B->gy[i]), gz = Load(&B->gz[i]);
    const A4 w = Load(&B->w[i]), r = Load(&B->r[i]);
    const A4 J[6] = {gx, gy, gz, qy * gz - qz * gy, qz * gx - qx * gz, qx * gy - qy * gx};  // = -J
    int k = 0;
    for (int a = 0; a < 6; ++a) {
      const A4 wj = w * J[a];
      for (int c = a; c < 6; ++c) acc[k++] += wj * J[c];
    }
    const A4 wr = w * r;
    for (int a = 0; a < 6; ++a) acc[k++] += wr * J[a];
    if ((i & 63) == 60) {
      flush();
      for (auto& a : acc) a = A4::Zero();
    }
  }
  flush();
  B->H = H.selfadjointView<Eigen::Upper>();
  B->b = -b;  // J = -(the vectors above)
}

// The right view's residuals were weighted at q_r = q + (-b, 0, 0); the Jacobian's rotation
// part needs the left-camera point q (dq_r / d[v w] = [I, -[q]x]).
void ShiftToLeft(float baseline, WarpBuffers* B) {
  for (int i = 0; i < B->padded; ++i) B->qx[i] += baseline;
}

}  // namespace

TrackingResult TrackSE3(const TrackingReference& ref, const Frame& target, const SE3& init, const Options& opt,
                        AlignmentLevels levels) {
  Workspace& ws = ThreadWorkspace();
  const Frame* right = opt.tracking_right_baseline > 0 ? target.right_view.get() : nullptr;
  const float baseline = opt.tracking_right_baseline;
  TrackingResult res;
  SE3 T = init;
  float aff_a = 1.f, aff_b = 0.f;
  for (int level = levels.coarsest; level >= levels.finest; --level) {
    if (ref.points[level].empty()) continue;
    const PinholeCamera& cam = target.camera(level);
    Interleave(target, level, &ws.tex[level]);
    if (right) Interleave(*right, level, &ws.tex_right[level]);
    const LevelContext ctx{&ref.points[level],
                           ws.tex[level].data(),
                           cam.width,
                           cam.height,
                           static_cast<float>(cam.fx),
                           static_cast<float>(cam.fy),
                           static_cast<float>(cam.cx),
                           static_cast<float>(cam.cy),
                           0.5f * opt.huber_d,
                           opt.camera_pixel_noise2,
                           opt.max_diff_constant,
                           opt.max_diff_grad_mult,
                           opt.use_affine_lighting,
                           false};
    LevelContext ctx_right = ctx;
    ctx_right.tex = ws.tex_right[level].data();
    ctx_right.affine_sums = false;
    ctx_right.right_view = true;
    const int max_its = opt.max_iterations[level];
    const int level_pixels = cam.width * cam.height;
    WarpBuffers* cur = &ws.bufs[0];
    WarpBuffers* next = &ws.bufs[1];
    WarpBuffers* cur_r = &ws.right[0];
    WarpBuffers* next_r = &ws.right[1];
    auto eval = [&](const SE3& pose, WarpBuffers* B, WarpBuffers* BR) {
      const Eigen::Matrix3f R = pose.rotationMatrix().cast<float>();
      const Eigen::Vector3f t = pose.translation().cast<float>();
      Warp(ctx, R, t, aff_a, aff_b, B);
      if (!(B->inside >= opt.min_abs_good_per_all * level_pixels && B->n > 0)) return false;
      Weights(ctx, t, B);
      if (right) {
        const Eigen::Vector3f tr = t - Eigen::Vector3f(baseline, 0.f, 0.f);
        Warp(ctx_right, R, tr, aff_a, aff_b, BR);
        Weights(ctx_right, tr, BR);
        ShiftToLeft(baseline, BR);
      }
      return true;
    };
    // Mean Huber cost over both views' points.
    auto mean_cost = [&](const WarpBuffers* B, const WarpBuffers* BR) {
      return right ? (B->cost + BR->cost) / (B->n + BR->n) : B->cost / B->n;
    };
    auto normal_equations = [&](WarpBuffers* B, WarpBuffers* BR) {
      NormalEquations(B);
      if (!right) return;
      NormalEquations(BR);
      B->H += BR->H;
      B->b += BR->b;
    };
    if (!eval(T, cur, cur_r)) {
      res.diverged = true;
      res.target_from_ref = Sim3(T);
      return res;
    }
    normal_equations(cur, cur_r);
    double lambda = opt.lambda_initial;
    for (int it = 0; it < max_its; ++it) {
      ++res.iterations;
      bool accepted = false, level_done = false;
      for (int tries = 0; tries < 20; ++tries) {
        Matrix6d H = cur->H;
        for (int i = 0; i < 6; ++i) H(i, i) *= 1.0 + lambda;
        const Vector6d delta = H.ldlt().solve(-cur->b);
        if (!delta.allFinite()) {
          level_done = true;
          break;
        }
        const SE3 Tn = SE3::Exp(delta) * T;
        if (!eval(Tn, next, next_r)) {
          res.diverged = true;
          res.target_from_ref = Sim3(T);
          return res;
        }
        if (mean_cost(next, next_r) < mean_cost(cur, cur_r)) {
          const double ratio = mean_cost(next, next_r) / mean_cost(cur, cur_r);
          T = Tn;
          std::swap(cur, next);
          std::swap(cur_r, next_r);
          normal_equations(cur, cur_r);
          accepted = true;
          if (opt.use_affine_lighting) detail::UpdateAffineBrightness(*cur, &aff_a, &aff_b);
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
    // Quality of the accepted pose on this level (the finest one is what counts).
    if (level == 1) {
      res.bad_level1.assign(static_cast<size_t>(level_pixels), 0);
      for (int i = 0; i < cur->n; ++i)
        if (!cur->good[i]) res.bad_level1[static_cast<size_t>(cur->pixel[i])] = 1;
    }
    res.good_per_all = static_cast<float>(cur->good_count) / level_pixels;
    res.good_per_good_bad = cur->n > 0 ? static_cast<float>(cur->good_count) / (cur->good_count + cur->bad_count) : 0.f;
    res.point_usage = static_cast<float>(cur->usage / std::max<size_t>(1, ref.points[level].size()));
    res.mean_residual = cur->n > 0 ? static_cast<float>(cur->abs_norm_res / cur->n) : 0.f;
    res.hessian = Matrix7d::Zero();
    res.hessian.topLeftCorner<6, 6>() = cur->H;
  }
  res.target_from_ref = Sim3(T);
  res.affine_a = aff_a;
  res.affine_b = aff_b;
  res.good =
      !res.diverged && res.good_per_all > opt.min_good_per_all && res.good_per_good_bad > opt.min_good_per_good_bad;
  return res;
}

}  // namespace serdp::lsdslam
