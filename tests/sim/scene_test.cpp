// Scene description files, ray casting of the primitives and the PLY export.
#include "sim/scene.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "sim/motion.h"
#include "sim/sensor_head.h"
#include "test_util.h"

namespace serdp::sim {
namespace {

TEST(SimScene, YamlRoundTrip) {
  SceneSpec s = DefaultGravelScene();
  s.objects[1].pose = PoseFromXyzYpr({0.1, -0.2, 0.0}, 33, 4, -5);
  const auto path = test::TempDir("yaml") / "scene.yaml";
  WriteSceneSpec(path, s);
  const SceneSpec r = ReadSceneSpec(path);
  EXPECT_EQ(r.name, "gravel");
  EXPECT_EQ(r.tank.floor, FloorKind::kGravel);
  EXPECT_DOUBLE_EQ(r.tank.radius, s.tank.radius);
  ASSERT_EQ(r.objects.size(), s.objects.size());
  for (size_t i = 0; i < s.objects.size(); ++i) {
    EXPECT_EQ(r.objects[i].type, s.objects[i].type);
    EXPECT_LT((r.objects[i].pose.matrix() - s.objects[i].pose.matrix()).norm(), 1e-9) << i;
    EXPECT_DOUBLE_EQ(r.objects[i].radius, s.objects[i].radius);
  }
}

TEST(SimScene, BadFilesThrowWithContext) {
  const auto dir = test::TempDir("bad");
  std::ofstream(dir / "a.yaml") << "%YAML:1.0\nobjects:\n  - { type: teapot }\n";
  try {
    ReadSceneSpec(dir / "a.yaml");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("teapot"), std::string::npos);
  }
  std::ofstream(dir / "b.yaml") << "%YAML:1.0\ntank:\n  radius: -3\n";
  EXPECT_THROW(ReadSceneSpec(dir / "b.yaml"), FormatError);
  EXPECT_THROW(ReadSceneSpec(dir / "missing.yaml"), IoError);
  EXPECT_THROW(LoadSceneSpec("nope"), IoError);
}

TEST(SimScene, RaysHitTheAnalyticSurfaces) {
  SceneSpec s = DefaultTankScene();
  s.tank.texture_resolution = 0.005;
  Scene scene(s);
  Hit h;
  // Straight down onto the fiducial's corner marker (top surface at z = 0).
  ASSERT_TRUE(scene.Intersect({{0, 0, 0.5}, {0, 0, -1}}, 10, &h));
  EXPECT_NEAR(h.t, 0.5, 1e-9);
  EXPECT_EQ(h.object, 0);
  EXPECT_NEAR(h.n.z(), 1, 1e-12);
  // Down into a cinderblock hole reaches the floor; onto its web, the top at floor + 0.19.
  const Eigen::Isometry3d& block = s.objects[1].pose;
  const Eigen::Vector3d hole = block * Eigen::Vector3d(0.09, 0, 0.5);
  ASSERT_TRUE(scene.Intersect({hole, {0, 0, -1}}, 10, &h));
  EXPECT_NEAR(h.t, 0.5, 1e-9);
  EXPECT_EQ(h.object, -1);
  const Eigen::Vector3d web = block * Eigen::Vector3d(0, 0, 0.5);
  ASSERT_TRUE(scene.Intersect({web, {0, 0, -1}}, 10, &h));
  EXPECT_NEAR(h.t, 0.5 - 0.19, 1e-9);
  EXPECT_EQ(h.object, 1);
  // Horizontal ray from the tank centre hits the wall at the radius.
  const Eigen::Vector3d c(s.tank.center.x(), s.tank.center.y(), 0.6);
  ASSERT_TRUE(scene.Intersect({c, {0, 1, 0}}, 10, &h));
  EXPECT_NEAR(h.t, s.tank.radius, 1e-9);
  // Along the UXO axis from the front: the ogive tip.
  const Eigen::Isometry3d& uxo = s.objects[2].pose;
  const Eigen::Vector3d axis_front = uxo * Eigen::Vector3d(0.5, 0, 0.05);
  const Eigen::Vector3d dir = uxo.linear() * Eigen::Vector3d(-1, 0, 0);
  ASSERT_TRUE(scene.Intersect({axis_front, dir}, 10, &h));
  EXPECT_EQ(h.object, 2);
  EXPECT_NEAR(h.t, 0.5 - (0.15 + 2.4 * 0.05), 1e-4);
}

TEST(SimScene, PlyHasHeaderAndPoints) {
  SceneSpec s = DefaultTankScene();
  s.tank.texture_resolution = 0.005;
  Scene scene(s);
  const auto path = test::TempDir("ply") / "scene.ply";
  scene.WritePly(path, 0.01);
  std::ifstream f(path, std::ios::binary);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "ply");
  std::getline(f, line);
  EXPECT_EQ(line, "format binary_little_endian 1.0");
  size_t n = 0;
  while (std::getline(f, line) && line != "end_header")
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
  EXPECT_GT(n, 10000u);
  const auto header_end = f.tellg();
  f.seekg(0, std::ios::end);
  EXPECT_EQ(static_cast<size_t>(f.tellg() - header_end), n * 27);
}


// The cad scene: flat-shaded objects on a uniform floor, 0.3-0.5 m from its close orbit.
TEST(SimScene, CadSceneIsFlatAndNearFromItsOrbit) {
  const SceneSpec s = LoadSceneSpec("cad");
  EXPECT_EQ(s.name, "cad");
  EXPECT_EQ(s.tank.floor, FloorKind::kUniform);
  ASSERT_GE(s.objects.size(), 4u);
  for (const ObjectSpec& o : s.objects) EXPECT_TRUE(o.flat);
  // Round trip keeps the uniform floor and the flat flag.
  const auto path = test::TempDir("cad") / "scene.yaml";
  WriteSceneSpec(path, s);
  const SceneSpec r = ReadSceneSpec(path);
  EXPECT_EQ(r.tank.floor, FloorKind::kUniform);
  ASSERT_EQ(r.objects.size(), s.objects.size());
  for (const ObjectSpec& o : r.objects) EXPECT_TRUE(o.flat);
  Scene scene(s);
  // Albedo is one value per face and one for the whole floor: no texture anywhere.
  Hit h;
  const Eigen::Vector3d top = s.objects[0].pose * Eigen::Vector3d(0, 0, 0.3);
  double a0 = -1;
  for (double dx : {-0.02, 0.0, 0.017}) {
    const Ray ray{top + Eigen::Vector3d(dx, 0.01, 0), {0, 0, -1}};
    ASSERT_TRUE(scene.Intersect(ray, 1, &h));
    EXPECT_EQ(h.object, 0);
    const double a = scene.Albedo(ray, h, 1e-4);
    if (a0 < 0) a0 = a;
    EXPECT_DOUBLE_EQ(a, a0);
  }
  EXPECT_DOUBLE_EQ(a0, s.objects[0].albedo);
  double f0 = -1;
  for (double x : {-0.6, 0.5, 0.8}) {
    const Ray ray{{x, -0.5, 0.5}, {0, 0, -1}};
    ASSERT_TRUE(scene.Intersect(ray, 2, &h));
    EXPECT_EQ(h.object, -1);
    const double a = scene.Albedo(ray, h, 1e-4);
    if (f0 < 0) f0 = a;
    EXPECT_DOUBLE_EQ(a, f0);
  }
  // From the preset's close gantry (arm 0.3 m, head 0.25 m), the objects' centres are 0.3-0.5 m
  // from the camera at any arm angle.
  SensorHeadOptions head;
  ApplyScenePreset("cad", &head);
  for (double yaw : {-110.0, -50.0, 10.0}) {
    GantryOptions g = head.gantry;
    g.arm_yaw_start_deg = g.arm_yaw_end_deg = yaw;
    g.head_yaw_sweep_deg = 0;
    const Eigen::Vector3d cam = GantryMotion(g).WorldFromHead(0).translation();
    for (const ObjectSpec& o : s.objects) {
      const Eigen::Vector3d c = o.pose * Eigen::Vector3d(0, 0, o.type == ObjectType::kBox ? o.dims.z() / 2 : 0);
      EXPECT_GT((c - cam).norm(), 0.28) << yaw;
      EXPECT_LT((c - cam).norm(), 0.52) << yaw;
    }
  }
}

}  // namespace
}  // namespace serdp::sim
