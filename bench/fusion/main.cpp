// serdp_bench_fusion (serdp_fuse --bench runs it): the acoustic update of the occupancy grid,
// pings fused per second in parallel against the same pings sequentially (same run), with and
// without a wall of camera hits (acoustic shadow map), and the memory per mapped m^3.
//   serdp_bench_fusion [--pings 80] [--beams 256|512] [--voxel 0.01]
// Output (JSON) and measured numbers: docs/fusion.md.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "common/run_tool.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "fusion/oculus_adapter.h"
#include "fusion/sonar_fusion.h"
#include "fusion/voxel_grid.h"
#include "oculus/simulator.h"

namespace {

using namespace serdp;

struct BenchResult {
  double pings_per_s = 0;
  size_t bytes = 0;
  double mapped_m3 = 0;
};

// camera_surface: a wall of confident camera hits 1.6 m ahead (2 m x 1.5 m, ~30 000 voxels at
// 10 mm), so each ping also builds its acoustic shadow map.
BenchResult RunBench(const std::vector<oculus::SonarImage>& pings, double voxel, bool parallel,
                     bool camera_surface = false, bool sonar_shadow = true) {
  fusion::VoxelGrid grid(fusion::VoxelGridOptions{.voxel_size = voxel});
  fusion::AcousticOptions opt;
  opt.parallel = parallel;
  opt.shadow_from_sonar = sonar_shadow;
  const Eigen::AlignedBox3d bounds(Eigen::Vector3d(-1.0, -0.5, 0.0), Eigen::Vector3d(1.0, 1.0, 2.2));
  if (camera_surface)
    for (double x = -1.0; x < 1.0; x += voxel)
      for (double y = -0.5; y < 1.0; y += voxel) {
        const fusion::VoxelKey k = grid.KeyOf(Eigen::Vector3d(x, y, 1.6));
        grid.AddVision(grid.At(k), 0.85f);
        grid.MarkVisionConfident(k, fusion::Voxel::kConfidentHit);
      }
  fusion::AcousticIntegrator integrator(grid, opt, bounds);
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < pings.size(); ++i) {
    // The head sweeps 20 degrees of yaw while it pings.
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd((static_cast<double>(i) / pings.size() - 0.5) * 0.35, Eigen::Vector3d::UnitY())
                        .toRotationMatrix() *
                    Eigen::AngleAxisd(-15.0 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
    integrator.Integrate(pings[i], pose);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  constexpr double kBlock = fusion::VoxelGrid::kBlockSide;
  return {static_cast<double>(pings.size()) / s, grid.MemoryBytes(),
          static_cast<double>(grid.num_blocks()) * std::pow(kBlock * voxel, 3)};
}

int Bench(int n_pings, int beams, double voxel) {
  oculus::FireConfig cfg;
  cfg.range_m = 2.0;
  cfg.n_beams = beams;
  cfg.data_bits = 8;
  auto source = oculus::MakeSyntheticSource();
  std::vector<oculus::SonarImage> pings;
  for (int i = 0; i < n_pings; ++i) {
    oculus::SonarImage p = source->Render(cfg, beams, Timestamp(static_cast<int64_t>(i) * 25000000));
    p.elevation_aperture = oculus::ElevationAperture(cfg.freq);
    pings.push_back(std::move(p));
  }
  const BenchResult seq = RunBench(pings, voxel, false);
  const BenchResult par = RunBench(pings, voxel, true);
  const BenchResult shadow = RunBench(pings, voxel, true, true);
  // The previous method (no shadow from the sonar's own surfaces), same pings, same run.
  const BenchResult previous = RunBench(pings, voxel, true, true, false);
  std::printf("{\"pings\": %d, \"beams\": %d, \"ranges\": %d, \"voxel_m\": %.4f,\n", n_pings, beams,
              pings.front().n_ranges, voxel);
  std::printf(" \"pings_per_s_parallel\": %.1f, \"pings_per_s_sequential\": %.1f, \"parallel_speedup\": %.2f,\n",
              par.pings_per_s, seq.pings_per_s, par.pings_per_s / seq.pings_per_s);
  std::printf(" \"pings_per_s_parallel_with_camera_surface\": %.1f, \"realtime_ratio_with_camera_surface\": %.2f,\n",
              shadow.pings_per_s, shadow.pings_per_s / 40.0);
  std::printf(" \"pings_per_s_with_camera_surface_without_sonar_shadow\": %.1f, \"sonar_shadow_cost_ratio\": %.2f,\n",
              previous.pings_per_s, shadow.pings_per_s / previous.pings_per_s);
  std::printf(" \"realtime_ratio_vs_40hz\": %.2f, \"mapped_m3\": %.3f, \"bytes\": %zu, \"mb_per_m3\": %.1f}\n",
              par.pings_per_s / 40.0, par.mapped_m3, par.bytes, par.bytes / 1e6 / std::max(par.mapped_m3, 1e-9));
  return exit_code::kOk;
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_bench_fusion: acoustic occupancy update, parallel vs sequential (docs/fusion.md)"};
  int pings = 80, beams = 512;
  double voxel = 0.01;
  app.add_option("--pings", pings, "number of pings")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--beams", beams, "beams per ping")->check(CLI::IsMember({256, 512}))->capture_default_str();
  app.add_option("--voxel", voxel, "voxel size <m>")->check(CLI::Range(0.001, 0.5))->capture_default_str();
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{});  // logs on stderr, as in serdp_fuse; stdout is the JSON
  return Bench(pings, beams, voxel);
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_fusion", argc, argv, Run); }
