#pragma once
// The analytic test-tank scene: a cylindrical tank (floor, wall, water surface) plus objects
// built from primitives (boxes, cylinders, spheres, an ogive). Rays are cast against the exact
// surfaces, so depth and sonar ranges have no tessellation error.
//
// World frame (docs/sim.md): origin at the centre of the corner marker of the L-shaped fiducial
// (on its top surface), X and Y along its two legs, Z up. The tank floor is at z = floor_z.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace serdp::sim {

// kUniform: plain floor and wall of one grey each, no texture (a CAD-like backdrop: only object
// edges carry information).
enum class FloorKind { kConcrete, kGravel, kUniform };

enum class ObjectType {
  kCinderblock,     // 0.39 x 0.19 x 0.19 m block with two vertical holes; size = length [m]
  kFiducial,        // L-shaped fiducial, corner at the world origin; size = leg length [m]
  kUxo,             // cylinder + ogive nose + four tail fins; size = body length, radius = body radius
  kSphere,          // steel sphere; radius
  kBox,             // plain box; dims = full extents [m]
  kChessboard,      // printed chessboard target (see ChessboardSpec), board frame = origin corner
  kPointReflector,  // acoustic point scatterer only (invisible to cameras); strength = acoustic
};

// A printed chessboard: inner corners (cols x rows), square size, white margin. Its board frame:
// origin at the first inner corner, x along cols, y along rows, z into the board (OpenCV-style).
struct ChessboardSpec {
  int cols = 9;
  int rows = 6;
  double square = 0.04;
  double margin = 0.03;      // white border beyond the outer squares [m]
  double thickness = 0.006;  // board thickness [m]
};

struct ObjectSpec {
  ObjectType type = ObjectType::kBox;
  // world_from_object. Objects standing on the floor have their origin at their bottom centre.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double size = 0;    // type specific (see ObjectType); 0 = type default
  double radius = 0;  // type specific; 0 = type default
  Eigen::Vector3d dims{0.1, 0.1, 0.1};
  double albedo = -1;    // optical albedo in [0,1]; <0 = type default
  double acoustic = -1;  // acoustic reflectivity; <0 = type default
  bool flat = false;     // untextured: every face one albedo (flat-shaded CAD look)
  ChessboardSpec board;  // kChessboard only
};

struct TankSpec {
  double radius = 1.0;               // inner wall radius [m]
  Eigen::Vector2d center{0.1, 0.1};  // tank axis in world XY [m]
  double floor_z = -0.02;            // floor height (fiducial legs are 2 cm thick)
  double wall_height = 1.1;          // wall top above the floor [m]
  double water_depth = 0.95;         // water surface above the floor [m]
  FloorKind floor = FloorKind::kConcrete;
  double texture_resolution = 0.001;  // baked floor/wall texel size [m]
};

struct SceneSpec {
  std::string name = "tank";
  TankSpec tank;
  std::vector<ObjectSpec> objects;
  uint32_t texture_seed = 1;  // procedural textures (independent of the noise seed)
  bool with_tank = true;      // false: only the objects, in open water (tests)
  void Validate() const;
};

// Built-in scenes: the APL freshwater tank (concrete floor, cinderblock, fiducial, UXO) and the
// Oceanography-tank variant (gravel floor, UXO, fiducial, four steel spheres).
SceneSpec DefaultTankScene();
SceneSpec DefaultGravelScene();
// CAD-like scene: flat-shaded untextured boxes and a sphere (albedo 0.2..0.85) standing within
// 0.1 m of the tank centre on a uniform grey floor (FloorKind::kUniform). Seen from the
// close gantry of ApplyScenePreset("cad") they are 0.3-0.5 m away and only their edges carry information.
SceneSpec DefaultCadScene();
// "tank" | "gravel" | "cad" | path to a scene YAML file. Throws InvalidArgument / FormatError / IoError.
SceneSpec LoadSceneSpec(const std::string& name_or_path);
// OpenCV FileStorage YAML (format in docs/sim.md).
SceneSpec ReadSceneSpec(const std::filesystem::path& path);
void WriteSceneSpec(const std::filesystem::path& path, const SceneSpec& spec);

struct Ray {
  Eigen::Vector3d o;  // origin
  Eigen::Vector3d d;  // unit direction
};

struct Hit {
  double t = 0;       // distance along the ray [m]
  Eigen::Vector3d n;  // world unit normal, facing the ray
  int object = -1;    // index into objects(), -1 for tank surfaces
  int part = 0;       // primitive within the object, or tank surface id
};

struct PointReflector {
  Eigen::Vector3d p;  // world [m]
  double strength = 1;
};

// Immutable after construction except for SetObjectPose (not concurrent with rendering).
class Scene {
 public:
  explicit Scene(const SceneSpec& spec);
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  const SceneSpec& spec() const;

  // Nearest surface along the ray with t in (1e-6, t_max). Thread-safe.
  bool Intersect(const Ray& ray, double t_max, Hit* hit) const;
  // Optical albedo at the hit point; footprint = approximate pixel size there [m] for filtering.
  double Albedo(const Ray& ray, const Hit& hit, double footprint) const;
  // Acoustic reflectivity (the albedo V_s of the sonar model).
  double Acoustic(const Ray& ray, const Hit& hit) const;
  // Acoustic point scatterers (fiducial weights, reflectors), in world coordinates.
  std::vector<PointReflector> PointReflectors() const;

  // Moves object i (calibration-target sequences).
  void SetObjectPose(int i, const Eigen::Isometry3d& world_from_object);

  // Surface samples (spacing in metres) with albedo as grey, as binary PLY with normals.
  void WritePly(const std::filesystem::path& path, double spacing = 0.005) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Helpers shared by renderers.
Eigen::Isometry3d PoseFromXyzYpr(const Eigen::Vector3d& p, double yaw_deg, double pitch_deg = 0, double roll_deg = 0);

}  // namespace serdp::sim
