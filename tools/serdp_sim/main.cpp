// serdp_sim: writes a synthetic test-tank data set (EuRoC layout + Oculus pings + ground truth),
// or benchmarks the renderer. See docs/sim.md.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <thread>

#include "common/run_tool.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/trajectory.h"
#include "core/yaml.h"
#include "sim/dataset.h"
#include "sim/motion.h"

namespace {

bool ParseSize(const std::string& s, int* w, int* h) {
  static const std::regex re(R"((\d{2,5})x(\d{2,5}))");
  std::smatch m;
  if (!std::regex_match(s, m, re)) return false;
  *w = std::stoi(m[1]);
  *h = std::stoi(m[2]);
  return true;
}

// The options the data set was written with, in its folder.
template <class T>
void SaveOptions(const T& options, const std::filesystem::path& dir) {
  serdp::YamlWriter y;
  options.Describe(y);
  y.Save(dir / "options.yaml");
}

int Run(int argc, char** argv) {
  using namespace serdp;
  CLI::App app{"Synthetic test tank: stereo cameras + Oculus M1200d sonar with exact ground truth"};
  std::string scene = "tank", trajectory = "orbit", size = "640x480", out_dir, sonar_mode = "hf";
  int frames = 100, beams = 512, verbosity = 0;
  double fps = 30, sonar_rate = 10, turbidity = 0, sonar_range = 2.0, exposure_time = 0, wobble = 0, orbit_deg = 0;
  double baseline = 0, focal = 0, hfov = 0, arm_radius = 0, head_height = 0, exposure = 0;
  double light_power = -1, ambient = -1;
  uint64_t seed = 1;
  bool bench = false, no_depth = false, no_ply = false, quiet = false, force = false;
  app.add_option("--scene", scene, "tank | gravel | cad | calib-target | scene YAML file")->capture_default_str();
  app.add_option("--trajectory", trajectory, "orbit (gantry) | TUM file (left camera, world frame)")
      ->capture_default_str();
  app.add_option("--frames", frames, "stereo frames to render")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--fps", fps, "camera frame rate [Hz]")->capture_default_str()->check(CLI::Range(0.1, 1000.0));
  app.add_option("--size", size, "image size WxH (e.g. 640x480, 1920x1080)")->capture_default_str();
  app.add_option("--sonar-rate", sonar_rate, "pings per second (0 = none)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--turbidity", turbidity, "water attenuation coefficient [1/m] (0 = clear)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 20.0));
  app.add_option("--baseline", baseline, "stereo baseline [m] (default 0.15)")->check(CLI::Range(0.01, 2.0));
  auto* focal_opt =
      app.add_option("--focal", focal, "focal length [px] (default 0.85 x width)")->check(CLI::Range(10.0, 100000.0));
  app.add_option("--hfov", hfov, "horizontal field of view [deg] instead of --focal")
      ->check(CLI::Range(10.0, 150.0))
      ->excludes(focal_opt);
  app.add_option("--exposure", exposure, "gain on radiance (default 1; cad: 0.2)")->check(CLI::Range(0.01, 100.0));
  app.add_option("--light-power", light_power, "radiance of each head light on white at 1 m (default 0.5; 0 = off)")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--ambient", ambient, "non-directional light, fraction of white (default 0.03)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--arm-radius", arm_radius, "gantry arm radius [m] (default 0.75; cad: 0.3)")
      ->check(CLI::Range(0.05, 5.0));
  app.add_option("--head-height", head_height, "camera height above the fiducial [m] (default 0.55; cad: 0.25)")
      ->check(CLI::Range(0.05, 5.0));
  app.add_option("--seed", seed, "noise seed (same seed, same bytes)")->capture_default_str();
  app.add_option("-o,--output", out_dir, "output directory");
  app.add_option("--sonar-mode", sonar_mode, "hf (2.1 MHz, 60 deg) | lf (1.2 MHz, 130 deg)")
      ->capture_default_str()
      ->check(CLI::IsMember({"hf", "lf"}));
  app.add_option("--beams", beams, "sonar beams (256 | 512)")->capture_default_str()->check(CLI::IsMember({256, 512}));
  app.add_option("--sonar-range", sonar_range, "sonar max range [m]")->capture_default_str();
  app.add_option("--exposure-time", exposure_time, "shutter time for motion blur [s] (0 = none)")
      ->capture_default_str();
  app.add_option("--orbit-deg", orbit_deg,
                 "gantry arm sweep [deg] over the run (360 = a survey around the tank); default min(120, 15 deg/s)")
      ->check(CLI::Range(0.0, 720.0));
  app.add_option("--wobble", wobble, "gantry wobble amplitude [deg] (position wobble = deg * 1 mm)")
      ->capture_default_str();
  app.add_flag("--no-depth", no_depth, "do not write the depth/disparity ground truth images");
  app.add_flag("--no-ply", no_ply, "do not write scene.ply");
  app.add_flag("--bench", bench, "measure stereo fps (640x480, 1280x720) and pings/s; writes nothing");
  app.add_flag("-v,--verbose", verbosity, "more logging (-vv for trace)");
  app.add_flag("-q,--quiet", quiet, "warnings only, no progress bar");
  app.add_flag("--force", force, "write into a non-empty -o folder, removing the earlier data set there first");
  app.footer(
      "Exit codes: 0 ok, 2 usage, 65 bad scene/trajectory file, 66 input missing, 73 cannot create output (or it "
      "is not empty, without --force), "
      "74 I/O error, 1 other.");
  tools::Parse(app, argc, argv);
  InitLogging({quiet ? -1 : verbosity});

  sim::SensorHeadOptions head;
  if (!ParseSize(size, &head.cameras.width, &head.cameras.height))
    throw InvalidArgument("--size must be WxH, e.g. 640x480 (got '" + size + "')");
  sim::ApplyScenePreset(scene, &head);
  if (baseline > 0) head.cameras.baseline = baseline;
  if (focal > 0) head.cameras.focal_px = focal;
  if (hfov > 0) head.cameras.focal_px = head.cameras.width / 2.0 / std::tan(hfov * 3.14159265358979323846 / 360.0);
  if (exposure > 0) head.cameras.exposure = exposure;
  if (light_power >= 0) head.cameras.light_power = light_power;
  if (ambient >= 0) head.cameras.ambient = ambient;
  if (arm_radius > 0) head.gantry.arm_radius = arm_radius;
  if (head_height > 0) head.gantry.head_height = head_height;
  head.cameras.fps = fps;
  head.cameras.turbidity = turbidity;
  head.cameras.exposure_time = exposure_time;
  head.sonar_rate = sonar_rate;
  head.seed = seed;
  head.sonar.mode = sonar_mode == "lf" ? sim::SonarMode::kLowFrequency : sim::SonarMode::kHighFrequency;
  head.sonar.beams = beams;
  head.sonar.max_range = sonar_range;
  head.extrinsic = sim::DefaultSonarExtrinsic(head.cameras.baseline);
  // Within the gantry's limits (sim/motion.h): at most 120 deg, at up to 15 deg/s.
  head.gantry = sim::OrbitGantry(frames / fps, orbit_deg, head.gantry);
  head.gantry.wobble_deg = wobble;
  head.gantry.wobble_m = wobble * 0.001;

  if (bench) {
    const auto results = sim::RunBenchmark(head);
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    std::printf("%-30s %10s %11s %11s %7s %9s %11s\n", "case", "size", "parallel/s", "1-thread/s", "ratio", "cpu-ms",
                "idle-est/s");
    for (const auto& r : results) {
      std::printf("%-30s %5dx%-5d %11.2f %11.2f %7.2f %9.1f %11.1f\n", r.what.c_str(), r.width, r.height,
                  r.rate_parallel, r.rate_sequential, r.rate_parallel / r.rate_sequential, 1e3 * r.cpu_per_item,
                  cores / r.cpu_per_item);
    }
    std::printf("(idle-est = %u cores / cpu time per item: the rate on an otherwise idle machine)\n", cores);
    return exit_code::kOk;
  }
  if (out_dir.empty()) throw InvalidArgument("-o DIR is required (or --bench)");
  CheckOutput(out_dir, OutputKind::kFolder, force, {scene, trajectory}, "-o");
  if (force) sim::RemoveDataset(out_dir);  // no stale frames of an earlier run mixed in
  if (scene == "calib-target") {
    sim::CalibTargetOptions co;
    co.head = head;
    co.frames = frames;
    co.quiet = quiet;
    const auto sum = sim::WriteCalibTargetDataset(co, out_dir);
    SaveOptions(co, out_dir);
    std::printf("%s: %lld calibration-target frames, %lld pings\n", out_dir.c_str(), static_cast<long long>(sum.frames),
                static_cast<long long>(sum.pings));
    return exit_code::kOk;
  }
  if (scene != "tank" && scene != "gravel" && scene != "cad" && !std::filesystem::exists(scene))
    throw NoInputError("scene file not found: " + scene);
  head.scene = sim::LoadSceneSpec(scene);
  if (trajectory != "orbit") {
    if (!std::filesystem::exists(trajectory)) throw NoInputError("trajectory file not found: " + trajectory);
    head.trajectory = ReadTumTrajectory(trajectory);
  }
  sim::DatasetOptions dopt;
  dopt.head = head;
  dopt.frames = frames;
  dopt.write_depth = !no_depth;
  dopt.write_ply = !no_ply;
  dopt.quiet = quiet;
  const auto sum = sim::WriteDataset(dopt, out_dir);
  SaveOptions(dopt, out_dir);
  std::printf("%s: %lld frames, %lld pings (%.1f MB sonar), %.2f s\n", out_dir.c_str(),
              static_cast<long long>(sum.frames), static_cast<long long>(sum.pings), sum.ping_bytes / 1e6, sum.seconds);
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_sim", argc, argv, Run); }
