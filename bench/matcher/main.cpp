// serdp_bench_matcher: serdp's dense SGM matcher (the depth the stereo map fuses) against
// OpenCV SGBM_3WAY with issue 16's settings, on the same pairs in the same run: median ms of
// interleaved repeats and their ratio, with bad-2 and ground-truth coverage for the record.
// Pairs: Middlebury cone (64 px) and Cloth3 (128 px) from --data, and a rendered 640x480 tank
// pair searched to 0.25 m (the SLAM's default range; --no-sim skips it).
//   serdp_bench_matcher [--data DIR] [--repeat 15] [--only dense|sgbm] [--no-sim] [--paths N]
//                       [--max-volume-cells C]
// stdout: one JSON object per pair. Exit codes as every tool (docs/cli.md): 66 data missing.
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/run_tool.h"
#include "core/error_kinds.h"
#include "core/exit_codes.h"
#include "core/stats.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/sgm.h"
#include "sim/camera_renderer.h"
#include "sim/motion.h"
#include "sim/scene.h"

namespace {

using namespace serdp;
using namespace serdp::lsdslam::stereo;
namespace fs = std::filesystem;

struct Pair {
  std::string name;
  cv::Mat left, right, gt;  // gt: CV_32F disparity, 0 = unknown
  int max_disp = 0;
};

cv::Mat Read(const fs::path& p, int flags) {
  cv::Mat m = cv::imread(p.string(), flags);
  if (m.empty()) throw NoInputError("cannot read " + p.string() + " (set --data to the shared data folder)");
  return m;
}

Pair Middlebury(const fs::path& dir, const std::string& name, const char* l, const char* r, const char* gt,
                double scale, int max_disp) {
  Pair p{name, Read(dir / l, cv::IMREAD_GRAYSCALE), Read(dir / r, cv::IMREAD_GRAYSCALE), {}, max_disp};
  Read(dir / gt, cv::IMREAD_UNCHANGED).convertTo(p.gt, CV_32F, 1.0 / scale);
  return p;
}

// The simulator's tank at 640x480 from one viewpoint, pinhole (already rectified), with its GT.
Pair SimPair() {
  sim::SceneSpec spec = sim::DefaultTankScene();
  spec.tank.texture_resolution = 0.002;
  const sim::Scene scene(spec);
  sim::StereoRigOptions rig;
  rig.width = 640;
  rig.height = 480;
  rig.dist = {0, 0, 0, 0, 0};
  const sim::StereoRenderer renderer(scene, rig);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d eye(0.5, -0.4, 0.45);
  pose.linear() = sim::LookRotation(Eigen::Vector3d(0.1, 0.15, 0) - eye);
  pose.translation() = eye;
  const sim::StereoFrame f = renderer.Render(sim::FixedMotion(pose), 0, 11, 0);
  Pair p{"sim_tank_640x480", f.left, f.right, f.disparity, 0};
  p.max_disp = MaxDisparityForDepth(renderer.calibration().left.fx, rig.baseline, 0.25, rig.width);
  return p;
}

double TimeMs(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void Bench(const Pair& p, int repeat, const std::string& only, int paths, double max_volume) {
  SgmOptions go;
  if (paths > 0) go.paths = paths;
  if (max_volume > 0) go.max_volume_cells = max_volume;
  go.max_disparity = p.max_disp;
  SgbmOptions so;
  so.max_disparity = p.max_disp;
  DisparityMap dense, sgbm;
  const bool run_dense = only != "sgbm", run_sgbm = only != "dense";
  auto f_dense = [&] { dense = ComputeSgmDisparity(p.left, p.right, go); };
  auto f_sgbm = [&] { sgbm = ComputeSgbmDisparity(p.left, p.right, so); };
  if (run_dense) f_dense();  // warm-up: thread pool, workspace
  if (run_sgbm) f_sgbm();
  std::vector<double> ms_dense, ms_sgbm;
  // Interleaved, so a change of machine load hits both alike.
  for (int i = 0; i < repeat; ++i) {
    if (run_dense) ms_dense.push_back(TimeMs(f_dense));
    if (run_sgbm) ms_sgbm.push_back(TimeMs(f_sgbm));
  }
  std::printf(
      "{\"pair\": \"%s\", \"size\": \"%dx%d\", \"max_disp\": %d, \"repeat\": %d, \"simd\": \"%s\", \"paths\": %d",
      p.name.c_str(), p.left.cols, p.left.rows, p.max_disp, repeat, SgmUsesAvx2() ? "avx2" : "sse2", go.paths);
  if (run_dense) {
    const DisparityScore s = ScoreDisparity(dense.disparity, p.gt);
    std::printf(",\n \"dense_ms\": %.2f, \"dense_bad2\": %.4f, \"dense_gt_coverage\": %.3f", Median(ms_dense), s.bad2,
                s.gt_coverage);
  }
  if (run_sgbm) {
    const DisparityScore s = ScoreDisparity(sgbm.disparity, p.gt);
    std::printf(",\n \"sgbm3way_ms\": %.2f, \"sgbm3way_bad2\": %.4f, \"sgbm3way_gt_coverage\": %.3f", Median(ms_sgbm),
                s.bad2, s.gt_coverage);
  }
  if (run_dense && run_sgbm) std::printf(",\n \"ratio_dense_over_sgbm3way\": %.3f", Median(ms_dense) / Median(ms_sgbm));
  std::printf("}\n");
  std::fflush(stdout);
}

fs::path DefaultData() {
  if (const char* s = std::getenv("SERDP_SHARED_DIR")) return fs::path(s) / "data";
  return "../shared/data";
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_bench_matcher: dense SGM vs OpenCV SGBM_3WAY, same pairs, same run (docs/stereo.md)"};
  std::string data = DefaultData().string(), only;
  int repeat = 15;
  bool no_sim = false;
  int paths = 0;
  double max_volume = 0;
  app.add_option("--data", data, "shared data folder (holds middlebury/)")->capture_default_str();
  app.add_option("--repeat", repeat, "timed runs per method and pair (median)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--only", only, "time one method only (for a profiler)")->check(CLI::IsMember({"dense", "sgbm"}));
  app.add_flag("--no-sim", no_sim, "skip the rendered 640x480 pair");
  app.add_option("--paths", paths, "dense: SGM paths (3, 4 or 8) instead of the default");
  app.add_option("--max-volume-cells", max_volume,
                 "dense: match at half resolution above this many cells (default SgmOptions')")
      ->check(CLI::PositiveNumber);
  tools::Parse(app, argc, argv);
  const fs::path mb = fs::path(data) / "middlebury";
  std::vector<Pair> pairs = {
      Middlebury(mb, "cone", "cone/im2.png", "cone/im6.png", "cone/disp2.png", 4.0, 64),
      Middlebury(mb, "Cloth3", "Cloth3/view1.png", "Cloth3/view5.png", "Cloth3/disp1.png", 2.0, 128)};
  if (!no_sim) pairs.push_back(SimPair());
  for (const Pair& p : pairs) Bench(p, repeat, only, paths, max_volume);
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_matcher", argc, argv, Run); }
