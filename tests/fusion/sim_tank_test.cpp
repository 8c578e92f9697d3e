// Occupancy fusion in the simulated tank (sim library): the cinderblock and the UXO stand-in
// seen by the simulated M1200d (2.1 MHz, 12 deg elevation) and stereo cameras on two gantry
// orbits with ground-truth poses. Vision depth comes from serdp's stereo matcher on the
// rendered (turbid) images, not from ground truth.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <tuple>
#include <unordered_set>

#include "core/trajectory.h"
#include "fusion/pipeline.h"
#include "fusion/sonar_fusion.h"
#include "fusion/surface.h"
#include "fusion/visual_fusion.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/disparity.h"
#include "sim/camera_renderer.h"
#include "sim/dataset.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "sim/sensor_head.h"
#include "sim/sonar_renderer.h"
#include "test_util_sim.h"

namespace serdp::fusion {
namespace {

constexpr int kCinderblock = 1, kUxo = 2;  // indices in DefaultTankScene()
constexpr double kVoxel = 0.01;

struct Tank {
  sim::SceneSpec spec = sim::DefaultTankScene();
  sim::Scene scene{spec};
  std::vector<Eigen::Vector3d> all_surface;  // tank + every object
  std::vector<Eigen::Vector3d> object_surface[3];
  Eigen::AlignedBox3d object_region[3];
  Eigen::AlignedBox3d bounds;

  Tank() {
    const auto dir = test::TempDir("fusion_sim_tank");
    scene.WritePly(dir / "scene.ply", 0.004);
    all_surface = ReadPlyVertices(dir / "scene.ply");
    const double floor = spec.tank.floor_z;
    for (int obj : {kCinderblock, kUxo}) {
      sim::SceneSpec one = spec;
      one.with_tank = false;
      one.objects = {spec.objects[obj]};
      sim::Scene alone(one);
      const auto path = dir / ("object" + std::to_string(obj) + ".ply");
      alone.WritePly(path, 0.004);
      // The face resting on the floor is invisible to both sensors and merges with the floor.
      for (const auto& p : ReadPlyVertices(path))
        if (p.z() > floor + 0.015) {
          object_surface[obj].push_back(p);
          object_region[obj].extend(p);
        }
      object_region[obj].min() -= Eigen::Vector3d(0.02, 0.02, 0.0);
      object_region[obj].max() += Eigen::Vector3d::Constant(0.02);
    }
    bounds = Eigen::AlignedBox3d(Eigen::Vector3d(-0.6, -0.25, floor - 0.03), Eigen::Vector3d(0.8, 0.8, 0.35));
  }

  // Truly free: more than two voxels from every surface, above the floor, outside the objects.
  std::function<bool(const Eigen::Vector3d&)> FreePredicate(const VoxelGrid& grid) const {
    auto near = std::make_shared<std::unordered_set<VoxelKey, VoxelKeyHash>>();
    for (const auto& p : all_surface) {
      const VoxelKey k = grid.KeyOf(p);
      for (int dz = -2; dz <= 2; ++dz)
        for (int dy = -2; dy <= 2; ++dy)
          for (int dx = -2; dx <= 2; ++dx) near->insert({k.x + dx, k.y + dy, k.z + dz});
    }
    const double floor = spec.tank.floor_z;
    const Eigen::AlignedBox3d block = object_region[kCinderblock], uxo = object_region[kUxo];
    return [near, &grid, floor, block, uxo](const Eigen::Vector3d& c) {
      return c.z() > floor + 0.02 && !block.contains(c) && !uxo.contains(c) && !near->count(grid.KeyOf(c));
    };
  }
};

Tank& SharedTank() {
  static Tank tank;
  return tank;
}

sim::GantryOptions Orbit(double pitch_deg) {
  sim::GantryOptions g;
  g.arm_yaw_start_deg = -180;
  g.arm_yaw_end_deg = 180;
  g.head_pitch_deg = pitch_deg;
  g.head_yaw_sweep_deg = 0;
  g.duration = 36;
  return g;
}

Eigen::Isometry3d LeftFromSonar(const SonarExtrinsic& e) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = e.R.transpose();
  T.translation() = -e.R.transpose() * e.t;
  return T;
}

// Sonar pings along both orbits (rendered once, shared by the tests).
const std::vector<std::pair<oculus::SonarImage, Eigen::Isometry3d>>& Pings() {
  static const auto pings = [] {
    std::vector<std::pair<oculus::SonarImage, Eigen::Isometry3d>> out;
    sim::SonarOptions so;
    so.beams = 256;
    so.max_range = 2.0;
    sim::SonarRenderer renderer(SharedTank().scene, so);
    const Eigen::Isometry3d left_from_sonar = LeftFromSonar(sim::DefaultSonarExtrinsic());
    int id = 0;
    for (double pitch : {40.0, 28.0}) {
      sim::GantryMotion motion(Orbit(pitch));
      for (int i = 0; i < 48; ++i, ++id) {
        const Eigen::Isometry3d pose = motion.WorldFromHead(36.0 * i / 48) * left_from_sonar;
        const sim::SonarFrame f = renderer.Render(pose, 5, id);
        oculus::SonarImage img = f.ToSonarImage(/*eight_bit=*/true);
        img.elevation_aperture = so.ElevationApertureDeg() * M_PI / 180;
        out.emplace_back(std::move(img), pose);
      }
    }
    return out;
  }();
  return pings;
}

struct Depth {
  DepthObservation obs;
  double density = 0;
};

// Stereo depth from serdp's matcher on rendered images (turbidity c in 1/m).
std::vector<Depth> StereoDepths(double turbidity) {
  sim::StereoRigOptions rig;
  rig.width = 320;
  rig.height = 240;
  rig.dist = {0, 0, 0, 0, 0};  // already rectified: R = I, T along x
  rig.turbidity = turbidity;
  sim::StereoRenderer renderer(SharedTank().scene, rig);
  const CameraIntrinsics K = rig.Intrinsics();
  lsdslam::stereo::StereoDepthModel model;
  model.focal_px = K.fx;
  model.baseline_m = rig.baseline;
  std::vector<Depth> out;
  int id = 0;
  for (double pitch : {40.0, 28.0}) {
    sim::GantryMotion motion(Orbit(pitch));
    for (int i = 0; i < 16; ++i, ++id) {
      const sim::StereoFrame f = renderer.Render(motion, 36.0 * i / 16, 3, id);
      lsdslam::stereo::MatcherOptions mo;
      mo.max_disparity = 96;
      const auto disp = lsdslam::stereo::ComputeSerdpDisparity(f.left, f.right, mo);
      const auto inv = lsdslam::stereo::DisparityToInverseDepth(disp, model);
      Depth d;
      d.density = disp.Density();
      d.obs.width = rig.width;
      d.obs.height = rig.height;
      d.obs.fx = K.fx;
      d.obs.fy = K.fy;
      d.obs.cx = K.cx;
      d.obs.cy = K.cy;
      d.obs.world_from_camera = f.world_from_left;
      d.obs.inverse_depth.assign(inv.idepth.begin<float>(), inv.idepth.end<float>());
      d.obs.inverse_depth_variance.assign(inv.variance.begin<float>(), inv.variance.end<float>());
      out.push_back(std::move(d));
    }
  }
  return out;
}

struct Result {
  SurfaceMetrics block, uxo;
  SurfaceMetrics scene;              // every surface in the tank's bounds, floor included
  MeshMetrics block_mesh, uxo_mesh;  // with_mesh only
  double carved = 0;
  size_t carved_n = 0;
};

// Splits the fused grid's errors inside `region` by which sensor alone would call the voxel
// occupied (s = sonar log-odds, v = vision log-odds above the threshold) and by the cameras'
// coverage, to see which voxels cost the IoU.
void PrintErrorBreakdown(const char* name, const VoxelGrid& grid, const std::vector<Eigen::Vector3d>& surface,
                         const Eigen::AlignedBox3d& region) {
  VoxelSet truth, predicted;
  for (const auto& p : surface)
    if (region.contains(p)) truth.insert(grid.KeyOf(p));
  const auto near = WithinOneVoxel;
  const float thr = grid.options().occupied_threshold;
  // [category][coverage]: category 0 sonar-only, 1 vision-only, 2 both, 3 neither alone;
  // coverage 0 none, 1 vision saw free only, 2 vision saw a hit.
  size_t tp[4][3] = {}, fp[4][3] = {};
  VoxelSet vision_pred, sonar_pred;
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (!region.contains(grid.CenterOf(k))) return;
    const bool s = grid.SonarLogOdds(v) > thr, c = (v.vision_free | v.vision_occupied) && grid.VisionLogOdds(v) > thr;
    if (s) sonar_pred.insert(k);
    if (c) vision_pred.insert(k);
    if (!grid.IsOccupied(k, v)) return;
    predicted.insert(k);
    const int cat = s && !c ? 0 : c && !s ? 1 : s && c ? 2 : 3;
    const int cov = v.vision_occupied ? 2 : v.vision_free ? 1 : 0;
    (near(truth, k) ? tp : fp)[cat][cov]++;
  });
  size_t fn = 0, fn_vision_had = 0, fn_sonar_had = 0;
  for (const auto& k : truth)
    if (!near(predicted, k)) {
      ++fn;
      fn_vision_had += near(vision_pred, k);
      fn_sonar_had += near(sonar_pred, k);
    }
  std::printf("%s: FN %zu (vision alone had %zu, sonar alone %zu)\n", name, fn, fn_vision_had, fn_sonar_had);
  const char* cats[4] = {"sonar-only", "vision-only", "both", "neither"};
  for (int c = 0; c < 4; ++c)
    std::printf("  %-11s TP %5zu/%5zu/%5zu FP %5zu/%5zu/%5zu (vision coverage none/free/hit)\n", cats[c], tp[c][0],
                tp[c][1], tp[c][2], fp[c][0], fp[c][1], fp[c][2]);
}

struct FuseOptions {
  bool raw_vision = false;  // the cameras' model as they give it, however weak the depth maps (no quality weight)
  int support_passes = AcousticOptions{}.support_passes;
  bool echo_plane = AcousticOptions{}.echo_plane;
  VoxelGridOptions grid{.voxel_size = kVoxel};
  ShadowLog* shadow_log = nullptr;
  VisualOptions visual{};
};

VoxelGrid FuseGrid(bool sonar, const std::vector<Depth>* depths, double clear_density, const FuseOptions& fo) {
  Tank& tank = SharedTank();
  VoxelGridOptions go = fo.grid;
  if (fo.raw_vision) go.vision_weak_quality = go.vision_trusted_quality = 0.f;
  const VisualOptions& vo = fo.visual;
  VoxelGrid grid(go);
  AcousticOptions ao;
  ao.support_passes = fo.support_passes;
  ao.echo_plane = fo.echo_plane;
  AcousticIntegrator acoustic(grid, ao, tank.bounds);
  VisualIntegrator visual(grid, vo, tank.bounds);
  if (depths)
    for (Depth d : *depths) {
      // Turbidity signal: stereo density relative to clear water.
      d.obs.quality = static_cast<float>(std::min(1.0, d.density / std::max(clear_density, 1e-6)));
      visual.Integrate(d.obs);
    }
  visual.Finish();
  // After the depth maps: their surfaces cast the acoustic shadows.
  acoustic.SetShadowLog(fo.shadow_log);
  if (sonar)
    for (const auto& [img, pose] : Pings()) acoustic.Integrate(img, pose);
  // Elevation from consistency: the second pass, as RunPipeline does it.
  std::optional<SonarSupport> support;
  if (sonar && ao.support_passes > 0) {
    support.emplace(grid);
    grid.ClearSonar();
    acoustic.SetSupport(&*support);
    if (fo.shadow_log) fo.shadow_log->clear();
    for (const auto& [img, pose] : Pings()) acoustic.Integrate(img, pose);
  }
  return grid;
}

Result Fuse(bool sonar, const std::vector<Depth>* depths, double clear_density, bool with_mesh = false,
            bool raw_vision = false, int support_passes = AcousticOptions{}.support_passes,
            bool echo_plane = AcousticOptions{}.echo_plane) {
  Tank& tank = SharedTank();
  const VoxelGrid grid =
      FuseGrid(sonar, depths, clear_density,
               FuseOptions{.raw_vision = raw_vision, .support_passes = support_passes, .echo_plane = echo_plane});
  if (sonar && depths && std::getenv("SERDP_FUSION_BREAKDOWN")) {
    PrintErrorBreakdown("cinderblock", grid, tank.object_surface[kCinderblock], tank.object_region[kCinderblock]);
    PrintErrorBreakdown("uxo", grid, tank.object_surface[kUxo], tank.object_region[kUxo]);
  }
  Result r;
  r.block = EvaluateSurface(grid, tank.object_surface[kCinderblock], tank.object_region[kCinderblock]);
  r.uxo = EvaluateSurface(grid, tank.object_surface[kUxo], tank.object_region[kUxo]);
  r.scene = EvaluateSurface(grid, tank.all_surface, tank.bounds);
  r.carved = CarvedFraction(grid, tank.FreePredicate(grid), tank.bounds, CarveDenominator::kSeenFree, &r.carved_n);
  if (with_mesh) {
    const Mesh mesh = ExtractSurface(grid);
    r.block_mesh = EvaluateMesh(mesh, tank.object_surface[kCinderblock], tank.object_region[kCinderblock], kVoxel);
    r.uxo_mesh = EvaluateMesh(mesh, tank.object_surface[kUxo], tank.object_region[kUxo], kVoxel);
  }
  return r;
}

double MeanDensity(const std::vector<Depth>& d) {
  double s = 0;
  for (const auto& x : d) s += x.density;
  return d.empty() ? 0 : s / static_cast<double>(d.size());
}

TEST(SimTank, SonarAloneReconstructsObjectsAndCarvesFreeSpace) {
  const Result r = Fuse(true, nullptr, 1);
  std::printf("sonar only: cinderblock IoU %.3f (P %.3f R %.3f), UXO IoU %.3f (P %.3f R %.3f), carved %.4f of %zu\n",
              r.block.iou, r.block.precision, r.block.recall, r.uxo.iou, r.uxo.precision, r.uxo.recall, r.carved,
              r.carved_n);
  // Measured with the sonar's own shadow (AcousticOptions::shadow_from_sonar): carved 0.9609 of
  // 110 033, IoU 0.589 / 0.479. Before it: carved 0.9655, IoU 0.582 / 0.440 (plain log-odds sum, without the
  // known-free arc handling and the carving count: carved 0.943, IoU 0.584 / 0.449). The
  // issue's bound: carving removes > 95 % of the free space the pings saw.
  // Fourth pass: before runs of min_run_bins were required, a speckle bin 0.5 m before the
  // surface was most beams' first return and the ping carved nothing beyond it; now carved
  // 0.9970 of 233 800, IoU 0.702 / 0.669 (scene-wide in the tank's bounds: see below).
  // Sixth pass, with the echo plane (default): carved 0.9982, IoU 0.716 / 0.705.
  EXPECT_GT(r.carved_n, 200000u);
  EXPECT_GT(r.carved, 0.99);
  EXPECT_GT(r.block.iou, 0.65);
  EXPECT_GT(r.uxo.iou, 0.60);
}

// Sonar alone, two variants: scene-wide (tank bounds) and per object.
void PrintSonarScene(const char* a_name, const Result& a, const char* b_name, const Result& b) {
  std::printf(
      "sonar only, scene (tank bounds): %s IoU %.3f P %.3f R %.3f; %s IoU %.3f P %.3f R %.3f; cinderblock %.3f -> "
      "%.3f, UXO %.3f -> %.3f\n",
      a_name, a.scene.iou, a.scene.precision, a.scene.recall, b_name, b.scene.iou, b.scene.precision, b.scene.recall,
      a.block.iou, b.block.iou, a.uxo.iou, b.uxo.iou);
}

// Elevation from consistency (AcousticOptions::support_passes, off by default): scene-wide the
// second pass puts the arcs' evidence where other pings confirm it. Measured with the arcs
// spread evenly (echo_plane off), as it was built.
TEST(SimTank, SupportPassRaisesTheSonarsScenePrecision) {
  const Result one = Fuse(true, nullptr, 1, false, false, 0, false),
               two = Fuse(true, nullptr, 1, false, false, 1, false);
  PrintSonarScene("one pass", one, "two passes", two);
  EXPECT_GT(two.scene.precision, one.scene.precision + 0.03);
  EXPECT_GT(two.scene.iou, one.scene.iou + 0.02);
}

// Elevation from the echo's shape (AcousticOptions::echo_plane, sixth pass): each beam's first
// run of returns read as one plane crossing the aperture from its lower to its upper edge puts
// the floor's evidence on the floor instead of a band around it.
TEST(SimTank, EchoPlaneRaisesTheSonarsScenePrecision) {
  const Result even = Fuse(true, nullptr, 1, false, false, 0, false),
               echo = Fuse(true, nullptr, 1, false, false, 0, true);
  PrintSonarScene("arcs spread evenly", even, "echo plane", echo);
  // Measured: scene IoU 0.541 -> 0.672, precision 0.654 -> 0.763, recall 0.621 -> 0.773;
  // cinderblock 0.702 -> 0.716, UXO 0.669 -> 0.705.
  EXPECT_GT(echo.scene.precision, even.scene.precision + 0.07);
  EXPECT_GT(echo.scene.iou, even.scene.iou + 0.08);
  EXPECT_GT(echo.block.iou, even.block.iou);
  EXPECT_GT(echo.uxo.iou, even.uxo.iou + 0.02);
}

TEST(SimTank, TurbiditySweepFusedNeverWorseThanTheBetterSensor) {
  const Result sonar = Fuse(true, nullptr, 1);
  const auto clear = StereoDepths(0.0);
  const double clear_density = MeanDensity(clear);
  ASSERT_GT(clear_density, 0.05);
  for (double c : {0.0, 1.0, 2.5, 6.0}) {
    const auto depths = c == 0.0 ? clear : StereoDepths(c);
    const Result vision = Fuse(false, &depths, clear_density, c == 0.0),
                 fused = Fuse(true, &depths, clear_density, c == 0.0);
    const double v = 0.5 * (vision.block.iou + vision.uxo.iou), s = 0.5 * (sonar.block.iou + sonar.uxo.iou),
                 f = 0.5 * (fused.block.iou + fused.uxo.iou);
    std::printf(
        "turbidity %.1f /m: stereo density %.3f, mean IoU vision %.3f sonar %.3f fused %.3f (cinderblock %.3f %.3f "
        "%.3f, UXO %.3f %.3f %.3f)\n",
        c, MeanDensity(depths), v, s, f, vision.block.iou, sonar.block.iou, fused.block.iou, vision.uxo.iou,
        sonar.uxo.iou, fused.uxo.iou);
    if (c == 0.0) {
      // Measured with the sonar's own shadow: vision 0.756 / 0.907, sonar 0.589 / 0.479, fused
      // 0.847 / 0.902 (mean 0.874). Before it (docs/fusion.md): sonar 0.582 / 0.440, fused 0.852 /
      // 0.897 (mean 0.874 vs vision 0.831; 0.858 / 0.896 without the acoustic shadow). The
      // cinderblock beats either sensor by 0.10; the UXO, which these 32 views see almost whole,
      // misses vision alone by 0.010 (sonar-only voxels next to the surfaces the cameras saw).
      EXPECT_GT(f, std::max(v, s) + 0.03);
      EXPECT_GT(fused.block.iou, std::max(vision.block.iou, sonar.block.iou) + 0.07);
      // Fourth pass (speckle no longer a first return): sonar UXO 0.479 -> 0.669, fused 0.917.
      // Seventh pass (rule 5, the occluded share with its shadow check): fused 0.889 (0.865 0.912);
      // eighth (lone camera hits heard from behind): 0.888 (0.863 0.914), vision UXO 0.907.
      EXPECT_GT(fused.uxo.iou, sonar.uxo.iou + 0.2);
      EXPECT_GT(fused.uxo.iou, vision.uxo.iou - 0.02);
      // The mesh (marching tetrahedra on the same field): vertex-to-surface distance and the
      // share of the true surface with a vertex within one voxel.
      for (const auto& [name, r] : {std::pair{"vision", &vision}, std::pair{"fused", &fused}})
        std::printf(
            "  mesh %s: cinderblock median %.4f m p90 %.4f m complete %.3f, UXO median %.4f m p90 %.4f m "
            "complete %.3f\n",
            name, r->block_mesh.median_m, r->block_mesh.p90_m, r->block_mesh.completeness, r->uxo_mesh.median_m,
            r->uxo_mesh.p90_m, r->uxo_mesh.completeness);
      // Measured: vision median 6.9 / 8.2 mm, p90 12.8 / 21.1 mm, complete 0.749 / 0.837; fused
      // 7.8 / 9.5 mm, 15.8 / 31.0 mm, 0.791 / 0.864: more of the objects, a little less tight
      // (seventh pass: fused 7.9 / 9.3 mm, 15.2 / 28.8 mm, 0.800 / 0.874).
      EXPECT_GT(fused.block_mesh.completeness, vision.block_mesh.completeness + 0.03);
      EXPECT_GT(fused.uxo_mesh.completeness, vision.uxo_mesh.completeness + 0.02);
      for (const MeshMetrics& m : {fused.block_mesh, fused.uxo_mesh}) {
        EXPECT_GT(m.vertices, 1000u);
        EXPECT_LT(m.median_m, 1.2 * kVoxel);
        EXPECT_LT(m.p90_m, 4 * kVoxel);
      }
    }
    EXPECT_GE(f, std::max(v, s) - 0.03) << "turbidity " << c;
    // With the optics lost the model keeps what the sonar gives.
    if (c >= 2.5) {
      EXPECT_GT(f, 0.45);
    }
  }
}

// Never worse than the better sensor in turbid water, ground-truth poses: the cameras' weight
// falls with the per-frame quality (stereo density relative to clear water), so where their
// depth is unreliable the sonar decides. Every object and the mean, at 1.0 and 2.5 /m.
TEST(SimTank, NeverWorseThanBetterSensor) {
  const Result sonar = Fuse(true, nullptr, 1);
  const double clear_density = MeanDensity(StereoDepths(0.0));
  ASSERT_GT(clear_density, 0.05);
  for (double c : {1.0, 2.5}) {
    const auto depths = StereoDepths(c);
    // Vision alone: the cameras' raw model (weighted by its quality it would be empty here).
    const Result vision = Fuse(false, &depths, clear_density, false, true), fused = Fuse(true, &depths, clear_density);
    const double v = 0.5 * (vision.block.iou + vision.uxo.iou), s = 0.5 * (sonar.block.iou + sonar.uxo.iou),
                 f = 0.5 * (fused.block.iou + fused.uxo.iou);
    std::printf(
        "never worse, turbidity %.1f /m: mean IoU vision %.3f sonar %.3f fused %.3f (fused - max %+.4f; cinderblock "
        "%.3f %.3f %.3f, UXO %.3f %.3f %.3f)\n",
        c, v, s, f, f - std::max(v, s), vision.block.iou, sonar.block.iou, fused.block.iou, vision.uxo.iou,
        sonar.uxo.iou, fused.uxo.iou);
    // Measured: 1.0 /m vision 0.079, sonar 0.534, fused 0.534; 2.5 /m vision 0.000, sonar 0.534,
    // fused 0.534: the weak depth maps (quality < vision_weak_quality) leave the sonar decide, so
    // fused equals the sonar, never below it (before: 0.503 / 0.509 against the sonar's 0.511).
    // The target (fused >= max + 0.02) is NOT met: depth this turbid adds nothing right.
    EXPECT_GE(f, std::max(v, s)) << "turbidity " << c;
    EXPECT_GE(fused.block.iou, std::max(vision.block.iou, sonar.block.iou)) << "turbidity " << c;
    EXPECT_GE(fused.uxo.iou, std::max(vision.uxo.iou, sonar.uxo.iou)) << "turbidity " << c;
  }
}

// A serdp_sim data set of the default tank, one gantry orbit around it in 24 s (head pitch
// 40 deg; 320x240 stereo at 8 fps, 256-beam pings at 8 Hz), written once per process. Both
// sensors see the objects from every side, as in a survey around a target.
const std::filesystem::path& OrbitDataset() {
  return test::SimDataset("fusion_slam_orbit_data", [](sim::DatasetOptions& o) {
    o.head.cameras.fps = o.head.sonar_rate = 8;
    o.head.gantry = Orbit(40);
    o.head.gantry.duration = 24;
    o.frames = 192;
  });
}

// Every surface in the working volume (floor and the objects), as serdp_fuse scores scene.ply.
double SceneIou(const VoxelGrid& grid) {
  Tank& tank = SharedTank();
  return EvaluateSurface(grid, tank.all_surface, tank.bounds).iou;
}

double MeanIou(const VoxelGrid& grid) {
  Tank& tank = SharedTank();
  return 0.5 * (EvaluateSurface(grid, tank.object_surface[kCinderblock], tank.object_region[kCinderblock]).iou +
                EvaluateSurface(grid, tank.object_surface[kUxo], tank.object_region[kUxo]).iou);
}

// The whole chain with the stereo SLAM's poses: the SLAM trajectory (anchored to the ground
// truth's first pose, a gauge choice) positions every ping (interpolated) and every keyframe's
// depth. Two visual inputs: the SLAM's keyframe depth maps (the default) and the stereo
// measurement of the pair at each keyframe. Sonar alone and vision alone use the same poses
// and keyframes.
TEST(SimTank, SlamPosesFusedAgainstEitherSensor) {
  PipelineOptions o;
  o.bounds = SharedTank().bounds;
  const PipelineResult fused = RunPipeline(OrbitDataset(), o);
  ASSERT_EQ(fused.stats.pose_source, "stereo_slam");
  ASSERT_TRUE(fused.stats.aligned_to_groundtruth);
  EXPECT_EQ(fused.stats.pings_without_pose, 0);
  EXPECT_GT(fused.stats.pings_fused, 100);
  EXPECT_GT(fused.stats.depth_maps_fused, 3);
  EXPECT_EQ(fused.stats.depth_maps_from_slam, fused.stats.depth_maps_fused);
  const auto traj = test::TempDir("fusion_slam_orbit") / "slam.tum";
  WriteTumTrajectory(traj, fused.trajectory);
  PipelineOptions so = o, vo = o, fs = o, vs = o, go = o, sh = o;
  // sh: the sixth pass's rules (no rule 5, the sonar not deciding in few-occluded voxels).
  sh.grid.sonar_decides_below_occluded_share = 0.f;
  sh.grid.behind_sonar_shadow_share = 0.f;
  sh.grid.behind_lone_shadow_share = 0.f;
  so.poses = fs.poses = vs.poses = traj;  // poses from a file: stereo measurements at the keyframes
  fs.depth_times = vs.depth_times = go.depth_times = fused.depth_times;
  so.vision = false;
  vo.sonar = vs.sonar = false;  // vo: the SLAM again (deterministic), the same keyframe depth maps
  go.poses = OrbitDataset() / "groundtruth.tum";
  const PipelineResult sonar = RunPipeline(OrbitDataset(), so), vision = RunPipeline(OrbitDataset(), vo),
                       fused_st = RunPipeline(OrbitDataset(), fs), vision_st = RunPipeline(OrbitDataset(), vs),
                       gt = RunPipeline(OrbitDataset(), go), share = RunPipeline(OrbitDataset(), sh);
  ASSERT_EQ(fused_st.stats.depth_maps_from_slam, 0);
  if (std::getenv("SERDP_FUSION_BREAKDOWN")) {
    Tank& tank = SharedTank();
    for (const PipelineResult* r : {&fused, &fused_st}) {
      PrintErrorBreakdown("slam cinderblock", r->grid, tank.object_surface[kCinderblock],
                          tank.object_region[kCinderblock]);
      PrintErrorBreakdown("slam uxo", r->grid, tank.object_surface[kUxo], tank.object_region[kUxo]);
    }
  }
  Tank& tank = SharedTank();
  auto iou = [&](const PipelineResult& r, int obj) {
    return EvaluateSurface(r.grid, tank.object_surface[obj], tank.object_region[obj]).iou;
  };
  const double s = MeanIou(sonar.grid);
  std::printf(
      "SLAM poses (ATE %.4f m, %lld keyframes, %lld pings), mean IoU (cinderblock, UXO): sonar %.3f (%.3f %.3f)\n",
      fused.stats.slam_ate_m, static_cast<long long>(fused.stats.keyframes),
      static_cast<long long>(fused.stats.pings_fused), s, iou(sonar, kCinderblock), iou(sonar, kUxo));
  for (const auto& [name, v, f] :
       {std::tuple{"SLAM keyframe maps", &vision, &fused}, std::tuple{"stereo at keyframes", &vision_st, &fused_st}})
    std::printf("  %s: vision %.3f (%.3f %.3f) fused %.3f (%.3f %.3f)\n", name, MeanIou(v->grid), iou(*v, kCinderblock),
                iou(*v, kUxo), MeanIou(f->grid), iou(*f, kCinderblock), iou(*f, kUxo));
  std::printf("  stereo at keyframes, ground-truth poses: fused %.3f\n", MeanIou(gt.grid));
  std::printf("  keyframe maps, the sixth pass's rules (rule 5 and the occluded share off): fused %.3f (%.3f %.3f)\n",
              MeanIou(share.grid), iou(share, kCinderblock), iou(share, kUxo));
  std::printf("  whole scene (keyframe maps): vision %.3f fused %.3f\n", SceneIou(vision.grid), SceneIou(fused.grid));
  // Measured (issue 16, disparity range from the closest depth): SLAM keyframe maps: vision
  // 0.929 (0.910 0.948), fused 0.926; stereo at keyframes: vision 0.910 (0.862 0.958), fused
  // 0.932 (0.904 0.961); ground-truth poses 0.921. Before:
  // Measured: ATE 4.9 mm, 25 keyframes, sonar 0.418 (0.463 0.372).
  // SLAM keyframe maps: vision 0.924 (0.901 0.947), fused 0.921 (0.902 0.940): the semi-dense
  //   maps see these objects almost whole from the orbit; the sonar adds nothing (its support
  //   of the cameras' hits costs the UXO 0.007; with sonar_weight_where_seen 0 fused = vision).
  // Stereo at keyframes: vision 0.887 (0.841 0.933), fused 0.923 (0.902 0.944), better than either
  //   sensor for each object; ground-truth poses 0.911. (Before the acoustic shadow: fused 0.927,
  //   noise seeds 2, 3: 0.915 / 0.914 vs vision 0.877 / 0.886.)
  const double f = MeanIou(fused.grid), v = MeanIou(vision.grid), fst = MeanIou(fused_st.grid),
               vst = MeanIou(vision_st.grid);
  EXPECT_LT(fused.stats.slam_ate_m, 0.02);
  // The keyframe maps are at least as good a visual input as the stereo at the keyframes. Up
  // to issue 16 they were clearly better (0.924 vs 0.887), partly because this pipeline's own
  // matcher searched a fixed 96 px; with the range from the closest depth: 0.929 vs 0.910.
  EXPECT_GT(v, vst - 0.01);
  // The row, fused >= max + 0.01 for each object. Measured, eighth pass: cinderblock
  // 0.919 vs vision 0.903, UXO 0.967 vs 0.943 (sonar 0.565 / 0.559); seventh pass 0.9245, 0.9668.
  for (int obj : {kCinderblock, kUxo})
    EXPECT_GT(iou(fused, obj), std::max(iou(vision, obj), iou(sonar, obj)) + 0.01) << "object " << obj;
  // Whole scene, the tank's bounds (issue 20's first row is measured with serdp_fuse's automatic
  // bounds): eighth pass vision 0.709, fused 0.765 (seventh pass 0.744; sixth 0.705). Stereo at
  // keyframes, eighth pass: vision 0.899 (0.861 0.936), fused 0.940 (0.939 0.942).
  EXPECT_GT(SceneIou(fused.grid), SceneIou(vision.grid) + 0.04);
  EXPECT_GT(f, s + 0.3);  // sonar 0.408 -> 0.562 since speckle is no longer a first return
  EXPECT_NEAR(fst, MeanIou(gt.grid), 0.03);
  EXPECT_GT(fst, std::max(vst, s) + 0.02);
  EXPECT_GT(iou(fused_st, kCinderblock), std::max(iou(vision_st, kCinderblock), iou(sonar, kCinderblock)) + 0.03);
  EXPECT_GT(iou(fused_st, kUxo), std::max(iou(vision_st, kUxo), iou(sonar, kUxo)));
  EXPECT_GT(fst, v - 0.01);  // about as good as the best vision we have (0.923 vs 0.924)
  // What the seventh pass's two rules give over the sixth's: the sonar decides in the hidden walls
  // it lights (cinderblock, 0.9050 -> 0.9245) and the camera hits it hears only from behind go
  // (the UXO's inside, 0.9398 -> 0.9668).
  EXPECT_GT(iou(fused, kCinderblock), iou(share, kCinderblock) + 0.01);
  EXPECT_GT(iou(fused, kUxo), iou(share, kUxo) + 0.02);
}

}  // namespace
}  // namespace serdp::fusion

namespace serdp::fusion {
namespace {

// Half an orbit (180 deg in 12 s, 96 frames at 8 fps, 96 pings): the cameras see one side of
// each object, the sonar's fan reaches part of the other side.
const std::filesystem::path& HalfOrbitDataset() {
  return test::SimDataset("fusion_half_orbit_data", [](sim::DatasetOptions& o) {
    o.head.cameras.fps = o.head.sonar_rate = 8;
    o.head.gantry = Orbit(40);
    o.head.gantry.arm_yaw_end_deg = 0;
    o.head.gantry.duration = 12;
    o.frames = 96;
  });
}

// Where the cameras saw only the front of a face (camera-occluded by fewer than
// sonar_decides_below_occluding_depth_maps maps), the sonar decides: the cinderblock's holes
// and far walls. Stereo-SLAM poses and keyframe maps, both sensors on the same poses.
TEST(SimTank, HalfOrbitSonarCompletesTheHiddenSide) {
  PipelineOptions o;
  o.bounds = SharedTank().bounds;
  PipelineOptions vo = o, ho = o;
  vo.sonar = false;
  ho.grid.sonar_decides_below_occluding_depth_maps = 15;
  const PipelineResult fused = RunPipeline(HalfOrbitDataset(), o), vision = RunPipeline(HalfOrbitDataset(), vo),
                       hidden = RunPipeline(HalfOrbitDataset(), ho);
  ASSERT_EQ(fused.stats.pose_source, "stereo_slam");
  EXPECT_GT(fused.stats.pings_fused, 80);
  Tank& tank = SharedTank();
  auto iou = [&](const PipelineResult& r, int obj) {
    return EvaluateSurface(r.grid, tank.object_surface[obj], tank.object_region[obj]).iou;
  };
  std::printf("half orbit (ATE %.4f m, %lld keyframes), scene / cinderblock / UXO IoU:\n", fused.stats.slam_ate_m,
              static_cast<long long>(fused.stats.keyframes));
  for (const auto& [name, r] : {std::pair{"vision", &vision}, std::pair{"fused", &fused},
                                std::pair{"fused, sonar decides where occluded < 15", &hidden}})
    std::printf("  %s: %.3f / %.3f / %.3f\n", name, SceneIou(r->grid), iou(*r, kCinderblock), iou(*r, kUxo));
  // Eighth pass (lone camera hits heard from behind): fused 0.626 / 0.689 / 0.839, with the count
  // option 0.626 / 0.744 / 0.795 (vision 0.590 / 0.651 / 0.822). Seventh pass: fused 0.615 / 0.691 /
  // 0.837. The row (fused >= vision + 0.05) is measured with serdp_fuse's automatic bounds
  // (docs/fusion.md, eighth pass: 0.776 vs 0.723); these tank bounds hold more of the floor no
  // camera and no ping reached, so the gain is smaller here.
  EXPECT_GT(SceneIou(fused.grid), SceneIou(vision.grid) + 0.03);
  EXPECT_GT(iou(fused, kCinderblock), iou(vision, kCinderblock) - 0.01);
  // The option completes the cinderblock's hidden walls (docs/img/fusion_half_orbit_slice.png).
  EXPECT_GT(iou(hidden, kCinderblock), iou(vision, kCinderblock) + 0.04);
  EXPECT_GT(iou(hidden, kCinderblock), iou(fused, kCinderblock) + 0.03);
}

}  // namespace
}  // namespace serdp::fusion

namespace serdp::fusion {
namespace {

// What turbid stereo gets right (docs/fusion.md, fifth pass): per pixel of every 2nd row and
// column, whether its depth lies within one voxel of the true surface, split by the depth
// map's own local support (other pixels of the 7x7 window within 2 cm, as
// VisualOptions::local_support_*) and by range. The supported pixels are the cameras' reliable
// part at 1 /m; at 2.5 /m there are (almost) none, so no rule can take anything right from them.
TEST(SimTank, TurbidStereoLocallySupportedDepthLiesOnTheSurface) {
  Tank& tank = SharedTank();
  const VoxelGrid grid(VoxelGridOptions{.voxel_size = kVoxel});
  VoxelSet truth;
  for (const auto& p : tank.all_surface) truth.insert(grid.KeyOf(p));
  const VisualOptions vo;
  for (double c : {0.0, 1.0, 2.5}) {
    const auto depths = StereoDepths(c);
    const double zb[] = {0, 0.6, 0.8, 1.0, 4.1};
    size_t n[2] = {}, t[2] = {}, zn[4] = {}, zt[4] = {};  // [supported]
    for (const Depth& d : depths) {
      const auto& o = d.obs;
      for (int y = 0; y < o.height; y += 2)
        for (int x = 0; x < o.width; x += 2) {
          const float rho = o.inverse_depth[static_cast<size_t>(y) * o.width + x];
          if (!std::isfinite(rho) || rho <= 0) continue;
          const double z = 1.0 / rho;
          const double sig =
              std::sqrt(std::max<double>(o.inverse_depth_variance[static_cast<size_t>(y) * o.width + x], 0)) * z * z;
          if (z > vo.max_depth || sig > vo.max_sigma_voxels * kVoxel) continue;
          const Eigen::Vector3d pw =
              o.world_from_camera * (Eigen::Vector3d((x - o.cx) / o.fx, (y - o.cy) / o.fy, 1) * z);
          if (!tank.bounds.contains(pw)) continue;
          const bool ok = WithinOneVoxel(truth, grid.KeyOf(pw));
          int sup = 0;
          for (int yy = std::max(0, y - 3); yy <= std::min(o.height - 1, y + 3); ++yy)
            for (int xx = std::max(0, x - 3); xx <= std::min(o.width - 1, x + 3); ++xx) {
              const float r = o.inverse_depth[static_cast<size_t>(yy) * o.width + xx];
              sup += (yy != y || xx != x) && std::isfinite(r) && r > 0 && std::abs(1.0 / r - z) < 0.02;
            }
          const int s = sup >= 6;
          ++n[s];
          t[s] += ok;
          int zi = 0;
          while (z >= zb[zi + 1]) ++zi;
          ++zn[zi];
          zt[zi] += ok;
        }
    }
    auto prec = [](size_t a, size_t b) { return b ? static_cast<double>(a) / static_cast<double>(b) : 0.0; };
    std::printf(
        "turbidity %.1f /m: pixels with depth %zu, precision %.3f; locally supported (>= 6 of 7x7 within 2 cm) %zu, "
        "precision %.3f; the others %.3f; by range [0, 0.6, 0.8, 1.0, 4] m: %.3f %.3f %.3f %.3f\n",
        c, n[0] + n[1], prec(t[0] + t[1], n[0] + n[1]), n[1], prec(t[1], n[1]), prec(t[0], n[0]), prec(zt[0], zn[0]),
        prec(zt[1], zn[1]), prec(zt[2], zn[2]), prec(zt[3], zn[3]));
    // Measured: clear 46 257 pixels, precision 0.875; supported 34 520, 0.986; the others 0.550.
    // 1.0 /m: 9 751, 0.486; supported 2 172, 1.000; the others 0.339. 2.5 /m: 5 687, 0.095; supported 0.
    if (c == 0.0) {
      EXPECT_GT(prec(t[1], n[1]), 0.97);
    } else if (c == 1.0) {
      EXPECT_GT(n[1], 1500u);
      EXPECT_GT(prec(t[1], n[1]), 0.97);
      EXPECT_LT(prec(t[0], n[0]), 0.5);
    } else {
      EXPECT_LT(n[1], 50u);
      EXPECT_LT(prec(t[0] + t[1], n[0] + n[1]), 0.2);
    }
  }
}

}  // namespace
}  // namespace serdp::fusion

namespace serdp::fusion {
namespace {

// Diagnostics for the seventh pass's upper bounds (scripts/fusion/oracle_objects.py): with
// SERDP_FUSION_DUMP=DIR, writes the objects' true surfaces and regions and, for the turbid GT-pose
// runs and the SLAM orbit, voxels.csv of the fused grids (with the sonar's shadow counts) and the
// occupied voxels of fused, vision alone and sonar alone.
TEST(SimTank, DISABLED_DiagDumpForOracles) {
  const char* env = std::getenv("SERDP_FUSION_DUMP");
  ASSERT_TRUE(env) << "diagnostics: set SERDP_FUSION_DUMP=DIR";
  const std::filesystem::path dir(env);
  std::filesystem::create_directories(dir);
  Tank& tank = SharedTank();
  // The rules the bounds were measured on (the sixth pass's: rule 5 and the occluded share off).
  VoxelGridOptions sixth{.voxel_size = kVoxel};
  sixth.sonar_decides_below_occluded_share = 0.f;
  sixth.behind_sonar_shadow_share = 0.f;
  sixth.behind_lone_shadow_share = 0.f;
  {
    std::ofstream f(dir / "objects.csv"), r(dir / "regions.csv");
    f.precision(10);
    r.precision(10);
    f << "obj,x,y,z\n";
    r << "obj,xmin,ymin,zmin,xmax,ymax,zmax\n";
    for (int obj : {kCinderblock, kUxo}) {
      for (const auto& p : tank.object_surface[obj]) f << obj << ',' << p.x() << ',' << p.y() << ',' << p.z() << '\n';
      const auto& b = tank.object_region[obj];
      r << obj << ',' << b.min().x() << ',' << b.min().y() << ',' << b.min().z() << ',' << b.max().x() << ','
        << b.max().y() << ',' << b.max().z() << '\n';
    }
  }
  auto occupied = [&](const std::string& name, const VoxelGrid& grid) {
    std::ofstream f(dir / (name + "_occ.csv"));
    f.precision(10);
    f << "x,y,z\n";
    grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
      if (!grid.IsOccupied(k, v)) return;
      const Eigen::Vector3d c = grid.CenterOf(k);
      f << c.x() << ',' << c.y() << ',' << c.z() << '\n';
    });
    auto iou = [&](int obj) { return EvaluateSurface(grid, tank.object_surface[obj], tank.object_region[obj]).iou; };
    std::printf("%s: cinderblock %.4f UXO %.4f\n", name.c_str(), iou(kCinderblock), iou(kUxo));
  };
  occupied("gt_sonar", FuseGrid(true, nullptr, 1, {.grid = sixth}));
  const double clear_density = MeanDensity(StereoDepths(0.0));
  for (double c : {1.0, 2.5}) {
    const auto depths = StereoDepths(c);
    const std::string name = c == 1.0 ? "t10" : "t25";
    ShadowLog log;
    const VoxelGrid fused = FuseGrid(true, &depths, clear_density, {.grid = sixth, .shadow_log = &log});
    WriteVoxelsCsv(dir / (name + "_fused_voxels.csv"), fused, &log);
    occupied(name + "_fused", fused);
    occupied(name + "_vision", FuseGrid(false, &depths, clear_density, {.raw_vision = true, .grid = sixth}));
  }
  PipelineOptions o;
  o.bounds = tank.bounds;
  o.grid = sixth;
  o.log_sonar_shadow = true;
  const PipelineResult fused = RunPipeline(OrbitDataset(), o);
  const auto traj = dir / "slam.tum";
  WriteTumTrajectory(traj, fused.trajectory);
  PipelineOptions so = o, vo = o, sh = o;
  so.poses = traj;
  so.vision = false;
  vo.sonar = false;
  sh.grid.sonar_decides_below_occluded_share = 0.6f;  // the sixth pass's option
  const PipelineResult sonar = RunPipeline(OrbitDataset(), so), vision = RunPipeline(OrbitDataset(), vo),
                       share = RunPipeline(OrbitDataset(), sh);
  WriteVoxelsCsv(dir / "slam_fused_voxels.csv", fused.grid, &*fused.shadow_log);
  WriteVoxelsCsv(dir / "slam_share_voxels.csv", share.grid, &*share.shadow_log);
  occupied("slam_fused", fused.grid);
  occupied("slam_share", share.grid);
  occupied("slam_vision", vision.grid);
  occupied("slam_sonar", sonar.grid);
}

}  // namespace
}  // namespace serdp::fusion
