// Occupancy fusion on a small analytic scene: a sphere resting on a floor, seen by a sonar and
// a depth camera from poses around it. The sonar images come from a forward model that
// integrates over the elevation aperture (first hit per elevation ray, cosine of incidence),
// the same geometry the fusion inverts. The full simulated-tank evaluation lives in the sim
// based tests.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "core/error.h"
#include "core/sonar_geometry.h"
#include "fusion/sonar_fusion.h"
#include "fusion/surface.h"
#include "fusion/visual_fusion.h"
#include "test_util.h"

namespace serdp::fusion {
namespace {

// World: y down. Floor at y = kFloor, sphere resting on it.
constexpr double kFloor = 0.3;
constexpr double kRadius = 0.12;
const Eigen::Vector3d kCentre(0.0, kFloor - kRadius, 1.0);

// Distance along the unit ray to the first surface, normal at the hit; false if none in range.
bool Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t, Eigen::Vector3d* n) {
  double best = 1e9;
  const Eigen::Vector3d oc = o - kCentre;
  const double b = oc.dot(d), c = oc.squaredNorm() - kRadius * kRadius, disc = b * b - c;
  if (disc > 0) {
    const double ts = -b - std::sqrt(disc);
    if (ts > 1e-6) {
      best = ts;
      *n = (o + ts * d - kCentre).normalized();
    }
  }
  if (d.y() > 1e-9) {
    const double tf = (kFloor - o.y()) / d.y();
    if (tf > 1e-6 && tf < best) {
      best = tf;
      *n = Eigen::Vector3d(0, -1, 0);
    }
  }
  *t = best;
  return best < 1e8;
}

bool TrulyFree(const Eigen::Vector3d& p) {
  // More than two voxels (2 cm) from both surfaces, above the floor, outside the sphere.
  return (p - kCentre).norm() > kRadius + 0.02 && p.y() < kFloor - 0.02;
}

std::vector<Eigen::Vector3d> SphereSurface() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 20000; ++i) {
    // Fibonacci sphere: even, deterministic coverage.
    const double z = 1 - 2 * (i + 0.5) / 20000, r = std::sqrt(1 - z * z), phi = i * 2.399963229728653;
    pts.push_back(kCentre + kRadius * Eigen::Vector3d(r * std::cos(phi), z, r * std::sin(phi)));
  }
  return pts;
}

// Sonar (or camera) at `position` looking at the sphere, x axis horizontal.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& position, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - position).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d(0, 1, 0).cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << x, y, z;
  T.translation() = position;
  return T;
}

oculus::SonarImage RenderPing(const Eigen::Isometry3d& world_from_sonar, std::mt19937& rng) {
  oculus::SonarImage img;
  img.n_beams = 128;
  img.n_ranges = 400;
  img.range_resolution = 0.005;
  img.elevation_aperture = 12.0 * M_PI / 180.0;
  for (int b = 0; b < img.n_beams; ++b) img.bearings.push_back((-30.0 + 60.0 * b / (img.n_beams - 1)) * M_PI / 180.0);
  img.intensity.assign(static_cast<size_t>(img.n_ranges) * img.n_beams, 0.f);
  std::uniform_real_distribution<float> noise(0.0f, 0.02f);
  for (auto& v : img.intensity) v = noise(rng);
  constexpr int kElev = 61;
  for (int b = 0; b < img.n_beams; ++b)
    for (int e = 0; e < kElev; ++e) {
      const double phi = (-0.5 + static_cast<double>(e) / (kElev - 1)) * img.elevation_aperture;
      const Eigen::Vector3d d = world_from_sonar.linear() * SonarPolarToCartesian({1.0, img.bearings[b], phi});
      double t;
      Eigen::Vector3d n;
      if (!Cast(world_from_sonar.translation(), d, &t, &n)) continue;
      const int bin = static_cast<int>(std::lround(t / img.range_resolution));
      if (bin >= img.n_ranges) continue;
      img.intensity[static_cast<size_t>(bin) * img.n_beams + b] += static_cast<float>(0.1 * std::abs(n.dot(d)));
    }
  return img;
}

DepthObservation RenderDepth(const Eigen::Isometry3d& world_from_camera) {
  DepthObservation obs;
  obs.width = 160;
  obs.height = 120;
  obs.fx = obs.fy = 150;
  obs.cx = 79.5;
  obs.cy = 59.5;
  obs.world_from_camera = world_from_camera;
  obs.inverse_depth.assign(static_cast<size_t>(obs.width) * obs.height, 0.f);
  for (int y = 0; y < obs.height; ++y)
    for (int x = 0; x < obs.width; ++x) {
      const Eigen::Vector3d ray((x - obs.cx) / obs.fx, (y - obs.cy) / obs.fy, 1.0);
      const Eigen::Vector3d d = world_from_camera.linear() * ray.normalized();
      double t;
      Eigen::Vector3d n;
      if (!Cast(world_from_camera.translation(), d, &t, &n)) continue;
      const double z = t / ray.norm();
      obs.inverse_depth[static_cast<size_t>(y) * obs.width + x] = static_cast<float>(1.0 / z);
    }
  obs.inverse_depth_variance.assign(obs.inverse_depth.size(), 1e-6f);
  return obs;
}

// Orbit of viewpoints 0.6 m from the sphere at two heights (pitch 20 and 35 degrees down).
std::vector<Eigen::Isometry3d> Views() {
  std::vector<Eigen::Isometry3d> views;
  for (double pitch_deg : {20.0, 35.0})
    for (int i = 0; i < 18; ++i) {
      const double a = 2 * M_PI * i / 18, pitch = pitch_deg * M_PI / 180, r = 0.6;
      const Eigen::Vector3d pos = kCentre + r * Eigen::Vector3d(std::cos(pitch) * std::sin(a), -std::sin(pitch),
                                                                -std::cos(pitch) * std::cos(a));
      views.push_back(LookAt(pos, kCentre));
    }
  return views;
}

const Eigen::AlignedBox3d kBounds(Eigen::Vector3d(-0.35, -0.3, 0.65), Eigen::Vector3d(0.35, 0.33, 1.35));
const Eigen::AlignedBox3d kObjectRegion(kCentre - Eigen::Vector3d::Constant(kRadius + 0.04),
                                        kCentre + Eigen::Vector3d(kRadius + 0.04, kRadius - 0.025, kRadius + 0.04));

TEST(Detection, FindsFirstReturnAboveNoiseFloor) {
  std::mt19937 rng(1);
  oculus::SonarImage img = RenderPing(LookAt(kCentre + Eigen::Vector3d(0, -0.2, -0.6), kCentre), rng);
  const BeamDetections det = DetectReturns(img, AcousticOptions{});
  // The centre beam hits the sphere at 0.6 m - radius along the line of sight, within a bin or two.
  const int centre = img.n_beams / 2;
  ASSERT_GE(det.first_return[centre], 0);
  const double expected = std::sqrt(0.2 * 0.2 + 0.6 * 0.6) - kRadius;
  EXPECT_NEAR(det.first_return[centre] * img.range_resolution, expected, 0.02);
  EXPECT_LT(det.noise_floor, 0.02f);
  EXPECT_GT(det.threshold, det.noise_floor);
}

TEST(Occupancy, SonarAloneCarvesFreeSpaceAndFindsTheSphere) {
  VoxelGrid grid(VoxelGridOptions{.voxel_size = 0.01});
  AcousticIntegrator acoustic(grid, AcousticOptions{}, kBounds);
  std::mt19937 rng(7);
  for (const auto& view : Views()) {
    const auto stats = acoustic.Integrate(RenderPing(view, rng), view);
    EXPECT_GT(stats.beams_with_return, 0);
  }
  size_t considered = 0, any = 0;
  const double carved = CarvedFraction(grid, TrulyFree, kBounds, CarveDenominator::kSeenFree, &considered);
  const double carved_any = CarvedFraction(grid, TrulyFree, kBounds, CarveDenominator::kAnyEvidence, &any);
  std::printf("carved %.4f of %zu free voxels seen free; %.4f of %zu with any evidence\n", carved, considered,
              carved_any, any);
  EXPECT_GT(considered, 100000u);
  EXPECT_GT(carved, 0.95);
  EXPECT_GT(carved_any, 0.85);
  const SurfaceMetrics m = EvaluateSurface(grid, SphereSurface(), kObjectRegion);
  std::printf("sonar-only sphere: IoU %.3f precision %.3f recall %.3f (TP %zu FP %zu FN %zu)\n", m.iou, m.precision,
              m.recall, m.true_positive, m.false_positive, m.false_negative);
  EXPECT_GT(m.iou, 0.30);
  EXPECT_GT(m.recall, 0.5);
  const Mesh mesh = ExtractSurface(grid);
  EXPECT_GT(mesh.triangles.size(), 100u);
  WriteOccupiedPly(test::TempDir() / "sonar.ply", grid);
  WriteMeshPly(test::TempDir("mesh") / "sonar_mesh.ply", mesh);
}

TEST(Occupancy, VisionAndSonarTogetherBeatEitherAlone) {
  auto run = [](bool sonar, bool vision) {
    VoxelGrid grid(VoxelGridOptions{.voxel_size = 0.01});
    AcousticIntegrator acoustic(grid, AcousticOptions{}, kBounds);
    VisualIntegrator visual(grid, VisualOptions{}, kBounds);
    std::mt19937 rng(7);
    const auto views = Views();
    for (size_t i = 0; i < views.size(); ++i) {
      if (sonar) acoustic.Integrate(RenderPing(views[i], rng), views[i]);
      // Cameras see only the front half of the orbit (optics lost for the rest).
      if (vision && i % 18 < 6) visual.Integrate(RenderDepth(views[i]));
    }
    visual.Finish();
    return EvaluateSurface(grid, SphereSurface(), kObjectRegion);
  };
  const SurfaceMetrics s = run(true, false), v = run(false, true), f = run(true, true);
  std::printf("IoU sonar %.3f vision %.3f fused %.3f\n", s.iou, v.iou, f.iou);
  EXPECT_GT(f.iou, s.iou);
  EXPECT_GT(f.iou, v.iou);
}

// Issue 20: depth noise on a floor seen at grazing angles leaves camera hits below it that no
// ray carves (the rays end at the floor); the thin surface (VisualOptions::thin_surface) keeps
// only the hits where the rays' averaged signed distance crosses zero.
TEST(Occupancy, ThinSurfaceDropsTheFloorSmearBelowTheSurface) {
  auto run = [](bool thin, size_t* below, size_t* floor) {
    VoxelGrid grid(VoxelGridOptions{.voxel_size = 0.01});
    VisualOptions vo;
    vo.thin_surface = thin;
    VisualIntegrator visual(grid, vo, kBounds);
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0.0, 0.015);  // depth noise, m
    for (const auto& view : Views()) {
      DepthObservation obs = RenderDepth(view);
      for (size_t i = 0; i < obs.inverse_depth.size(); ++i) {
        if (!(obs.inverse_depth[i] > 0)) continue;
        const double z = 1.0 / obs.inverse_depth[i], zn = std::max(0.05, z + noise(rng));
        obs.inverse_depth[i] = static_cast<float>(1.0 / zn);
        obs.inverse_depth_variance[i] = static_cast<float>(std::pow(0.015 / (zn * zn), 2));
      }
      visual.Integrate(obs);
    }
    visual.Finish();
    *below = *floor = 0;
    grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
      if (!grid.IsOccupied(k, v)) return;
      const Eigen::Vector3d c = grid.CenterOf(k);
      if ((c - kCentre).norm() < kRadius + 0.03) return;  // the sphere and its base
      if (c.y() > kFloor + 0.015) ++*below;               // y is down: more than one voxel under the floor
      if (std::abs(c.y() - kFloor) <= 0.015) ++*floor;
    });
    return EvaluateSurface(grid, SphereSurface(), kObjectRegion);
  };
  size_t below_counts = 0, floor_counts = 0, below_thin = 0, floor_thin = 0;
  const SurfaceMetrics counts = run(false, &below_counts, &floor_counts), thin = run(true, &below_thin, &floor_thin);
  std::printf("hit counting: below the floor %zu, on it %zu, sphere IoU %.3f; thin surface: %zu, %zu, %.3f\n",
              below_counts, floor_counts, counts.iou, below_thin, floor_thin, thin.iou);
  EXPECT_GT(below_counts, 1000u);
  EXPECT_LT(below_thin, below_counts / 10);
  EXPECT_GT(floor_thin, floor_counts * 9 / 10);
  EXPECT_GT(thin.iou, counts.iou + 0.05);  // measured 0.872 -> 0.990
}

// Issue 22's contract for file pipelines: the acoustic update on TBB threads (each block owned
// by one task) gives exactly the grid of a single-thread run, camera evidence included.
TEST(Occupancy, ParallelEqualsSequential) {
  auto run = [](bool parallel) {
    VoxelGrid grid(VoxelGridOptions{.voxel_size = 0.01});
    AcousticOptions ao;
    ao.parallel = parallel;
    AcousticIntegrator acoustic(grid, ao, kBounds);
    VisualIntegrator visual(grid, VisualOptions{}, kBounds);
    std::mt19937 rng(7);
    const auto views = Views();
    for (size_t i = 0; i < views.size(); ++i) {
      if (i % 18 < 6) visual.Integrate(RenderDepth(views[i]));
      acoustic.Integrate(RenderPing(views[i], rng), views[i]);
    }
    std::map<std::tuple<int, int, int>, std::array<float, 3>> cells;
    grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
      cells[{k.x, k.y, k.z}] = {v.sonar_log_odds, static_cast<float>(v.sonar_free), grid.LogOdds(k, v)};
    });
    return cells;
  };
  const auto seq = run(false), par = run(true);
  ASSERT_GT(seq.size(), 100000u);
  ASSERT_EQ(seq.size(), par.size());
  size_t differ = 0;
  for (const auto& [k, v] : seq) {
    const auto it = par.find(k);
    if (it == par.end() || it->second != v) ++differ;
  }
  EXPECT_EQ(differ, 0u) << "voxels that differ between the threaded and the single-thread update";
}

// The rules that combine the sensors, on hand-set voxels: a confident camera surface at z = 0,
// sonar-only evidence (log-odds 2) at z = 1, 3 and 6 voxels above it.
TEST(Occupancy, SonarOnlyEvidenceNearCameraSurfacesAndInCameraWater) {
  VoxelGrid grid(VoxelGridOptions{.voxel_size = 0.01});
  for (int x = -8; x <= 8; ++x) {
    const VoxelKey k{x, 0, 0};
    grid.AddVision(grid.At(k), 0.85f);
    VoxelGrid::NoteVisionQuality(grid.At(k), 1.0f);
    grid.MarkVisionConfident(k, Voxel::kConfidentHit);
  }
  for (int z : {1, 3, 6}) grid.AddSonar(grid.At({0, 0, z}), 2.0f);
  auto occupied = [&](const VoxelKey& k) { return grid.IsOccupied(k, *grid.Find(k)); };
  EXPECT_TRUE(occupied({0, 0, 0}));
  EXPECT_TRUE(occupied({0, 0, 1}));   // joins the camera surface
  EXPECT_FALSE(occupied({0, 0, 3}));  // a ghost a few voxels off it
  EXPECT_TRUE(occupied({0, 0, 6}));   // beyond sonar_isolation_radius the sonar decides
  // The same without the rule.
  VoxelGrid plain(VoxelGridOptions{.voxel_size = 0.01, .sonar_isolation_radius = 0});
  for (int x = -8; x <= 8; ++x) {
    plain.AddVision(plain.At({x, 0, 0}), 0.85f);
    VoxelGrid::NoteVisionQuality(plain.At({x, 0, 0}), 1.0f);
    plain.MarkVisionConfident({x, 0, 0}, Voxel::kConfidentHit);
  }
  plain.AddSonar(plain.At({0, 0, 3}), 2.0f);
  EXPECT_TRUE(plain.IsOccupied({0, 0, 3}, *plain.Find({0, 0, 3})));
  // Water a good depth map saw stays water whatever the sonar adds; a weak (turbid) ray does not.
  Voxel& water = grid.At({20, 0, 0});
  grid.AddVision(water, -0.1f);
  VoxelGrid::NoteVisionQuality(water, 1.0f);
  grid.MarkVisionConfident({20, 0, 0}, Voxel::kConfidentFree);
  grid.AddSonar(water, 3.0f);
  EXPECT_FALSE(occupied({20, 0, 0}));
  Voxel& murky = grid.At({20, 10, 0});
  grid.AddVision(murky, -0.1f);
  VoxelGrid::NoteVisionQuality(murky, 0.6f);
  grid.AddSonar(murky, 3.0f);
  EXPECT_TRUE(occupied({20, 10, 0}));
  // Behind camera surfaces (occluded by 2 depth maps) the sonar alone never makes a voxel occupied.
  Voxel& hidden = grid.At({40, 0, 0});
  grid.AddSonar(hidden, 3.5f);
  VoxelGrid::AddVisionOccluded(hidden);
  VoxelGrid::AddVisionOccluded(hidden);
  EXPECT_FALSE(occupied({40, 0, 0}));
}

// Camera hits heard only from behind (VoxelGridOptions::behind_sonar_shadow_share), hand-set:
// hits few of the depth maps put there, behind a surface in most of them, go to the sonar's rules
// once enough of the pings whose arcs covered them reached them only from behind a nearer surface.
TEST(Occupancy, CameraHitsHeardOnlyFromBehindGoToTheSonar) {
  for (const float share : {0.3f, 0.0f}) {
    VoxelGrid grid(
        VoxelGridOptions{.voxel_size = 0.01, .behind_sonar_shadow_share = share, .behind_lone_shadow_share = 0});
    // x = 0..3: one hit, occluded in 9 of 10 maps; x = 4: five hits (a surface seen from many views).
    for (int x = 0; x <= 4; ++x) {
      Voxel& v = grid.At({x, 0, 0});
      for (int i = 0; i < (x == 4 ? 5 : 1); ++i) grid.AddVision(v, 0.85f);
      VoxelGrid::NoteVisionQuality(v, 1.0f);
      for (int i = 0; i < 9; ++i) VoxelGrid::AddVisionOccluded(v);
    }
    grid.MarkBehindCandidates(10);
    uint16_t* shadowed = grid.BehindShadowCounts({0, 0, 0});
    ASSERT_EQ(shadowed == nullptr, share == 0.0f);
    // (shadowed pings, lit pings): 0 / 0 never heard; 3 / 1 mostly from behind; 1 / 9 mostly lit.
    const int sh[5] = {0, 3, 1, 3, 3}, lit[5] = {0, 1, 9, 7, 1};
    for (int x = 0; x <= 4; ++x) {
      for (int i = 0; i < lit[x]; ++i) grid.AddSonar(grid.At({x, 0, 0}), 0.05f);
      if (shadowed && shadowed[x] != VoxelGrid::kNotCandidate) shadowed[x] = static_cast<uint16_t>(sh[x]);
    }
    auto occupied = [&](int x) { return grid.IsOccupied({x, 0, 0}, *grid.Find({x, 0, 0})); };
    EXPECT_TRUE(occupied(0));
    EXPECT_EQ(occupied(1), share == 0.0f);  // 3 >= 0.3 x 4: the sonar's rules (occluded: not occupied)
    EXPECT_TRUE(occupied(2));               // 1 < 0.3 x 10
    EXPECT_EQ(occupied(3), share == 0.0f);  // 3 >= 0.3 x 10
    EXPECT_TRUE(occupied(4));               // not a candidate: 5 hits > 0.2 x 14
    if (shadowed) {
      EXPECT_EQ(shadowed[4], VoxelGrid::kNotCandidate);
    }
  }
}

// Lone camera hits (VoxelGridOptions::behind_lone_shadow_share, eighth pass), hand-set: one depth
// map's hit behind a surface in 4 of 10 maps (short of behind_min_occluded_share) goes to the
// sonar's rules only when at least 0.6 of its pings heard it from behind.
TEST(Occupancy, LoneCameraHitsHeardFromBehindGoToTheSonar) {
  for (const float share : {0.6f, 0.0f}) {
    VoxelGrid grid(
        VoxelGridOptions{.voxel_size = 0.01, .behind_min_occluded_share = 0.9f, .behind_lone_shadow_share = share});
    // x = 0..2: one hit, occluded in 4 of 10 maps; x = 3: two hits, occluded in 8 (a hit share of 0.2,
    // short of 0.9 x 10, and not lone); x = 4: one hit, occluded in 2 (below 0.3 x 10).
    const int hits[5] = {1, 1, 1, 2, 1}, occl[5] = {4, 4, 4, 8, 2};
    for (int x = 0; x <= 4; ++x) {
      Voxel& v = grid.At({x, 0, 0});
      for (int i = 0; i < hits[x]; ++i) grid.AddVision(v, 0.85f);
      VoxelGrid::NoteVisionQuality(v, 1.0f);
      for (int i = 0; i < occl[x]; ++i) VoxelGrid::AddVisionOccluded(v);
    }
    grid.MarkBehindCandidates(10);
    uint16_t* shadowed = grid.BehindShadowCounts({0, 0, 0});
    ASSERT_EQ(shadowed == nullptr, share == 0.0f);  // no voxel qualifies for the seventh pass's rule
    // (shadowed pings, lit pings): 3 / 1 (0.75), 3 / 3 (0.5), 0 / 0, 9 / 1, 9 / 1.
    const int sh[5] = {3, 3, 0, 9, 9}, lit[5] = {1, 3, 0, 1, 1};
    for (int x = 0; x <= 4; ++x) {
      for (int i = 0; i < lit[x]; ++i) grid.AddSonar(grid.At({x, 0, 0}), 0.05f);
      if (shadowed && shadowed[x] != VoxelGrid::kNotCandidate) shadowed[x] = static_cast<uint16_t>(sh[x]);
    }
    auto occupied = [&](int x) { return grid.IsOccupied({x, 0, 0}, *grid.Find({x, 0, 0})); };
    EXPECT_EQ(occupied(0), share == 0.0f);  // 3 >= 0.6 x 4
    EXPECT_TRUE(occupied(1));               // 3 < 0.6 x 6: lit from some side
    EXPECT_TRUE(occupied(2));               // never heard
    EXPECT_TRUE(occupied(3));               // two depth maps put a surface there
    EXPECT_TRUE(occupied(4));               // 2 < 0.3 x 10 maps saw it behind a surface
    if (shadowed) {
      EXPECT_NE(shadowed[0], VoxelGrid::kNotCandidate);
      EXPECT_EQ(shadowed[3], VoxelGrid::kNotCandidate);
      EXPECT_EQ(shadowed[4], VoxelGrid::kNotCandidate);
    }
  }
}

// Never worse than the better sensor, per voxel: a camera surface from depth maps of low quality
// (turbid, sparse stereo) does not outvote the sonar's free space, and a weak camera ray does not
// erase a sonar surface; from good depth maps the cameras decide.
TEST(Occupancy, WeakDepthMapsLeaveTheSonarDecide) {
  VoxelGrid grid;
  const VoxelGridOptions& o = grid.options();
  auto make = [&](int x, float vision, float sonar, float quality) {
    Voxel& v = grid.At({x, 0, 0});
    grid.AddVision(v, vision);
    grid.AddSonar(v, sonar);
    VoxelGrid::NoteVisionQuality(v, quality);
    return VoxelKey{x, 0, 0};
  };
  auto occupied = [&](const VoxelKey& k) { return grid.IsOccupied(k, *grid.Find(k)); };
  const VoxelKey weak_hit = make(0, 2.0f, -1.0f, 0.2f), good_hit = make(2, 2.0f, -1.0f, 1.0f);
  const VoxelKey weak_ray = make(4, -0.4f, 2.0f, 0.2f),
                 mid_hit = make(6, 2.0f, -1.0f, 0.5f * (o.vision_weak_quality + o.vision_trusted_quality));
  EXPECT_FALSE(occupied(weak_hit));  // the sonar carved it: weak stereo does not put a surface there
  EXPECT_TRUE(occupied(good_hit));   // a good depth map does
  EXPECT_TRUE(occupied(weak_ray));   // a weak ray does not erase the sonar's surface
  // In between, the two rules blend linearly (the sonar's -1 carries no positive support).
  const float w = grid.VisionWeight(*grid.Find(mid_hit));
  EXPECT_GT(w, 0.4f);
  EXPECT_LT(w, 0.6f);
  EXPECT_NEAR(grid.LogOdds(mid_hit, *grid.Find(mid_hit)), w * 2.0f + (1 - w) * -1.0f, 1e-5f);
  EXPECT_FLOAT_EQ(grid.VisionWeight(*grid.Find(weak_hit)), 0.f);
  EXPECT_FLOAT_EQ(grid.VisionWeight(*grid.Find(good_hit)), 1.f);
  // The quality is the best of the depth maps that observed the voxel.
  Voxel v;
  VoxelGrid::NoteVisionQuality(v, 0.9f);
  VoxelGrid::NoteVisionQuality(v, 0.1f);
  EXPECT_NEAR(v.VisionQuality(), 0.9f, 1.0f / Voxel::kQualitySteps);
}

TEST(Occupancy, LowQualityObservationIsSkipped) {
  VoxelGrid grid;
  VisualIntegrator visual(grid, VisualOptions{}, kBounds);
  DepthObservation obs = RenderDepth(Views()[0]);
  obs.quality = 0.0f;
  EXPECT_TRUE(visual.Integrate(obs).skipped);
  EXPECT_EQ(grid.num_blocks(), 0u);
}

TEST(Occupancy, InvalidInputsThrow) {
  oculus::SonarImage img;
  EXPECT_THROW(img.Validate(), InvalidArgument);
  EXPECT_THROW(VoxelGrid(VoxelGridOptions{.voxel_size = 0}), InvalidArgument);
}

}  // namespace
}  // namespace serdp::fusion
