// Scene description files: OpenCV FileStorage YAML (see docs/sim.md).
#include <opencv2/core.hpp>

#include <cmath>
#include <map>

#include "core/error.h"
#include "core/error_kinds.h"
#include "sim/scene.h"

namespace serdp::sim {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

const std::map<std::string, ObjectType>& TypeNames() {
  static const std::map<std::string, ObjectType> names{{"cinderblock", ObjectType::kCinderblock},
                                                       {"fiducial", ObjectType::kFiducial},
                                                       {"uxo", ObjectType::kUxo},
                                                       {"sphere", ObjectType::kSphere},
                                                       {"box", ObjectType::kBox},
                                                       {"chessboard", ObjectType::kChessboard},
                                                       {"reflector", ObjectType::kPointReflector}};
  return names;
}

std::string TypeName(ObjectType t) {
  for (const auto& [name, type] : TypeNames())
    if (type == t) return name;
  return "box";
}

double ReadNum(const cv::FileNode& n, const char* key, double def) {
  const cv::FileNode v = n[key];
  if (v.empty()) return def;
  if (!v.isReal() && !v.isInt()) throw FormatError(detail::Concat("scene: '", key, "' must be a number"));
  return static_cast<double>(v);
}

Eigen::Vector3d ReadVec(const cv::FileNode& n, const char* key, const Eigen::Vector3d& def, const std::string& where) {
  const cv::FileNode v = n[key];
  if (v.empty()) return def;
  if (!v.isSeq() || v.size() != 3)
    throw FormatError(detail::Concat("scene ", where, ": '", key, "' must be a list of 3 numbers"));
  return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
}

}  // namespace

SceneSpec LoadSceneSpec(const std::string& name_or_path) {
  if (name_or_path == "tank") return DefaultTankScene();
  if (name_or_path == "gravel") return DefaultGravelScene();
  if (name_or_path == "cad") return DefaultCadScene();
  return ReadSceneSpec(name_or_path);
}

SceneSpec ReadSceneSpec(const std::filesystem::path& path) {
  const std::string where = path.string();
  if (!std::filesystem::exists(path)) throw IoError("scene file not found: " + where);
  cv::FileStorage fs;
  try {
    fs.open(where, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot parse scene file " + where + ": " + e.what());
  }
  if (!fs.isOpened()) throw IoError("cannot open scene file " + where);
  SceneSpec s;
  const cv::FileNode root = fs.root();
  if (!root["name"].empty()) s.name = static_cast<std::string>(root["name"]);
  s.texture_seed = static_cast<uint32_t>(ReadNum(root, "texture_seed", s.texture_seed));
  s.with_tank = ReadNum(root, "with_tank", 1) != 0;
  const cv::FileNode tank = root["tank"];
  if (!tank.empty()) {
    TankSpec& t = s.tank;
    t.radius = ReadNum(tank, "radius", t.radius);
    const cv::FileNode c = tank["center"];
    if (!c.empty()) {
      if (!c.isSeq() || c.size() != 2) throw FormatError("scene " + where + ": tank.center must be [x, y]");
      t.center = {static_cast<double>(c[0]), static_cast<double>(c[1])};
    }
    t.floor_z = ReadNum(tank, "floor_z", t.floor_z);
    t.wall_height = ReadNum(tank, "wall_height", t.wall_height);
    t.water_depth = ReadNum(tank, "water_depth", t.water_depth);
    t.texture_resolution = ReadNum(tank, "texture_resolution", t.texture_resolution);
    if (!tank["floor"].empty()) {
      const std::string f = static_cast<std::string>(tank["floor"]);
      if (f == "concrete") {
        t.floor = FloorKind::kConcrete;
      } else if (f == "gravel") {
        t.floor = FloorKind::kGravel;
      } else if (f == "uniform") {
        t.floor = FloorKind::kUniform;
      } else {
        throw FormatError("scene " + where + ": tank.floor must be concrete, gravel or uniform, got '" + f + "'");
      }
    }
  }
  const cv::FileNode objs = root["objects"];
  if (!objs.empty()) {
    if (!objs.isSeq()) throw FormatError("scene " + where + ": 'objects' must be a list");
    int idx = 0;
    for (const cv::FileNode& n : objs) {
      const std::string w = where + " object " + std::to_string(idx++);
      if (n["type"].empty()) throw FormatError("scene " + w + ": missing 'type'");
      const std::string type = static_cast<std::string>(n["type"]);
      const auto it = TypeNames().find(type);
      if (it == TypeNames().end()) throw FormatError("scene " + w + ": unknown type '" + type + "'");
      ObjectSpec o;
      o.type = it->second;
      const Eigen::Vector3d p = ReadVec(n, "position", Eigen::Vector3d::Zero(), w);
      o.pose = PoseFromXyzYpr(p, ReadNum(n, "yaw_deg", 0), ReadNum(n, "pitch_deg", 0), ReadNum(n, "roll_deg", 0));
      o.size = ReadNum(n, "size", 0);
      o.radius = ReadNum(n, "radius", 0);
      o.dims = ReadVec(n, "dims", o.dims, w);
      o.albedo = ReadNum(n, "albedo", -1);
      o.acoustic = ReadNum(n, "acoustic", -1);
      o.flat = ReadNum(n, "flat", 0) != 0;
      o.board.cols = static_cast<int>(ReadNum(n, "cols", o.board.cols));
      o.board.rows = static_cast<int>(ReadNum(n, "rows", o.board.rows));
      o.board.square = ReadNum(n, "square", o.board.square);
      o.board.margin = ReadNum(n, "margin", o.board.margin);
      s.objects.push_back(o);
    }
  }
  try {
    s.Validate();
  } catch (const InvalidArgument& e) {
    throw FormatError("scene " + where + ": " + e.what());
  }
  return s;
}

void WriteSceneSpec(const std::filesystem::path& path, const SceneSpec& s) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw CantCreateError("cannot create " + path.string());
  fs << "name" << s.name;
  fs << "texture_seed" << static_cast<int>(s.texture_seed);
  fs << "with_tank" << (s.with_tank ? 1 : 0);
  fs << "tank"
     << "{";
  fs << "radius" << s.tank.radius;
  fs << "center"
     << "[" << s.tank.center.x() << s.tank.center.y() << "]";
  fs << "floor_z" << s.tank.floor_z << "wall_height" << s.tank.wall_height << "water_depth" << s.tank.water_depth;
  fs << "floor"
     << (s.tank.floor == FloorKind::kGravel    ? "gravel"
         : s.tank.floor == FloorKind::kUniform ? "uniform"
                                               : "concrete");
  fs << "texture_resolution" << s.tank.texture_resolution;
  fs << "}";
  fs << "objects"
     << "[";
  for (const ObjectSpec& o : s.objects) {
    const Eigen::Vector3d ypr = o.pose.linear().eulerAngles(2, 1, 0) * kRadToDeg;
    const Eigen::Vector3d p = o.pose.translation();
    fs << "{";
    fs << "type" << TypeName(o.type);
    fs << "position"
       << "[" << p.x() << p.y() << p.z() << "]";
    fs << "yaw_deg" << ypr[0] << "pitch_deg" << ypr[1] << "roll_deg" << ypr[2];
    if (o.size > 0) fs << "size" << o.size;
    if (o.radius > 0) fs << "radius" << o.radius;
    if (o.type == ObjectType::kBox)
      fs << "dims"
         << "[" << o.dims.x() << o.dims.y() << o.dims.z() << "]";
    if (o.albedo >= 0) fs << "albedo" << o.albedo;
    if (o.acoustic >= 0) fs << "acoustic" << o.acoustic;
    if (o.flat) fs << "flat" << 1;
    if (o.type == ObjectType::kChessboard)
      fs << "cols" << o.board.cols << "rows" << o.board.rows << "square" << o.board.square << "margin"
         << o.board.margin;
    fs << "}";
  }
  fs << "]";
}

}  // namespace serdp::sim
