// serdp_fuse: sonar (+ vision) occupancy fusion on a data set, and its benchmark.
//   serdp_fuse --bench [--pings N] [--beams 512] [--voxel M]
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "core/error.h"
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

BenchResult RunBench(const std::vector<fusion::PolarSonarImage>& pings, double voxel, bool parallel) {
  fusion::VoxelGrid grid(fusion::VoxelGridOptions{.voxel_size = voxel});
  fusion::AcousticOptions opt;
  opt.parallel = parallel;
  const Eigen::AlignedBox3d bounds(Eigen::Vector3d(-1.0, -0.5, 0.0), Eigen::Vector3d(1.0, 1.0, 2.2));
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
  std::vector<fusion::PolarSonarImage> pings;
  for (int i = 0; i < n_pings; ++i) {
    const oculus::SonarImage s = source->Render(cfg, beams, Timestamp(static_cast<int64_t>(i) * 25000000));
    fusion::PolarSonarImage p;
    p.n_ranges = s.n_ranges;
    p.n_beams = s.n_beams;
    p.range_resolution = s.range_resolution;
    p.elevation_aperture = oculus::ElevationAperture(cfg.freq);
    for (int16_t b : s.bearings) p.bearings.push_back(b * 0.01 * M_PI / 180.0);
    p.intensity = s.intensity;
    pings.push_back(std::move(p));
  }
  const BenchResult seq = RunBench(pings, voxel, false);
  const BenchResult par = RunBench(pings, voxel, true);
  std::printf("{\"pings\": %d, \"beams\": %d, \"ranges\": %d, \"voxel_m\": %.4f,\n", n_pings, beams,
              pings.front().n_ranges, voxel);
  std::printf(" \"pings_per_s_parallel\": %.1f, \"pings_per_s_sequential\": %.1f, \"parallel_speedup\": %.2f,\n",
              par.pings_per_s, seq.pings_per_s, par.pings_per_s / seq.pings_per_s);
  std::printf(" \"realtime_ratio_vs_40hz\": %.2f, \"mapped_m3\": %.3f, \"bytes\": %zu, \"mb_per_m3\": %.1f}\n",
              par.pings_per_s / 40.0, par.mapped_m3, par.bytes, par.bytes / 1e6 / std::max(par.mapped_m3, 1e-9));
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"serdp_fuse: sonar + vision occupancy fusion"};
  bool bench = false;
  int pings = 80, beams = 512, verbosity = 0;
  double voxel = 0.01;
  app.add_flag("--bench", bench, "benchmark the acoustic update (pings/s, memory per m^3)");
  app.add_option("--pings", pings, "benchmark: number of pings")->check(CLI::Range(1, 100000));
  app.add_option("--beams", beams, "benchmark: beams per ping")->check(CLI::IsMember({256, 512}));
  app.add_option("--voxel", voxel, "voxel size <m>")->check(CLI::Range(0.001, 0.5));
  app.add_flag("-v", verbosity, "more logging");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), exit_code::kUsage);
  }
  InitLogging({verbosity});
  try {
    if (bench) return Bench(pings, beams, voxel);
    std::fprintf(stderr, "serdp_fuse: nothing to do (use --bench)\n");
    return exit_code::kUsage;
  } catch (const InvalidArgument& e) {
    std::fprintf(stderr, "serdp_fuse: %s\n", e.what());
    return exit_code::kUsage;
  } catch (const Error& e) {
    std::fprintf(stderr, "serdp_fuse: %s\n", e.what());
    return exit_code::kFailure;
  }
}
