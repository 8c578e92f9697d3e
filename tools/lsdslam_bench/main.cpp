// lsdslam_bench: tracking / mapping ms per frame and whole-system frames/s on a rendered orbit.
// Usage: lsdslam_bench [--width 640] [--height 480] [--frames 150] [--options file.yaml]
// stdout: one table; exit 0, 2 on usage errors, 1 on failure.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <thread>

#include "core/error.h"
#include "core/exit_codes.h"
#include "lsdslam/slam_system.h"
#include "test_scene.h"

using namespace serdp::lsdslam;

namespace {

struct Result {
  double wall_s = 0;
  TimingStats timing;
  size_t tracked = 0;
  int keyframes = 0;
};

Result RunOnce(const PinholeCamera& cam, const std::vector<cv::Mat>& images, Options opt) {
  const auto t0 = std::chrono::steady_clock::now();
  SlamSystem slam(cam, opt);
  for (size_t i = 0; i < images.size(); ++i) slam.TrackFrame({i / 30.0, images[i], {}, nullptr});
  slam.Finish();
  Result r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.timing = slam.timing();
  r.tracked = slam.GetTrajectory().size();
  r.keyframes = slam.num_keyframes();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark the lsdslam core on a rendered orbit (sequential vs threaded)"};
  int width = 640, height = 480, frames = 150;
  std::string options_file;
  app.add_option("--width", width, "image width (multiple of 16)")->capture_default_str();
  app.add_option("--height", height, "image height (multiple of 16)")->capture_default_str();
  app.add_option("--frames", frames, "frames of the orbit (1.5 deg apart)")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  app.add_option("--options", options_file, "lsdslam options YAML")->check(CLI::ExistingFile);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), serdp::exit_code::kUsage);
  }
  try {
    Options base = options_file.empty() ? Options() : LoadOptions(options_file);
    const PinholeCamera cam = test::TestCamera(width, height);
    cam.Validate(kPyramidLevels);
    test::Scene scene;
    std::vector<cv::Mat> images;
    for (int i = 0; i < frames; ++i) {
      const double a = i * 1.5 * M_PI / 180.0;
      cv::Mat img;
      scene.Render(cam, test::LookAt({0.75 * std::sin(a), -0.15, -0.75 * std::cos(a)}, {0, 0, 0}), &img);
      images.push_back(img);
    }
    Options seq = base;
    seq.threaded = false;
    Options thr = base;
    thr.threaded = true;
    const Result s = RunOnce(cam, images, seq);
    const Result t = RunOnce(cam, images, thr);
    std::printf("lsdslam_bench %dx%d, %d frames, %u hardware threads\n", width, height, frames,
                std::thread::hardware_concurrency());
    std::printf("%-28s %12s %12s\n", "", "sequential", "threaded");
    std::printf("%-28s %12.2f %12.2f\n", "tracking ms/frame", s.timing.tracking_ms, t.timing.tracking_ms);
    std::printf("%-28s %12.2f %12.2f\n", "tracking frames/s", 1000.0 / s.timing.tracking_ms,
                1000.0 / t.timing.tracking_ms);
    std::printf("%-28s %12.2f %12.2f\n", "mapping ms/update", s.timing.mapping_ms, t.timing.mapping_ms);
    std::printf("%-28s %12.2f %12.2f\n", "keyframe create ms", s.timing.keyframe_create_ms,
                t.timing.keyframe_create_ms);
    std::printf("%-28s %12.2f %12.2f\n", "keyframe finalize ms", s.timing.keyframe_finalize_ms,
                t.timing.keyframe_finalize_ms);
    std::printf("%-28s %12.2f %12.2f\n", "constraint search ms", s.timing.constraint_search_ms,
                t.timing.constraint_search_ms);
    std::printf("%-28s %12.2f %12.2f\n", "optimization ms", s.timing.optimization_ms, t.timing.optimization_ms);
    std::printf("%-28s %12d %12d\n", "mapping updates", s.timing.mapping_updates, t.timing.mapping_updates);
    std::printf("%-28s %12d %12d\n", "keyframes", s.keyframes, t.keyframes);
    std::printf("%-28s %12zu %12zu\n", "tracked frames", s.tracked, t.tracked);
    std::printf("%-28s %12.2f %12.2f\n", "whole system frames/s", frames / s.wall_s, frames / t.wall_s);
    std::printf("%-28s %12s %12.2f\n", "threaded / sequential fps", "", s.wall_s / t.wall_s);
    return 0;
  } catch (const serdp::InvalidArgument& e) {
    std::fprintf(stderr, "lsdslam_bench: %s\n", e.what());
    return serdp::exit_code::kUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lsdslam_bench: %s\n", e.what());
    return serdp::exit_code::kFailure;
  }
}
