#include "lsdslam/depth_map.h"

#include <emmintrin.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace serdp::lsdslam {

namespace {
constexpr float kEps = 1e-10f;

// Row loops: TBB when enabled. Under ThreadSanitizer the (uninstrumented) TBB scheduler yields
// false reports, so TSan builds run rows serially and check only our own threads.
template <typename F>
void ForRows(bool parallel, int y0, int y1, F&& f) {
#if defined(__SANITIZE_THREAD__)
  parallel = false;
#endif
  if (parallel) {
    tbb::parallel_for(y0, y1, f);
  } else {
    for (int y = y0; y < y1; ++y) f(y);
  }
}
}  // namespace

DepthMap::DepthMap(const PinholeCamera& camera, const Options& options)
    : camera_(camera),
      opt_(ScaledToWidth(options, camera.width)),
      width_(camera.width),
      height_(camera.height),
      hyp_(static_cast<size_t>(camera.width) * camera.height),
      rng_(options.random_seed) {}

void DepthMap::InitializeRandom(FramePtr keyframe) {
  keyframe_ = std::move(keyframe);
  std::fill(hyp_.begin(), hyp_.end(), DepthHypothesis());
  std::uniform_real_distribution<float> dist(0.5f, 1.5f);
  const ImageF& mg = keyframe_->max_gradient(0);
  for (int y = 1; y < height_ - 1; ++y)
    for (int x = 1; x < width_ - 1; ++x) {
      const float d = dist(rng_);  // drawn for every pixel so the sequence does not depend on texture
      if (mg(x, y) <= opt_.min_use_grad) continue;
      auto& h = H(x, y);
      h.valid = true;
      h.idepth = h.idepth_smoothed = d;
      h.var = h.var_smoothed = opt_.var_random_init_initial;
      h.validity = 20;
    }
  num_updates_ = 0;
  reactivated_ = false;
  WriteToKeyframe();
}

void DepthMap::InitializeFromDepth(FramePtr keyframe, const ImageF& idepth, const ImageF& var, int validity) {
  keyframe_ = std::move(keyframe);
  std::fill(hyp_.begin(), hyp_.end(), DepthHypothesis());
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const float v = var(x, y), d = idepth(x, y);
      if (!(v > 0) || !std::isfinite(d)) continue;
      auto& h = H(x, y);
      h.valid = true;
      h.idepth = h.idepth_smoothed = d;
      h.var = h.var_smoothed = v;
      h.validity = validity;
      h.measured = true;  // a given depth counts as measured (temporal_var_fac_measured)
    }
  num_updates_ = 0;
  reactivated_ = false;
  WriteToKeyframe();
}

void DepthMap::Restore(FramePtr keyframe, std::vector<DepthHypothesis> hypotheses) {
  keyframe_ = std::move(keyframe);
  hyp_ = std::move(hypotheses);
  for (auto& h : hyp_) h.next_stereo_frame_min_id = 0;
  num_updates_ = 0;
  reactivated_ = true;
  WriteToKeyframe();
}

float DepthMap::MeanIdepth() const {
  double s = 0;
  int n = 0;
  for (const auto& h : hyp_)
    if (h.valid) {
      s += h.idepth_smoothed;
      ++n;
    }
  return n ? static_cast<float>(s / n) : 1.f;
}

int DepthMap::NumValid() const {
  return static_cast<int>(std::count_if(hyp_.begin(), hyp_.end(), [](const auto& h) { return h.valid; }));
}

DepthMap::EplGeometry DepthMap::Geometry(const MappingFrame& mf) {
  EplGeometry g;
  g.R = mf.frame_from_kf.rotationMatrix().cast<float>();
  g.t = mf.frame_from_kf.translation().cast<float>();
  g.c = -(g.R.transpose() * g.t);
  return g;
}

int DepthMap::LineStereo(int x, int y, float prior, float min_idepth, float max_idepth, const MappingFrame& mf,
                         const EplGeometry& g, float* out_idepth, float* out_var, float* epl_length) const {
  const Frame& kf = *keyframe_;
  const Frame& f = *mf.frame;
  const PinholeCamera& cam = camera_;
  const Eigen::Matrix3f& R = g.R;
  const Eigen::Vector3f& t = g.t;
  // Frame centre in keyframe coordinates -> epipolar direction in the keyframe image.
  const Eigen::Vector3f& c = g.c;
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  float lx = (x - cx) * c.z() - fx * c.x();
  float ly = (y - cy) * c.z() - fy * c.y();
  const float l2 = lx * lx + ly * ly;
  if (l2 < opt_.min_epl_length_squared) return -4;
  const float gxk = kf.gx(0)(x, y), gyk = kf.gy(0)(x, y);
  const float gl = gxk * lx + gyk * ly;
  if (gl * gl / l2 < opt_.min_epl_grad_squared) return -4;
  if (gl * gl / (l2 * (gxk * gxk + gyk * gyk) + kEps) < opt_.min_epl_angle_squared) return -4;
  const float ln = std::sqrt(l2);
  lx /= ln;
  ly /= ln;

  // Epipolar segment in the frame: u(rho) = pi(a + t rho), a = R ray.
  const Eigen::Vector3f a = R * Eigen::Vector3f((x - cx) / fx, (y - cy) / fy, 1.f);
  auto project = [&](float rho, Eigen::Vector2f* u) {
    const Eigen::Vector3f q = a + t * rho;
    if (q.z() <= 1e-6f) return false;
    *u = Eigen::Vector2f(fx * q.x() / q.z() + cx, fy * q.y() / q.z() + cy);
    return true;
  };
  Eigen::Vector2f u_far, u_near, u_prior;
  // Keep the near end in front of the frame camera.
  if (t.z() < 0) max_idepth = std::min(max_idepth, 0.999f * a.z() / -t.z());
  if (max_idepth <= min_idepth) return -1;
  prior = std::clamp(prior, min_idepth, max_idepth);
  if (!project(min_idepth, &u_far) || !project(max_idepth, &u_near) || !project(prior, &u_prior)) return -1;
  Eigen::Vector2f d = u_near - u_far;
  float len = d.norm();
  if (len < 1e-4f) {
    // No parallax along the searched range; direction from a small step.
    Eigen::Vector2f u2;
    if (!project(max_idepth + 1.f, &u2)) return -1;
    d = u2 - u_far;
    if (d.norm() < 1e-6f) return -1;
  }
  d.normalize();
  // Correspondence scale and orientation: 1 keyframe px along l maps to `s` frame px.
  Eigen::Vector2f u_step;
  {
    const float eps = 0.5f;
    const Eigen::Vector3f a2 = R * Eigen::Vector3f((x + eps * lx - cx) / fx, (y + eps * ly - cy) / fy, 1.f);
    const Eigen::Vector3f q2 = a2 + t * prior;
    if (q2.z() <= 1e-6f) return -1;
    u_step = Eigen::Vector2f(fx * q2.x() / q2.z() + cx, fy * q2.y() / q2.z() + cy) - u_prior;
  }
  const float s = u_step.norm() / 0.5f;
  if (!(s > 0.7f && s < 1.4f)) return -4;  // too much depth-dependent scale change
  const float sign = u_step.dot(d) >= 0 ? 1.f : -1.f;
  const Eigen::Vector2f dcorr = sign * d;  // frame direction matching +l in the keyframe
  const float kstep = opt_.gradient_sample_dist / s;

  // Crop (far end kept), pad to the minimum length.
  if (len > opt_.max_epl_length_crop) {
    u_near = u_far + d * opt_.max_epl_length_crop;
    len = opt_.max_epl_length_crop;
  }
  if (len < opt_.min_epl_length_crop) {
    const float pad = 0.5f * (opt_.min_epl_length_crop - len);
    u_far -= d * pad;
    u_near += d * pad;
    len = opt_.min_epl_length_crop;
  }
  *epl_length = (u_near - u_far).norm();
  const float border = opt_.sample_point_to_border;
  const float wmax = f.width() - border - 1, hmax = f.height() - border - 1;
  auto inside = [&](const Eigen::Vector2f& p) {
    return p.x() > border && p.y() > border && p.x() < wmax && p.y() < hmax;
  };
  if (!inside(u_far) || !inside(u_near)) return -1;

  // Keyframe descriptor: 5 samples along l.
  const ImageF& ik = kf.image(0);
  const ImageF& iff = f.image(0);
  float desc[5];
  for (int k = 0; k < 5; ++k) {
    const float px = x + (k - 2) * kstep * lx, py = y + (k - 2) * kstep * ly;
    if (px < 1 || py < 1 || px > width_ - 2 || py > height_ - 2) return -1;
    desc[k] = ik.Interp(px, py);
  }
  float grad_along = 0;
  for (int k = 0; k < 4; ++k) grad_along += (desc[k + 1] - desc[k]) * (desc[k + 1] - desc[k]);
  grad_along /= opt_.gradient_sample_dist * opt_.gradient_sample_dist;

  const int n = static_cast<int>(std::floor(len)) + 1;
  float errs[64] = {};
  const int nn = std::min(n, 64);
  for (int i = 0; i < nn; ++i) {
    const Eigen::Vector2f cpos = u_far + d * static_cast<float>(i);
    float e = 0;
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector2f p = cpos + dcorr * static_cast<float>((k - 2) * opt_.gradient_sample_dist);
      const float r = iff.Interp(p.x(), p.y()) - desc[k];
      e += r * r;
    }
    errs[i] = e;
  }
  int best = 0;
  for (int i = 1; i < nn; ++i)
    if (errs[i] < errs[best]) best = i;
  float second = 1e30f;
  for (int i = 0; i < nn; ++i) {
    if (std::abs(i - best) <= 1) continue;
    const bool local_min = (i == 0 || errs[i] <= errs[i - 1]) && (i == nn - 1 || errs[i] <= errs[i + 1]);
    if (local_min) second = std::min(second, errs[i]);
  }
  const float best_err = errs[best];
  if (best_err > 4.f * opt_.max_error_stereo) return -3;
  if (opt_.min_distance_error_stereo * best_err > second) return -2;

  float offset = 0;
  bool subpixel = false;
  float final_err = best_err;
  if (opt_.use_subpixel_stereo && best > 0 && best < nn - 1) {
    const float em = errs[best - 1], ep = errs[best + 1];
    const float den = em - 2 * best_err + ep;
    if (den > kEps) {
      offset = std::clamp(0.5f * (em - ep) / den, -0.5f, 0.5f);
      final_err = best_err - 0.25f * (em - ep) * offset;
      subpixel = true;
    }
  }
  if (final_err > opt_.max_error_stereo + std::sqrt(grad_along) * 20.f) return -3;

  const Eigen::Vector2f m = u_far + d * (best + offset);
  auto idepth_at = [&](const Eigen::Vector2f& p) {
    if (std::abs(d.x()) >= std::abs(d.y())) {
      const float X = (p.x() - cx) / fx;
      return (a.x() - X * a.z()) / (X * t.z() - t.x());
    }
    const float Y = (p.y() - cy) / fy;
    return (a.y() - Y * a.z()) / (Y * t.z() - t.y());
  };
  const float rho = idepth_at(m);
  const float alpha = std::abs(idepth_at(m + 0.5f * d) - idepth_at(m - 0.5f * d));
  if (!std::isfinite(rho) || !std::isfinite(alpha)) return -3;
  if (rho < min_idepth - 1e-3f || rho > max_idepth + 1e-3f) return -1;
  if (!opt_.allow_negative_idepths && rho < 0) return -1;

  const float tracking_fac = 0.25f * (1.f + mf.tracking_residual);
  const float g2 = gxk * gxk + gyk * gyk;
  const float gdl = gxk * lx + gyk * ly;
  const float geo = tracking_fac * tracking_fac * g2 / (gdl * gdl + kEps);
  const float photo = 4.f * opt_.camera_pixel_noise2 / (grad_along + kEps);
  const float c_sub = subpixel ? 0.05f : 0.5f;
  *out_idepth = rho;
  *out_var = alpha * alpha * (c_sub * opt_.gradient_sample_dist * opt_.gradient_sample_dist + geo + photo);
  return 0;
}

void DepthMap::ObservePixel(int x, int y, const std::vector<MappingFrame>& frames, const std::vector<EplGeometry>& geo,
                            DepthMapStats* st) {
  DepthHypothesis& h = H(x, y);
  const float mg = keyframe_->max_gradient(0)(x, y);
  const float max_id = 1.f / opt_.min_depth;
  if (!h.valid) {
    if (mg < opt_.min_use_grad || h.blacklist < opt_.min_blacklist) return;
    const size_t fi = reactivated_ ? frames.size() - 1 : 0;
    const MappingFrame& mf = frames[fi];
    if (!mf.bad_level1.empty() && mf.bad_level1[static_cast<size_t>(y / 2) * (width_ / 2) + x / 2]) return;
    float rho, var, epl;
    const int err = LineStereo(x, y, 1.f, 0.f, max_id, mf, geo[fi], &rho, &var, &epl);
    if (err == -2 || err == -3) {
      --h.blacklist;
      ++st->failed;
      return;
    }
    if (err != 0 || var > opt_.max_var) return;
    h.valid = true;
    h.idepth = h.idepth_smoothed = rho;
    h.var = h.var_smoothed = var;
    h.validity = opt_.validity_counter_initial_observe;
    ++st->created;
    return;
  }
  if (mg < opt_.min_use_grad) {
    h.valid = false;
    return;
  }
  // Newest frame allowed by the skip logic.
  const MappingFrame* mf = nullptr;
  size_t fi = 0;
  for (size_t k = frames.size(); k-- > 0;)
    if (frames[k].frame->id() >= h.next_stereo_frame_min_id) {
      mf = &frames[k];
      fi = k;
      break;
    }
  if (!mf) {
    ++st->skipped;
    return;
  }
  const float measured_fac = h.measured ? opt_.temporal_var_fac_measured : 1.f;
  if (measured_fac <= 0) {
    ++st->skipped;
    return;
  }
  const float sv = std::sqrt(h.var_smoothed) * opt_.stereo_epl_var_fac;
  float min_id = h.idepth_smoothed - sv, max_idp = std::min(h.idepth_smoothed + sv, max_id);
  if (!opt_.allow_negative_idepths) min_id = std::max(min_id, 0.f);
  float rho, var, epl = 0;
  const int err = LineStereo(x, y, h.idepth_smoothed, min_id, max_idp, *mf, geo[fi], &rho, &var, &epl);
  if (err == -1 || err == -4) {
    ++st->out_of_bounds;
    return;
  }
  if (err != 0) {
    // Not a good match: lose confidence.
    h.var *= opt_.fail_var_inc_fac;
    h.validity -= opt_.validity_counter_dec;
    if (h.validity < 0) h.validity = 0;
    if (h.var > opt_.max_var) h.valid = false;
    ++st->failed;
    return;
  }
  var *= measured_fac;
  const float diff = rho - h.idepth;
  if (opt_.diff_fac_observe * diff * diff > var + h.var) {
    h.var *= opt_.fail_var_inc_fac;
    if (h.var > opt_.max_var) h.valid = false;
    ++st->inconsistent;
    return;
  }
  // EKF: inflate the prior (prediction noise), fuse; the variance only shrinks.
  const float pv = h.var * opt_.succ_var_inc_fac;
  const float nv = pv * var / (pv + var);
  h.idepth = (var * h.idepth + pv * rho) / (pv + var);
  h.var = std::min(nv, h.var);
  const int cap = opt_.validity_counter_max + static_cast<int>(opt_.validity_counter_max_variable * mg / 255.f);
  h.validity = std::min(h.validity + opt_.validity_counter_inc, cap);
  ++st->updated;
  // Short epipolar lines carry little information: skip ahead.
  if (epl < opt_.min_epl_length_crop) {
    int skip = 3;
    if (epl < 0.5f * opt_.min_epl_length_crop) skip *= 3;
    h.next_stereo_frame_min_id = mf->frame->id() + skip;
  }
}

DepthMapStats DepthMap::Update(const std::vector<MappingFrame>& frames) {
  DepthMapStats total;
  if (frames.empty()) return total;
  const int y0 = 3, y1 = height_ - 3;
  std::vector<EplGeometry> geo;
  geo.reserve(frames.size());
  for (const auto& mf : frames) geo.push_back(Geometry(mf));
  if (opt_.parallel_loops) {
    std::vector<DepthMapStats> rows(static_cast<size_t>(height_));
    ForRows(true, y0, y1, [&](int y) {
      for (int x = 3; x < width_ - 3; ++x) ObservePixel(x, y, frames, geo, &rows[y]);
    });
    for (const auto& r : rows) {
      total.created += r.created;
      total.updated += r.updated;
      total.inconsistent += r.inconsistent;
      total.failed += r.failed;
      total.out_of_bounds += r.out_of_bounds;
      total.skipped += r.skipped;
    }
  } else {
    for (int y = y0; y < y1; ++y)
      for (int x = 3; x < width_ - 3; ++x) ObservePixel(x, y, frames, geo, &total);
  }
  // Temporal fusion of any external measurements carried by the frames.
  for (const auto& mf : frames)
    if (mf.frame->measurements)
      FuseMeasurementImage(*mf.frame->measurements, mf.frame->camera(), mf.frame_from_kf.Inverse());
  FillHoles();
  Regularize(false);
  WriteToKeyframe();
  ++num_updates_;
  return total;
}

void DepthMap::FuseMeasurement(int x, int y, float idepth, float var) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || !(var > 0) || !std::isfinite(idepth)) return;
  DepthHypothesis& h = H(x, y);
  if (!h.valid) {
    h = DepthHypothesis();
    h.valid = true;
    h.idepth = h.idepth_smoothed = idepth;
    h.var = h.var_smoothed = var;
    h.validity = opt_.validity_counter_initial_observe;
    h.measured = true;
    return;
  }
  h.measured = true;
  const float diff = idepth - h.idepth;
  if (opt_.diff_fac_observe * diff * diff > var + h.var) {
    // Inconsistent: a more certain measurement replaces the hypothesis, else lose confidence.
    if (var < h.var) {
      h.idepth = idepth;
      h.var = var;
    } else {
      h.var *= opt_.fail_var_inc_fac;
    }
    return;
  }
  const float pv = h.var * opt_.succ_var_inc_fac;
  h.idepth = (var * h.idepth + pv * idepth) / (pv + var);
  h.var = std::min(pv * var / (pv + var), h.var);
  h.validity =
      std::min(h.validity + opt_.validity_counter_inc, opt_.validity_counter_max + opt_.validity_counter_max_variable);
}

void DepthMap::FuseMeasurementImage(const DepthMeasurementImage& m, const PinholeCamera& fc, const SE3& kf_from_frame) {
  const Eigen::Matrix3d R = kf_from_frame.rotationMatrix();
  const Eigen::Vector3d t = kf_from_frame.translation();
  for (int y = 0; y < m.idepth.height; ++y)
    for (int x = 0; x < m.idepth.width; ++x) {
      const float rho = m.idepth(x, y), v = m.var(x, y);
      if (!(v > 0) || !(rho > 0) || !std::isfinite(rho)) continue;
      const Eigen::Vector3d q = R * (fc.Ray(x, y) / rho) + t;
      if (q.z() <= 1e-6) continue;
      const Eigen::Vector2d u = camera_.Project(q);
      const int ix = static_cast<int>(std::lround(u.x())), iy = static_cast<int>(std::lround(u.y()));
      if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) continue;
      const float rk = static_cast<float>(1.0 / q.z());
      const float ratio = rk / rho;
      FuseMeasurement(ix, iy, rk, v * ratio * ratio * ratio * ratio);
    }
}

float DepthMap::PropagateFrom(const DepthMap& old, FramePtr new_keyframe, const SE3& new_from_old,
                              const std::vector<uint8_t>& bad_level1) {
  keyframe_ = std::move(new_keyframe);
  std::fill(hyp_.begin(), hyp_.end(), DepthHypothesis());
  num_updates_ = 0;
  reactivated_ = false;
  const Frame& okf = *old.keyframe_;
  const Frame& nkf = *keyframe_;
  const Eigen::Matrix3f R = new_from_old.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = new_from_old.translation().cast<float>();
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const DepthHypothesis& src = old.at(x, y);
      if (!src.valid || src.idepth_smoothed <= 1e-6f) continue;
      const Eigen::Vector3f p = camera_.Ray(x, y).cast<float>() / src.idepth_smoothed;
      const Eigen::Vector3f q = R * p + t;
      if (q.z() <= 1e-6f) continue;
      const float u = camera_.fx * q.x() / q.z() + camera_.cx, v = camera_.fy * q.y() / q.z() + camera_.cy;
      if (!(u > 2.1f && v > 2.1f && u < width_ - 3.1f && v < height_ - 3.1f)) continue;
      const int ix = static_cast<int>(u + 0.5f), iy = static_cast<int>(v + 0.5f);
      if (nkf.max_gradient(0)(ix, iy) < opt_.min_use_grad) continue;
      if (!bad_level1.empty()) {
        if (bad_level1[static_cast<size_t>(y / 2) * (width_ / 2) + x / 2]) continue;
      } else {
        const float r = okf.image(0)(x, y) - nkf.image(0).Interp(u, v);
        const float g2 = nkf.gx(0)(ix, iy) * nkf.gx(0)(ix, iy) + nkf.gy(0)(ix, iy) * nkf.gy(0)(ix, iy);
        if (r * r / (opt_.max_diff_constant + opt_.max_diff_grad_mult * g2) > 1.f) continue;
      }
      const float rho = 1.f / q.z();
      const float ratio = rho / src.idepth_smoothed;
      const float var = src.var_smoothed * ratio * ratio * ratio * ratio;
      DepthHypothesis& dst = H(ix, iy);
      if (dst.valid) {
        const float diff = rho - dst.idepth;
        if (opt_.diff_fac_prop_merge * diff * diff > var + dst.var) {
          if (rho < dst.idepth) continue;  // occluded: keep the nearer one
        } else {
          const float w = dst.var / (dst.var + var);
          dst.idepth = w * rho + (1 - w) * dst.idepth;
          dst.var = var * dst.var / (var + dst.var);
          dst.idepth_smoothed = dst.idepth;
          dst.var_smoothed = dst.var;
          dst.validity =
              std::min(dst.validity + src.validity, opt_.validity_counter_max + opt_.validity_counter_max_variable);
          continue;
        }
      }
      dst = DepthHypothesis();
      dst.valid = true;
      dst.idepth = dst.idepth_smoothed = rho;
      dst.var = dst.var_smoothed = var;
      dst.validity = src.validity;
    }
  Regularize(true);
  FillHoles();
  Regularize(false);
  float factor = 1.f;
  if (opt_.rescale_mean_idepth) {
    const float mean = MeanIdepth();
    if (mean > 1e-6f) factor = 1.f / mean;
    for (auto& h : hyp_) {
      h.idepth *= factor;
      h.idepth_smoothed *= factor;
      h.var *= factor * factor;
      h.var_smoothed *= factor * factor;
    }
  }
  WriteToKeyframe();
  return factor;
}

void DepthMap::Finalize() {
  FillHoles();
  Regularize(false);
  WriteToKeyframe();
}

void DepthMap::SnapshotPlanes() {
  // Padded so the last 4-lane group of the last row may read past the row end.
  const size_t n = hyp_.size() + 8;
  plane_idepth_.assign(n, 0.f);
  plane_var_.assign(n, 1.f);
  plane_validity_.assign(n, 0);
  plane_valid_.assign(n, 0);
  // Invalid pixels get var 1 so masked-out lanes never divide by zero.
  ForRows(opt_.parallel_loops, 0, height_, [&](int y) {
    const size_t i0 = static_cast<size_t>(y) * width_;
    for (size_t i = i0; i < i0 + static_cast<size_t>(width_); ++i) {
      const DepthHypothesis& h = hyp_[i];
      if (!h.valid) continue;
      plane_valid_[i] = -1;
      plane_idepth_[i] = h.idepth;
      plane_var_[i] = h.var;
      plane_validity_[i] = h.validity;
    }
  });
}

// Both loops: 4 pixels per SSE2 group, each summing its 25 neighbours in the scalar order
// (dy, dx) and adding exact zeros for the skipped ones, so the result is bit-identical to the
// per-pixel loop (no FMA: SSE2 has none). Reads come from the snapshot, writes go in place.
void DepthMap::Regularize(bool remove_occlusions) {
  const float reg_var = 0.075f * 0.075f * opt_.depth_smoothing_factor * opt_.depth_smoothing_factor;
  SnapshotPlanes();
  const float* pid = plane_idepth_.data();
  const float* pvar = plane_var_.data();
  const int* pval = plane_validity_.data();
  const int* pok = plane_valid_.data();
  const __m128 dfs = _mm_set1_ps(opt_.diff_fac_smoothing);
  const __m128i occ = _mm_set1_epi32(remove_occlusions ? -1 : 0);
  auto row = [&](int y) {
    for (int x = 2; x < width_ - 2; x += 4) {
      const size_t c = static_cast<size_t>(y) * width_ + x;
      const __m128 cid = _mm_loadu_ps(pid + c), cvar = _mm_loadu_ps(pvar + c);
      __m128 sw = _mm_setzero_ps(), swd = _mm_setzero_ps();
      __m128i val_sum = _mm_setzero_si128(), n_occ = _mm_setzero_si128(), n_comp = _mm_setzero_si128();
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const __m128 dvar = _mm_set1_ps(static_cast<float>(dx * dx + dy * dy) * reg_var);
          const size_t i = c + static_cast<size_t>(static_cast<std::ptrdiff_t>(dy) * width_ + dx);
          const __m128 nid = _mm_loadu_ps(pid + i), nvar = _mm_loadu_ps(pvar + i);
          const __m128i ok = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pok + i));
          const __m128i nval = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pval + i));
          const __m128 diff = _mm_sub_ps(nid, cid);
          const __m128 far = _mm_cmpgt_ps(_mm_mul_ps(_mm_mul_ps(dfs, diff), diff), _mm_add_ps(nvar, cvar));
          const __m128i fari = _mm_castps_si128(far);
          const __m128i use = _mm_andnot_si128(fari, ok);
          const __m128i nearer = _mm_castps_si128(_mm_cmpgt_ps(nid, cid));
          n_occ = _mm_sub_epi32(n_occ, _mm_and_si128(_mm_and_si128(ok, fari), _mm_and_si128(nearer, occ)));
          n_comp = _mm_sub_epi32(n_comp, use);
          val_sum = _mm_add_epi32(val_sum, _mm_and_si128(use, nval));
          const __m128 usef = _mm_castsi128_ps(use);
          const __m128 w = _mm_div_ps(_mm_set1_ps(1.f), _mm_add_ps(nvar, dvar));
          sw = _mm_add_ps(sw, _mm_and_ps(usef, w));
          swd = _mm_add_ps(swd, _mm_and_ps(usef, _mm_mul_ps(w, nid)));
        }
      alignas(16) float a_sw[4], a_swd[4];
      alignas(16) int a_val[4], a_occ[4], a_comp[4];
      _mm_store_ps(a_sw, sw);
      _mm_store_ps(a_swd, swd);
      _mm_store_si128(reinterpret_cast<__m128i*>(a_val), val_sum);
      _mm_store_si128(reinterpret_cast<__m128i*>(a_occ), n_occ);
      _mm_store_si128(reinterpret_cast<__m128i*>(a_comp), n_comp);
      for (int j = 0; j < 4 && x + j < width_ - 2; ++j) {
        if (!pok[c + j]) continue;
        DepthHypothesis& o = hyp_[c + j];
        if (a_val[j] < opt_.val_sum_min_for_keep || (remove_occlusions && a_occ[j] > a_comp[j])) {
          o.valid = false;
          --o.blacklist;
          continue;
        }
        o.idepth_smoothed = a_swd[j] / a_sw[j];
        o.var_smoothed = 1.f / a_sw[j];
      }
    }
  };
  ForRows(opt_.parallel_loops, 2, height_ - 2, row);
}

void DepthMap::FillHoles() {
  SnapshotPlanes();
  const float* pid = plane_idepth_.data();
  const float* pvar = plane_var_.data();
  const int* pval = plane_validity_.data();
  const int* pok = plane_valid_.data();
  const ImageF& mg = keyframe_->max_gradient(0);
  auto row = [&](int y) {
    for (int x = 2; x < width_ - 2; x += 4) {
      const size_t c = static_cast<size_t>(y) * width_ + x;
      const int nj = std::min(4, width_ - 2 - x);
      bool any = false;  // most groups have no hole to fill
      for (int j = 0; j < nj; ++j) any |= !pok[c + j] && mg(x + j, y) >= opt_.min_use_grad;
      if (!any) continue;
      __m128 sw = _mm_setzero_ps(), swd = _mm_setzero_ps();
      __m128i val_sum = _mm_setzero_si128();
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const size_t i = c + static_cast<size_t>(static_cast<std::ptrdiff_t>(dy) * width_ + dx);
          const __m128 nid = _mm_loadu_ps(pid + i), nvar = _mm_loadu_ps(pvar + i);
          const __m128i ok = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pok + i));
          const __m128i nval = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pval + i));
          val_sum = _mm_add_epi32(val_sum, _mm_and_si128(ok, nval));
          const __m128 okf = _mm_castsi128_ps(ok);
          const __m128 w = _mm_div_ps(_mm_set1_ps(1.f), nvar);
          sw = _mm_add_ps(sw, _mm_and_ps(okf, w));
          swd = _mm_add_ps(swd, _mm_and_ps(okf, _mm_mul_ps(w, nid)));
        }
      alignas(16) float a_sw[4], a_swd[4];
      alignas(16) int a_val[4];
      _mm_store_ps(a_sw, sw);
      _mm_store_ps(a_swd, swd);
      _mm_store_si128(reinterpret_cast<__m128i*>(a_val), val_sum);
      for (int j = 0; j < nj; ++j) {
        if (pok[c + j] || mg(x + j, y) < opt_.min_use_grad) continue;
        DepthHypothesis& o = hyp_[c + j];
        const int need =
            o.blacklist < opt_.min_blacklist ? opt_.val_sum_min_for_unblacklist : opt_.val_sum_min_for_create;
        if (a_val[j] <= need || a_sw[j] <= 0) continue;
        o.valid = true;
        o.idepth = o.idepth_smoothed = a_swd[j] / a_sw[j];
        o.var = o.var_smoothed = opt_.var_random_init_initial;
        o.validity = 0;
        o.blacklist = 0;
      }
    }
  };
  ForRows(opt_.parallel_loops, 2, height_ - 2, row);
}

void DepthMap::WriteToKeyframe() {
  ImageF id(width_, height_), var(width_, height_, -1.f);
  for (size_t i = 0; i < hyp_.size(); ++i)
    if (hyp_[i].valid) {
      id.data[i] = hyp_[i].idepth_smoothed;
      var.data[i] = hyp_[i].var_smoothed;
    }
  keyframe_->SetDepth(id, var);
}

}  // namespace serdp::lsdslam
