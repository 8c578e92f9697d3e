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
#include "sim/texture.h"

namespace serdp::sim {
namespace {

using detail::Fbm3;
using detail::FilteredSign;
using detail::FilteredSquare;
using Eigen::Isometry3d;
using Eigen::Vector3d;

constexpr double kEps = 1e-6;
constexpr double kPi = 3.14159265358979323846;

enum class PrimKind { kBox, kCylinder, kSphere, kOgive };

enum class Tex { kUniform, kConcrete, kMetal, kPaint, kFiducial, kChessboard, kSteel };

struct Material {
  Tex tex = Tex::kUniform;
  double albedo = 0.5;
  double contrast = 0.2;
  double scale = 0.02;
  double acoustic = 0.3;
  uint32_t seed = 0;
};

struct Part {
  PrimKind kind = PrimKind::kBox;
  Vector3d a{0, 0, 0};  // box: half extents; cylinder: (r, half height, -); sphere: (r); ogive: (R, L)
  Isometry3d obj_from_part = Isometry3d::Identity();
  Isometry3d part_from_world = Isometry3d::Identity();
  Material mat;
  Vector3d bound_center_part{0, 0, 0};  // bounding sphere (part frame)
  double bound_radius = 0;
  Vector3d bound_center{0, 0, 0};  // world
};

struct Object {
  ObjectSpec spec;
  std::vector<Part> parts;
  Isometry3d world_from_obj = Isometry3d::Identity();
  Isometry3d obj_from_world = Isometry3d::Identity();
  Vector3d bound_center_obj{0, 0, 0};
  double bound_radius = 0;
  Vector3d bound_center{0, 0, 0};  // world
  std::vector<Vector3d> reflectors_obj;
  double reflector_strength = 0;
};

// Intersection of a ray (in part coordinates) with a canonical primitive. Returns t and the
// outward normal in part coordinates.
bool IntersectBox(const Vector3d& o, const Vector3d& d, const Vector3d& e, double t_max, double* t, Vector3d* n) {
  double t0 = kEps, t1 = t_max;
  int axis = -1;
  double sgn = 0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (o[i] < -e[i] || o[i] > e[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double ta = (-e[i] - o[i]) * inv, tb = (e[i] - o[i]) * inv;
    double s = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1;
    }
    if (ta > t0) {
      t0 = ta;
      axis = i;
      sgn = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  *t = t0;
  *n = Vector3d::Zero();
  (*n)[axis] = sgn;
  return true;
}

bool IntersectSphere(const Vector3d& o, const Vector3d& d, double r, double t_max, double* t, Vector3d* n) {
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - c;
  if (disc < 0) return false;
  const double tt = -b - std::sqrt(disc);
  if (tt <= kEps || tt >= t_max) return false;
  *t = tt;
  *n = (o + tt * d) / r;
  return true;
}

bool IntersectCylinder(const Vector3d& o, const Vector3d& d, double r, double h, double t_max, double* t, Vector3d* n) {
  double best = t_max;
  bool hit = false;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-15) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double tt = (-b - std::sqrt(disc)) / a;
      if (tt > kEps && tt < best) {
        const double z = o.z() + tt * d.z();
        if (z >= -h && z <= h) {
          best = tt;
          hit = true;
          *n = Vector3d((o.x() + tt * d.x()) / r, (o.y() + tt * d.y()) / r, 0);
        }
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    for (double zc : {-h, h}) {
      const double tt = (zc - o.z()) / d.z();
      if (tt > kEps && tt < best) {
        const double x = o.x() + tt * d.x(), y = o.y() + tt * d.y();
        if (x * x + y * y <= r * r && (zc > 0 ? o.z() > h : o.z() < -h)) {
          best = tt;
          hit = true;
          *n = Vector3d(0, 0, zc > 0 ? 1 : -1);
        }
      }
    }
  }
  if (hit) *t = best;
  return hit;
}

// Tangent ogive of base radius R and length L on z in [0, L]: the solid of revolution of a
// circular arc of radius rho centred at (R - rho, 0) in the (r, z) half-plane. Sphere tracing
// inside the bounding cylinder; the SDF max(disc, -z) is a lower bound, so steps are safe.
bool IntersectOgive(const Vector3d& o, const Vector3d& d, double R, double L, double t_max, double* t, Vector3d* n) {
  const double rho = (R * R + L * L) / (2 * R);
  const double c = R - rho;  // negative
  // Bounding cylinder z in [0, L], radius R (shifted to the canonical centred cylinder).
  const Vector3d oc = o - Vector3d(0, 0, L / 2);
  double t_enter;
  Vector3d n_dummy;
  const bool inside_bound = oc.z() >= -L / 2 && oc.z() <= L / 2 && o.x() * o.x() + o.y() * o.y() <= R * R;
  if (inside_bound) {
    t_enter = kEps;
  } else if (!IntersectCylinder(oc, d, R, L / 2, t_max, &t_enter, &n_dummy)) {
    return false;
  }
  auto sdf = [&](const Vector3d& p) {
    const double r = std::hypot(p.x(), p.y());
    const double disc = std::hypot(r - c, p.z()) - rho;
    return std::max(disc, -p.z());
  };
  double tt = t_enter;
  const double t_exit = std::min(t_max, t_enter + 2 * std::hypot(2 * R, L));
  for (int i = 0; i < 96 && tt < t_exit; ++i) {
    const Vector3d p = o + tt * d;
    const double s = sdf(p);
    if (s < 2e-6) {
      if (-p.z() >= std::hypot(std::hypot(p.x(), p.y()) - c, p.z()) - rho) {
        *n = Vector3d(0, 0, -1);
      } else {
        const double r = std::max(std::hypot(p.x(), p.y()), 1e-12);
        const double k = (r - c) / r;
        *n = Vector3d(k * p.x(), k * p.y(), p.z()).normalized();
      }
      *t = tt;
      return true;
    }
    tt += std::max(s, 1e-6);
  }
  return false;
}

bool InsidePart(const Part& part, const Vector3d& p_world, double tol) {
  const Vector3d p = part.part_from_world * p_world;
  switch (part.kind) {
    case PrimKind::kBox:
      return (p.array().abs() < part.a.array() - tol).all();
    case PrimKind::kCylinder:
      return std::hypot(p.x(), p.y()) < part.a.x() - tol && std::abs(p.z()) < part.a.y() - tol;
    case PrimKind::kSphere:
      return p.norm() < part.a.x() - tol;
    case PrimKind::kOgive: {
      const double R = part.a.x(), L = part.a.y();
      const double rho = (R * R + L * L) / (2 * R);
      return p.z() > tol && std::hypot(std::hypot(p.x(), p.y()) - (R - rho), p.z()) < rho - tol;
    }
  }
  return false;
}

Part MakeBox(const Vector3d& center, const Vector3d& full, const Material& m,
             const Eigen::Matrix3d& rot = Eigen::Matrix3d::Identity()) {
  Part p;
  p.kind = PrimKind::kBox;
  p.a = full / 2;
  p.obj_from_part.linear() = rot;
  p.obj_from_part.translation() = center;
  p.mat = m;
  return p;
}

// Cylinder along the object's axis given by rot's z column.
Part MakeCylinder(const Vector3d& center, double r, double length, const Material& m,
                  const Eigen::Matrix3d& rot = Eigen::Matrix3d::Identity()) {
  Part p;
  p.kind = PrimKind::kCylinder;
  p.a = Vector3d(r, length / 2, 0);
  p.obj_from_part.linear() = rot;
  p.obj_from_part.translation() = center;
  p.mat = m;
  return p;
}

Eigen::Matrix3d ZToX() {
  // Part z axis -> object x axis (for horizontal cylinders/ogives along x).
  Eigen::Matrix3d r;
  r << 0, 0, 1, 0, 1, 0, -1, 0, 0;
  return r;
}

void BuildCinderblock(Object& obj, uint32_t seed) {
  const double len = obj.spec.size > 0 ? obj.spec.size : 0.39;
  const double k = len / 0.39;
  const double w = 0.19 * k, h = 0.19 * k, shell = 0.03 * k;
  Material m{Tex::kConcrete, obj.spec.albedo >= 0 ? obj.spec.albedo : 0.55, 0.35, 0.006, 0, seed};
  m.acoustic = obj.spec.acoustic >= 0 ? obj.spec.acoustic : 0.7;
  // Two long side walls and three webs leave two vertical holes.
  for (double s : {-1.0, 1.0}) obj.parts.push_back(MakeBox({0, s * (w - shell) / 2, h / 2}, {len, shell, h}, m));
  const double inner = w - 2 * shell;
  for (double x : {-(len - shell) / 2, 0.0, (len - shell) / 2})
    obj.parts.push_back(MakeBox({x, 0, h / 2}, {shell, inner, h}, m));
}

void BuildFiducial(Object& obj, uint32_t seed) {
  const double leg = obj.spec.size > 0 ? obj.spec.size : 0.5;
  const double w = 0.05, th = 0.02;
  Material m{Tex::kFiducial, obj.spec.albedo >= 0 ? obj.spec.albedo : 0.75, 0.1, 0.01, 0, seed};
  m.acoustic = obj.spec.acoustic >= 0 ? obj.spec.acoustic : 0.4;
  // Top surface at z = 0 (object frame = world frame at the corner marker centre).
  obj.parts.push_back(MakeBox({(leg - w / 2) / 2, 0, -th / 2}, {leg + w / 2, w, th}, m));
  obj.parts.push_back(MakeBox({0, (leg + w / 2) / 2, -th / 2}, {w, leg - w / 2, th}, m));
  // Lead weights at both leg ends: dark, strong acoustic reflectors.
  Material mw{Tex::kMetal, 0.2, 0.25, 0.004, 1.0, seed + 7};
  const double wr = 0.03, wh = 0.03;
  for (const Vector3d& c : {Vector3d(leg - 0.05, 0, wh / 2), Vector3d(0, leg - 0.05, wh / 2)}) {
    obj.parts.push_back(MakeCylinder(c, wr, wh, mw));
    obj.reflectors_obj.push_back(c + Vector3d(0, 0, wh / 2));
  }
  obj.reflector_strength = 0.5;
}

void BuildUxo(Object& obj, uint32_t seed) {
  const double len = obj.spec.size > 0 ? obj.spec.size : 0.30;
  const double r = obj.spec.radius > 0 ? obj.spec.radius : 0.05;
  Material m{Tex::kPaint, obj.spec.albedo >= 0 ? obj.spec.albedo : 0.45, 0.3, 0.02, 0, seed};
  m.acoustic = obj.spec.acoustic >= 0 ? obj.spec.acoustic : 0.9;
  // Lying on the floor, axis along object x, nose towards +x.
  obj.parts.push_back(MakeCylinder({0, 0, r}, r, len, m, ZToX()));
  Part nose;
  nose.kind = PrimKind::kOgive;
  nose.a = Vector3d(r, 2.4 * r, 0);
  nose.obj_from_part.linear() = ZToX();
  nose.obj_from_part.translation() = Vector3d(len / 2, 0, r);
  nose.mat = m;
  obj.parts.push_back(nose);
  // Four fins in an x pattern so the lower ones clear the floor.
  Material mf = m;
  mf.albedo *= 0.8;
  const double fin_len = 1.6 * r, fin_out = 0.3 * r, fin_th = 0.004;
  for (int i = 0; i < 4; ++i) {
    const double a = kPi / 4 + i * kPi / 2;
    Eigen::Matrix3d rot = Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix();
    const Vector3d c = Vector3d(-len / 2 + fin_len / 2 - 0.01, 0, r) + rot * Vector3d(0, 0, r + fin_out / 2 - 0.002);
    obj.parts.push_back(MakeBox(c, {fin_len, fin_th, fin_out + 0.004}, mf, rot));
  }
}

void BuildChessboard(Object& obj, uint32_t seed) {
  const ChessboardSpec& b = obj.spec.board;
  Material m{Tex::kChessboard, 0.9, 0, b.square, obj.spec.acoustic >= 0 ? obj.spec.acoustic : 0.5, seed};
  const double wx = (b.cols + 1) * b.square + 2 * b.margin;
  const double wy = (b.rows + 1) * b.square + 2 * b.margin;
  obj.parts.push_back(
      MakeBox({(b.cols - 1) * b.square / 2, (b.rows - 1) * b.square / 2, b.thickness / 2}, {wx, wy, b.thickness}, m));
  obj.reflectors_obj.push_back(Vector3d::Zero());
  obj.reflector_strength = 4.0;
}

}  // namespace

Isometry3d PoseFromXyzYpr(const Vector3d& p, double yaw_deg, double pitch_deg, double roll_deg) {
  Isometry3d t = Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw_deg * kPi / 180, Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch_deg * kPi / 180, Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll_deg * kPi / 180, Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = p;
  return t;
}

void SceneSpec::Validate() const {
  SERDP_CHECK_ARG(tank.radius > 0.1 && tank.radius < 50, "tank radius must be in (0.1, 50) m, got ", tank.radius);
  SERDP_CHECK_ARG(tank.water_depth > 0 && tank.water_depth <= tank.wall_height,
                  "tank water_depth must be in (0, wall_height], got ", tank.water_depth);
  SERDP_CHECK_ARG(tank.texture_resolution >= 2e-4 && tank.texture_resolution <= 0.05,
                  "tank texture_resolution must be in [0.0002, 0.05] m, got ", tank.texture_resolution);
  for (size_t i = 0; i < objects.size(); ++i) {
    const ObjectSpec& o = objects[i];
    SERDP_CHECK_ARG(o.size >= 0 && o.radius >= 0, "object ", i, ": size/radius must be >= 0");
    if (o.type == ObjectType::kBox) SERDP_CHECK_ARG((o.dims.array() > 0).all(), "object ", i, ": box dims must be > 0");
    if (o.type == ObjectType::kChessboard)
      SERDP_CHECK_ARG(o.board.cols >= 2 && o.board.rows >= 2 && o.board.square > 0, "object ", i,
                      ": chessboard needs cols,rows >= 2 and square > 0");
  }
}

SceneSpec DefaultTankScene() {
  SceneSpec s;
  s.name = "tank";
  ObjectSpec fid;
  fid.type = ObjectType::kFiducial;
  s.objects.push_back(fid);
  ObjectSpec block;
  block.type = ObjectType::kCinderblock;
  block.pose = PoseFromXyzYpr({0.30, 0.32, s.tank.floor_z}, 25);
  s.objects.push_back(block);
  ObjectSpec uxo;
  uxo.type = ObjectType::kUxo;
  uxo.pose = PoseFromXyzYpr({-0.22, 0.30, s.tank.floor_z}, -60);
  s.objects.push_back(uxo);
  return s;
}

SceneSpec DefaultGravelScene() {
  SceneSpec s;
  s.name = "gravel";
  s.tank.floor = FloorKind::kGravel;
  s.tank.radius = 1.1;
  ObjectSpec fid;
  fid.type = ObjectType::kFiducial;
  s.objects.push_back(fid);
  ObjectSpec uxo;
  uxo.type = ObjectType::kUxo;
  uxo.size = 0.36;
  uxo.radius = 0.06;
  uxo.pose = PoseFromXyzYpr({0.15, 0.25, s.tank.floor_z}, 35);
  s.objects.push_back(uxo);
  for (const auto& c : {Eigen::Vector2d(-0.45, -0.35), Eigen::Vector2d(0.65, -0.35), Eigen::Vector2d(-0.45, 0.65),
                        Eigen::Vector2d(0.65, 0.65)}) {
    ObjectSpec sp;
    sp.type = ObjectType::kSphere;
    sp.radius = 0.04;
    sp.albedo = 0.8;
    sp.pose = PoseFromXyzYpr({c.x(), c.y(), s.tank.floor_z + 0.04}, 0);
    s.objects.push_back(sp);
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
struct Scene::Impl {
  SceneSpec spec;
  std::vector<Object> objects;
  // Baked tank textures (mip pyramids) for speed.
  std::vector<cv::Mat> floor_mips, wall_mips;
  double floor_texel = 0, wall_texel = 0;
  Material floor_mat, wall_mat, surface_mat;

  void UpdatePose(Object& obj, const Isometry3d& world_from_obj) {
    obj.world_from_obj = world_from_obj;
    obj.obj_from_world = world_from_obj.inverse();
    for (Part& p : obj.parts) {
      const Isometry3d world_from_part = world_from_obj * p.obj_from_part;
      p.part_from_world = world_from_part.inverse();
      p.bound_center = world_from_part * p.bound_center_part;
    }
    obj.bound_center = world_from_obj * obj.bound_center_obj;
  }

  double FloorTexture(double x, double y) const;
  double WallTexture(double u, double z) const;
  static double Sample(const std::vector<cv::Mat>& mips, double texel, double u, double v, double footprint,
                       bool wrap_u);
  double PartAlbedo(const Object& obj, const Part& part, const Vector3d& p_world, const Vector3d& n_world,
                    double footprint) const;
  double TankAlbedo(int part, const Vector3d& p, double footprint) const;
};

double Scene::Impl::FloorTexture(double x, double y) const {
  const uint32_t seed = spec.texture_seed * 7919u + 11u;
  const Vector3d p(x, y, 0);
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

// ---------------------------------------------------------------------------------------------
namespace {
struct PlyPoint {
  float x, y, z, nx, ny, nz;
  uint8_t r, g, b;
};
}  // namespace

void Scene::WritePly(const std::filesystem::path& path, double spacing) const {
  SERDP_CHECK_ARG(spacing > 1e-4, "PLY spacing must be > 0.1 mm, got ", spacing);
  const Impl& im = *impl_;
  std::vector<PlyPoint> pts;
  auto add = [&](const Vector3d& p, const Vector3d& n, double albedo) {
    const auto g = static_cast<uint8_t>(std::clamp(albedo, 0.0, 1.0) * 255 + 0.5);
    pts.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                   static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z()), g, g, g});
  };
  auto inside_any = [&](const Vector3d& p, int skip_obj, int skip_part) {
    for (size_t i = 0; i < im.objects.size(); ++i)
      for (size_t k = 0; k < im.objects[i].parts.size(); ++k) {
        if (static_cast<int>(i) == skip_obj && static_cast<int>(k) == skip_part) continue;
        if (InsidePart(im.objects[i].parts[k], p, 1e-4)) return true;
      }
    return false;
  };
  if (im.spec.with_tank) {
    const TankSpec& t = im.spec.tank;
    const double s = 2 * spacing;
    for (double x = t.center.x() - t.radius; x <= t.center.x() + t.radius; x += s)
      for (double y = t.center.y() - t.radius; y <= t.center.y() + t.radius; y += s) {
        if (std::hypot(x - t.center.x(), y - t.center.y()) > t.radius) continue;
        const Vector3d p(x, y, t.floor_z);
        if (inside_any(p + Vector3d(0, 0, 1e-3), -2, -2)) continue;
        add(p, Vector3d::UnitZ(), im.TankAlbedo(0, p, s));
      }
    const int nu = static_cast<int>(2 * kPi * t.radius / s);
    for (int i = 0; i < nu; ++i) {
      const double ang = 2 * kPi * i / nu - kPi;
      const Vector3d dir(std::cos(ang), std::sin(ang), 0);
      for (double z = t.floor_z; z <= t.floor_z + t.water_depth; z += s) {
        const Vector3d p = Vector3d(t.center.x(), t.center.y(), z) + t.radius * dir;
        add(p, -dir, im.TankAlbedo(1, p, s));
      }
    }
  }
  for (size_t i = 0; i < im.objects.size(); ++i) {
    const Object& obj = im.objects[i];
    for (size_t k = 0; k < obj.parts.size(); ++k) {
      const Part& part = obj.parts[k];
      const Isometry3d world_from_part = part.part_from_world.inverse();
      std::vector<std::pair<Vector3d, Vector3d>> local;  // point, normal in part frame
      const Vector3d a = part.a;
      switch (part.kind) {
        case PrimKind::kBox:
          for (int ax = 0; ax < 3; ++ax)
            for (double sg : {-1.0, 1.0}) {
              const int u = (ax + 1) % 3, v = (ax + 2) % 3;
              for (double pu = -a[u]; pu <= a[u] + 1e-9; pu += spacing)
                for (double pv = -a[v]; pv <= a[v] + 1e-9; pv += spacing) {
                  Vector3d p, n = Vector3d::Zero();
                  p[ax] = sg * a[ax];
                  p[u] = pu;
                  p[v] = pv;
                  n[ax] = sg;
                  local.emplace_back(p, n);
                }
            }
          break;
        case PrimKind::kCylinder: {
          const double r = a.x(), h = a.y();
          const int na = std::max(8, static_cast<int>(2 * kPi * r / spacing));
          for (int j = 0; j < na; ++j) {
            const double ang = 2 * kPi * j / na;
            const Vector3d n(std::cos(ang), std::sin(ang), 0);
            for (double z = -h; z <= h + 1e-9; z += spacing) local.emplace_back(Vector3d(r * n.x(), r * n.y(), z), n);
            for (double rr = spacing / 2; rr < r; rr += spacing)
              for (double sg : {-1.0, 1.0})
                local.emplace_back(Vector3d(rr * n.x(), rr * n.y(), sg * h), Vector3d(0, 0, sg));
          }
          break;
        }
        case PrimKind::kSphere: {
          const double r = a.x();
          const int nl = std::max(4, static_cast<int>(kPi * r / spacing));
          for (int j = 0; j <= nl; ++j) {
            const double el = -kPi / 2 + kPi * j / nl;
            const int na = std::max(1, static_cast<int>(2 * kPi * r * std::cos(el) / spacing));
            for (int m = 0; m < na; ++m) {
              const double az = 2 * kPi * m / na;
              const Vector3d n(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
              local.emplace_back(r * n, n);
            }
          }
          break;
        }
        case PrimKind::kOgive: {
          const double R = a.x(), L = a.y(), rho = (R * R + L * L) / (2 * R), c = R - rho;
          for (double z = 0; z < L; z += spacing) {
            const double r = std::sqrt(rho * rho - z * z) + c;
            const int na = std::max(4, static_cast<int>(2 * kPi * r / spacing));
            for (int m = 0; m < na; ++m) {
              const double az = 2 * kPi * m / na;
              const double kk = (r - c) / r;
              const Vector3d p(r * std::cos(az), r * std::sin(az), z);
              local.emplace_back(p, Vector3d(kk * p.x(), kk * p.y(), z).normalized());
            }
          }
          break;
        }
      }
      for (const auto& [pl, nl] : local) {
        const Vector3d p = world_from_part * pl;
        const Vector3d n = world_from_part.linear() * nl;
        if (inside_any(p, static_cast<int>(i), static_cast<int>(k))) continue;
        if (im.spec.with_tank && p.z() < im.spec.tank.floor_z - 1e-6) continue;
        add(p, n, im.PartAlbedo(obj, part, p, n, spacing));
      }
    }
  }
  std::ofstream f(path, std::ios::binary);
  SERDP_CHECK_THROW(f.good(), CantCreateError, "cannot create ", path.string());
  f << "ply\nformat binary_little_endian 1.0\ncomment serdp sim scene '" << im.spec.name << "'\nelement vertex "
    << pts.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float "
       "nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (const PlyPoint& p : pts) {
    char buf[27];
    std::memcpy(buf, &p.x, 24);
    buf[24] = static_cast<char>(p.r);
    buf[25] = static_cast<char>(p.g);
    buf[26] = static_cast<char>(p.b);
    f.write(buf, 27);
  }
  SERDP_CHECK_THROW(f.good(), WriteError, "write failed: ", path.string());
}

}  // namespace serdp::sim
