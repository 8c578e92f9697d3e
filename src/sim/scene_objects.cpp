// The object builders (cinderblock, fiducial, UXO, chessboard) and the scene specs.
#include <cmath>

#include "core/error.h"
#include "scene_parts.h"

namespace serdp::sim {
namespace scene_detail {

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

}  // namespace scene_detail

using namespace scene_detail;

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

SceneSpec DefaultCadScene() {
  SceneSpec s;
  s.name = "cad";
  s.tank.floor = FloorKind::kUniform;
  const Eigen::Vector2d c = s.tank.center;
  const double z = s.tank.floor_z;
  // Boxes of different greys, sizes and yaws (edges in every direction) and one sphere, around
  // the tank centre; the floor is albedo 0.5.
  struct B {
    double dx, dy, yaw, albedo;
    Eigen::Vector3d dims;
  };
  for (const B& b : {B{0.0, 0.0, 20, 0.85, {0.07, 0.05, 0.05}}, B{0.075, -0.045, -35, 0.2, {0.04, 0.08, 0.03}},
                     B{-0.06, 0.045, 10, 0.7, {0.04, 0.04, 0.09}}, B{0.05, 0.075, 55, 0.3, {0.05, 0.03, 0.07}},
                     B{-0.085, -0.04, -70, 0.8, {0.03, 0.06, 0.02}}}) {
    ObjectSpec o;
    o.type = ObjectType::kBox;
    o.flat = true;
    o.albedo = b.albedo;
    o.dims = b.dims;
    o.pose = PoseFromXyzYpr({c.x() + b.dx, c.y() + b.dy, z}, b.yaw);
    s.objects.push_back(o);
  }
  ObjectSpec sp;
  sp.type = ObjectType::kSphere;
  sp.flat = true;
  sp.radius = 0.03;
  sp.albedo = 0.3;
  sp.pose = PoseFromXyzYpr({c.x() - 0.015, c.y() - 0.085, z + 0.03}, 0);
  s.objects.push_back(sp);
  return s;
}

}  // namespace serdp::sim
