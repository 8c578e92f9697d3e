#include "sim/scene.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "core/error.h"
#include "core/error_kinds.h"
#include "parallel.h"
#include "scene_parts.h"
#include "sim/texture.h"

namespace serdp::sim {

using namespace scene_detail;
using detail::Fbm3;
using detail::FilteredSign;
using detail::FilteredSquare;

double Scene::Impl::FloorTexture(double x, double y) const {
  const uint32_t seed = spec.texture_seed * 7919u + 11u;
  const Vector3d p(x, y, 0);
  if (spec.tank.floor == FloorKind::kUniform) return floor_mat.albedo;
  if (spec.tank.floor == FloorKind::kGravel) {
    // Stones ~2.5 cm with dark crevices and per-stone tone, plus fine grain.
    const double cell = 0.022;
    const auto w = detail::Worley2(x / cell, y / cell, seed);
    const double tone = 0.25 + 0.55 * detail::Unit(w.id);
    const double edge = w.d2 - w.d1;
    const double dome = std::clamp(edge / 0.35, 0.0, 1.0);
    const double grain = Fbm3(p / 0.0025, 2, seed + 3);
    return std::clamp(tone * (0.25 + 0.75 * std::sqrt(dome)) * (0.8 + 0.4 * grain), 0.0, 1.0);
  }
  // Troweled concrete: large mottling, medium blotches, fine grain and dark pits.
  const double big = Fbm3(p / 0.25, 3, seed);
  const double mid = Fbm3(p / 0.03, 3, seed + 17);
  const double fine = detail::ValueNoise3(p / 0.002, seed + 29);
  double a = 0.5 * (1 + 0.45 * (big - 0.5) + 0.6 * (mid - 0.5) + 0.25 * (fine - 0.5));
  const double pits = detail::ValueNoise3(p / 0.004, seed + 31);
  if (pits > 0.82) a *= 0.55;
  return std::clamp(a, 0.0, 1.0);
}

double Scene::Impl::WallTexture(double u, double z) const {
  if (spec.tank.floor == FloorKind::kUniform) return wall_mat.albedo;
  const uint32_t seed = spec.texture_seed * 104729u + 5u;
  const Vector3d p(u, z, 0);
  const double big = Fbm3(p / 0.3, 3, seed);
  const double mid = Fbm3(Vector3d(u / 0.02, z / 0.08, 0), 3, seed + 5);  // vertical streaks
  const double fine = detail::ValueNoise3(p / 0.003, seed + 9);
  double a = 0.55 * (1 + 0.5 * (big - 0.5) + 0.5 * (mid - 0.5) + 0.2 * (fine - 0.5));
  // A band of stains near the waterline and the bottom.
  a *= 1.0 - 0.25 * std::exp(-std::pow((z - spec.tank.water_depth + 0.05) / 0.05, 2));
  return std::clamp(a, 0.0, 1.0);
}

double Scene::Impl::Sample(const std::vector<cv::Mat>& mips, double texel, double u, double v, double footprint,
                           bool wrap_u) {
  int level = 0;
  double scale = texel;
  while (level + 1 < static_cast<int>(mips.size()) && footprint > 1.5 * scale) {
    ++level;
    scale *= 2;
  }
  const cv::Mat& m = mips[level];
  double x = u / scale - 0.5, y = v / scale - 0.5;
  const int w = m.cols, h = m.rows;
  if (wrap_u) {
    x = std::fmod(x, static_cast<double>(w));
    if (x < 0) x += w;
  }
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = x - fx, ty = y - fy;
  auto at = [&](int ix, int iy) {
    if (wrap_u) {
      ix = ((ix % w) + w) % w;
    } else {
      ix = std::clamp(ix, 0, w - 1);
    }
    iy = std::clamp(iy, 0, h - 1);
    return static_cast<double>(m.at<float>(iy, ix));
  };
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const double a = at(ix, iy) + tx * (at(ix + 1, iy) - at(ix, iy));
  const double b = at(ix, iy + 1) + tx * (at(ix + 1, iy + 1) - at(ix, iy + 1));
  return a + ty * (b - a);
}

double Scene::Impl::TankAlbedo(int part, const Vector3d& p, double footprint) const {
  const TankSpec& t = spec.tank;
  if (part == 0) {
    return Sample(floor_mips, floor_texel, p.x() - (t.center.x() - t.radius), p.y() - (t.center.y() - t.radius),
                  footprint, false);
  }
  if (part == 1) {
    const double ang = std::atan2(p.y() - t.center.y(), p.x() - t.center.x()) + kPi;
    return Sample(wall_mips, wall_texel, ang * t.radius, p.z() - t.floor_z, footprint, true);
  }
  return surface_mat.albedo;
}

double Scene::Impl::PartAlbedo(const Object& obj, const Part& part, const Vector3d& p_world, const Vector3d& n_world,
                               double footprint) const {
  const Material& m = part.mat;
  const Vector3d q = obj.obj_from_world * p_world;  // object frame
  const double w = std::max(footprint, 1e-6) * 0.5;
  switch (m.tex) {
    case Tex::kUniform:
      return m.albedo;
    case Tex::kConcrete:
    case Tex::kMetal:
    case Tex::kPaint: {
      const double n1 = Fbm3(q / (m.scale * 4), 3, m.seed);
      const double n2 = detail::ValueNoise3(q / m.scale, m.seed + 1);
      double a = m.albedo * (1 + m.contrast * (2 * n1 - 1) + 0.5 * m.contrast * (2 * n2 - 1));
      if (m.tex == Tex::kPaint) {
        // Painted bands around the body and a stencilled stripe.
        const double band = FilteredSquare(q.x() + 0.013, 0.05, w);
        a *= 0.85 + 0.15 * band;
      }
      if (m.tex == Tex::kConcrete && detail::ValueNoise3(q / 0.003, m.seed + 2) > 0.8) a *= 0.6;
      return std::clamp(a, 0.0, 1.0);
    }
    case Tex::kSteel:
      return m.albedo;
    case Tex::kFiducial: {
      const Vector3d n_obj = obj.obj_from_world.linear() * n_world;
      const double base = m.albedo * (1 + 0.1 * (2 * detail::ValueNoise3(q / 0.004, m.seed) - 1));
      if (n_obj.z() < 0.9 || q.z() < -1e-4) return base * 0.8;
      // Marker pads every 10 cm along both legs; pad 0 (the world origin) is a quartered
      // checker whose X-junction is exactly at the origin.
      const double pad = 0.04, pitch = 0.1;
      double best = 1e9;
      double cx = 0, cy = 0;
      int k_best = 0;
      const double leg = obj.spec.size > 0 ? obj.spec.size : 0.5;
      for (int axis = 0; axis < 2; ++axis) {
        const double along = axis == 0 ? q.x() : q.y();
        const int k = static_cast<int>(std::lround(along / pitch));
        if (k < 0 || k * pitch > leg - 0.1) continue;
        const double px = axis == 0 ? k * pitch : 0, py = axis == 0 ? 0 : k * pitch;
        const double dd = std::max(std::abs(q.x() - px), std::abs(q.y() - py));
        if (dd < best) {
          best = dd;
          cx = px;
          cy = py;
          k_best = k + 10 * axis;
        }
      }
      const double inside = 0.5 + 0.5 * FilteredSign(pad / 2 - best, w);  // 1 inside the pad
      const double sign = (k_best % 2 == 0) ? 1.0 : -1.0;
      const double checker = sign * FilteredSign(q.x() - cx, w) * FilteredSign(q.y() - cy, w);
      const double pad_val = 0.5 + 0.42 * checker;
      return inside * pad_val + (1 - inside) * base;
    }
    case Tex::kChessboard: {
      const ChessboardSpec& b = obj.spec.board;
      const Vector3d n_obj = obj.obj_from_world.linear() * n_world;
      if (n_obj.z() > -0.9 || q.z() > 1e-4) return 0.5;  // back and edges
      const double s = b.square;
      const bool in_x = q.x() > -s && q.x() < b.cols * s;
      const bool in_y = q.y() > -s && q.y() < b.rows * s;
      if (!in_x || !in_y) return 0.92;
      // Filtered squares; the edge of the checker area blends with the margin.
      const double cx = FilteredSquare(q.x(), s, w), cy = FilteredSquare(q.y(), s, w);
      const double ex =
          std::min(0.5 + 0.5 * FilteredSign(q.x() + s, w), 0.5 + 0.5 * FilteredSign(b.cols * s - q.x(), w));
      const double ey =
          std::min(0.5 + 0.5 * FilteredSign(q.y() + s, w), 0.5 + 0.5 * FilteredSign(b.rows * s - q.y(), w));
      const double e = ex * ey;
      const double chk = 0.5 - 0.44 * cx * cy;  // cell [0,s)x[0,s) black
      return e * chk + (1 - e) * 0.92;
    }
  }
  return m.albedo;
}

Scene::Scene(const SceneSpec& spec) : impl_(std::make_unique<Impl>()) {
  spec.Validate();
  Impl& im = *impl_;
  im.spec = spec;
  uint32_t seed = spec.texture_seed * 31u + 1u;
  for (const ObjectSpec& os : spec.objects) {
    Object obj;
    obj.spec = os;
    seed += 977u;
    switch (os.type) {
      case ObjectType::kCinderblock:
        BuildCinderblock(obj, seed);
        break;
      case ObjectType::kFiducial:
        BuildFiducial(obj, seed);
        break;
      case ObjectType::kUxo:
        BuildUxo(obj, seed);
        break;
      case ObjectType::kSphere: {
        Part p;
        p.kind = PrimKind::kSphere;
        p.a = Vector3d(os.radius > 0 ? os.radius : 0.04, 0, 0);
        p.mat = Material{Tex::kSteel, os.albedo >= 0 ? os.albedo : 0.6,     0,
                         0.01,        os.acoustic >= 0 ? os.acoustic : 1.0, seed};
        obj.parts.push_back(p);
        break;
      }
      case ObjectType::kBox:
        obj.parts.push_back(MakeBox({0, 0, os.dims.z() / 2}, os.dims,
                                    Material{Tex::kPaint, os.albedo >= 0 ? os.albedo : 0.5, 0.3, 0.01,
                                             os.acoustic >= 0 ? os.acoustic : 0.5, seed}));
        break;
      case ObjectType::kChessboard:
        BuildChessboard(obj, seed);
        break;
      case ObjectType::kPointReflector:
        obj.reflectors_obj.push_back(Vector3d::Zero());
        obj.reflector_strength = os.acoustic >= 0 ? os.acoustic : 1.0;
        break;
    }
    if (os.flat)
      for (Part& p : obj.parts) p.mat.tex = Tex::kUniform;
    // Bounding sphere in object coordinates from the parts' corners.
    Eigen::AlignedBox3d box;
    for (Part& p : obj.parts) {
      const double r = p.a.x();
      Vector3d half = Vector3d::Zero();
      switch (p.kind) {
        case PrimKind::kBox:
          half = p.a;
          break;
        case PrimKind::kCylinder:
          half = Vector3d(r, r, p.a.y());
          break;
        case PrimKind::kSphere:
          half = Vector3d(r, r, r);
          break;
        case PrimKind::kOgive:
          half = Vector3d(r, r, p.a.y());
          break;
      }
      Vector3d center = p.kind == PrimKind::kOgive ? Vector3d(0, 0, p.a.y() / 2) : Vector3d::Zero();
      if (p.kind == PrimKind::kOgive) half.z() = p.a.y() / 2;
      p.bound_center_part = center;
      p.bound_radius = (p.kind == PrimKind::kSphere ? r : half.norm()) + 1e-6;
      for (int c = 0; c < 8; ++c) {
        const Vector3d corner = center + Vector3d((c & 1) ? half.x() : -half.x(), (c & 2) ? half.y() : -half.y(),
                                                  (c & 4) ? half.z() : -half.z());
        box.extend(p.obj_from_part * corner);
      }
    }
    if (!obj.parts.empty()) {
      obj.bound_center_obj = box.center();
      obj.bound_radius = 0.5 * box.diagonal().norm() + 1e-6;
    }
    im.UpdatePose(obj, os.pose);
    im.objects.push_back(std::move(obj));
  }
  im.floor_mat = Material{Tex::kConcrete, 0.5, 0, 0, spec.tank.floor == FloorKind::kGravel ? 0.5 : 0.25, 0};
  im.wall_mat = Material{Tex::kUniform, 0.55, 0, 0, 0.2, 0};
  im.surface_mat = Material{Tex::kUniform, 0.35, 0, 0, 0.05, 0};
  if (spec.with_tank) {
    const TankSpec& t = spec.tank;
    auto bake = [](int w, int h, const auto& fn) {
      cv::Mat m(h, w, CV_32F);
      detail::ParallelFor(0, h, [&](int y) {
        float* row = m.ptr<float>(y);
        for (int x = 0; x < w; ++x) row[x] = static_cast<float>(fn(x, y));
      });
      std::vector<cv::Mat> mips{m};
      while (mips.back().cols > 64 && mips.back().rows > 64 && mips.size() < 6) {
        cv::Mat d;
        cv::pyrDown(mips.back(), d);
        mips.push_back(d);
      }
      return mips;
    };
    im.floor_texel = t.texture_resolution;
    const int nf = static_cast<int>(std::ceil(2 * t.radius / im.floor_texel));
    const double fx0 = t.center.x() - t.radius, fy0 = t.center.y() - t.radius, ft = im.floor_texel;
    im.floor_mips =
        bake(nf, nf, [&](int x, int y) { return im.FloorTexture(fx0 + (x + 0.5) * ft, fy0 + (y + 0.5) * ft); });
    im.wall_texel = 2 * t.texture_resolution;
    const int nu = static_cast<int>(std::ceil(2 * kPi * t.radius / im.wall_texel));
    const int nz = static_cast<int>(std::ceil(t.wall_height / im.wall_texel));
    const double wt = 2 * kPi * t.radius / nu;
    im.wall_texel = wt;
    im.wall_mips = bake(nu, nz, [&](int x, int y) { return im.WallTexture((x + 0.5) * wt, (y + 0.5) * wt); });
  }
  spdlog::debug("sim: scene '{}' with {} objects built", spec.name, im.objects.size());
}

Scene::~Scene() = default;

const SceneSpec& Scene::spec() const { return impl_->spec; }

bool Scene::Intersect(const Ray& ray, double t_max, Hit* hit) const {
  const Impl& im = *impl_;
  double best = t_max;
  bool found = false;
  const Vector3d& o = ray.o;
  const Vector3d& d = ray.d;
  if (im.spec.with_tank) {
    const TankSpec& t = im.spec.tank;
    // Floor and water surface (horizontal planes).
    if (std::abs(d.z()) > 1e-12) {
      const double tf = (t.floor_z - o.z()) / d.z();
      if (tf > kEps && tf < best) {
        best = tf;
        found = true;
        hit->n = Vector3d(0, 0, 1);
        hit->object = -1;
        hit->part = 0;
      }
      const double ts = (t.floor_z + t.water_depth - o.z()) / d.z();
      if (ts > kEps && ts < best) {
        best = ts;
        found = true;
        hit->n = Vector3d(0, 0, -1);
        hit->object = -1;
        hit->part = 2;
      }
    }
    // Inner wall: the far root of the vertical cylinder.
    const double ox = o.x() - t.center.x(), oy = o.y() - t.center.y();
    const double a = d.x() * d.x() + d.y() * d.y();
    if (a > 1e-15) {
      const double b = ox * d.x() + oy * d.y();
      const double c = ox * ox + oy * oy - t.radius * t.radius;
      const double disc = b * b - a * c;
      if (disc >= 0) {
        const double tw = (-b + std::sqrt(disc)) / a;
        if (tw > kEps && tw < best) {
          best = tw;
          found = true;
          hit->n = -Vector3d(ox + tw * d.x(), oy + tw * d.y(), 0) / t.radius;
          hit->object = -1;
          hit->part = 1;
        }
      }
    }
  }
  for (size_t i = 0; i < im.objects.size(); ++i) {
    const Object& obj = im.objects[i];
    if (obj.parts.empty()) continue;
    // Bounding-sphere rejection.
    const Vector3d oc = obj.bound_center - o;
    const double tc = oc.dot(d);
    const double dist2 = oc.squaredNorm() - tc * tc;
    const double r2 = obj.bound_radius * obj.bound_radius;
    if (dist2 > r2) continue;
    if (tc - std::sqrt(r2 - dist2) > best) continue;
    if (tc + obj.bound_radius < 0) continue;
    for (size_t k = 0; k < obj.parts.size(); ++k) {
      const Part& p = obj.parts[k];
      if (obj.parts.size() > 1) {
        const Vector3d pc = p.bound_center - o;
        const double ptc = pc.dot(d);
        const double pd2 = pc.squaredNorm() - ptc * ptc;
        const double pr2 = p.bound_radius * p.bound_radius;
        if (pd2 > pr2 || ptc - std::sqrt(pr2 - pd2) > best || ptc + p.bound_radius < 0) continue;
      }
      const Vector3d po = p.part_from_world * o;
      const Vector3d pd = p.part_from_world.linear() * d;
      double tt;
      Vector3d n;
      bool h = false;
      switch (p.kind) {
        case PrimKind::kBox:
          h = IntersectBox(po, pd, p.a, best, &tt, &n);
          break;
        case PrimKind::kCylinder:
          h = IntersectCylinder(po, pd, p.a.x(), p.a.y(), best, &tt, &n);
          break;
        case PrimKind::kSphere:
          h = IntersectSphere(po, pd, p.a.x(), best, &tt, &n);
          break;
        case PrimKind::kOgive:
          h = IntersectOgive(po, pd, p.a.x(), p.a.y(), best, &tt, &n);
          break;
      }
      if (h && tt < best) {
        best = tt;
        found = true;
        hit->n = p.part_from_world.linear().transpose() * n;
        hit->object = static_cast<int>(i);
        hit->part = static_cast<int>(k);
      }
    }
  }
  if (found) {
    hit->t = best;
    if (hit->n.dot(d) > 0) hit->n = -hit->n;
  }
  return found;
}

double Scene::Albedo(const Ray& ray, const Hit& hit, double footprint) const {
  const Vector3d p = ray.o + hit.t * ray.d;
  if (hit.object < 0) return impl_->TankAlbedo(hit.part, p, footprint);
  const Object& obj = impl_->objects[hit.object];
  return impl_->PartAlbedo(obj, obj.parts[hit.part], p, hit.n, footprint);
}

double Scene::Acoustic(const Ray& ray, const Hit& hit) const {
  (void)ray;
  if (hit.object < 0) {
    return hit.part == 0   ? impl_->floor_mat.acoustic
           : hit.part == 1 ? impl_->wall_mat.acoustic
                           : impl_->surface_mat.acoustic;
  }
  return impl_->objects[hit.object].parts[hit.part].mat.acoustic;
}

std::vector<PointReflector> Scene::PointReflectors() const {
  std::vector<PointReflector> out;
  for (const Object& obj : impl_->objects)
    for (const Vector3d& p : obj.reflectors_obj) out.push_back({obj.world_from_obj * p, obj.reflector_strength});
  return out;
}

void Scene::SetObjectPose(int i, const Isometry3d& world_from_object) {
  SERDP_CHECK_ARG(i >= 0 && i < static_cast<int>(impl_->objects.size()), "SetObjectPose: no object ", i);
  impl_->objects[i].spec.pose = world_from_object;
  impl_->spec.objects[i].pose = world_from_object;
  impl_->UpdatePose(impl_->objects[i], world_from_object);
}

}  // namespace serdp::sim
