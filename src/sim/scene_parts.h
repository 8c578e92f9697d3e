#pragma once
// Internals of sim::Scene shared by its files (private to the library):
//   scene_primitives.cpp  ray/primitive intersection and inside tests, part makers
//   scene_objects.cpp     the object builders (cinderblock, fiducial, UXO, chessboard), scene specs
//   scene.cpp             Scene itself: textures, albedo, ray casting
//   scene_ply.cpp         surface samples written as PLY (core/ply.h)
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "sim/scene.h"

namespace serdp::sim::scene_detail {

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
bool IntersectBox(const Vector3d& o, const Vector3d& d, const Vector3d& e, double t_max, double* t, Vector3d* n);
bool IntersectSphere(const Vector3d& o, const Vector3d& d, double r, double t_max, double* t, Vector3d* n);
bool IntersectCylinder(const Vector3d& o, const Vector3d& d, double r, double h, double t_max, double* t, Vector3d* n);
bool IntersectOgive(const Vector3d& o, const Vector3d& d, double R, double L, double t_max, double* t, Vector3d* n);
// Whether a world point lies inside a part (by more than tol).
bool InsidePart(const Part& part, const Vector3d& p_world, double tol);
Part MakeBox(const Vector3d& center, const Vector3d& full, const Material& m,
             const Eigen::Matrix3d& rot = Eigen::Matrix3d::Identity());
// Cylinder along the object's axis given by rot's z column.
Part MakeCylinder(const Vector3d& center, double r, double length, const Material& m,
                  const Eigen::Matrix3d& rot = Eigen::Matrix3d::Identity());

// Object builders: the parts, materials and reflectors of each object type.
void BuildCinderblock(Object& obj, uint32_t seed);
void BuildFiducial(Object& obj, uint32_t seed);
void BuildUxo(Object& obj, uint32_t seed);
void BuildChessboard(Object& obj, uint32_t seed);

}  // namespace serdp::sim::scene_detail

namespace serdp::sim {

struct Scene::Impl {
  using Object = scene_detail::Object;
  using Part = scene_detail::Part;
  using Material = scene_detail::Material;
  using Isometry3d = Eigen::Isometry3d;
  using Vector3d = Eigen::Vector3d;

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

}  // namespace serdp::sim
