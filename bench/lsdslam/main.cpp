// serdp_bench_lsdslam: tracking / mapping ms per frame and whole-system frames/s on a rendered
// orbit; the fast tracking path against the reference path, sequential against threaded.
// Usage: serdp_bench_lsdslam [--width 640] [--height 480] [--frames 150] [--options file.yaml]
// stdout: one table; exit codes as every tool (docs/cli.md).
#include <CLI/CLI.hpp>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include "common/run_tool.h"
#include "lsdslam/depth_map.h"
#include "lsdslam/slam_system.h"
#include "lsdslam/tracker.h"
#include "scene.h"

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

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double WallMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct TrackBench {
  double wall_ms = 0, cpu_ms = 0;  // per frame
  int iterations = 0;              // per frame
  double max_t_diff = 0;           // vs the other path (m)
  std::vector<SE3> poses;
};

// Odometry on the keyframe `kf` (ground-truth depth) for every frame, `passes` times.
template <typename F>
TrackBench BenchTracking(const TrackingReference& ref, const std::vector<std::shared_ptr<Frame>>& frames,
                         const Options& opt, int passes, F&& track) {
  TrackBench b;
  const double w0 = WallMs(), c0 = ThreadCpuMs();
  long its = 0;
  for (int p = 0; p < passes; ++p) {
    SE3 guess;
    b.poses.clear();
    for (const auto& f : frames) {
      const TrackingResult r =
          track(ref, *f, guess, opt, AlignmentLevels{opt.tracking_coarsest_level, opt.tracking_finest_level});
      guess = r.target_from_ref.Rigid();
      b.poses.push_back(guess);
      its += r.iterations;
    }
  }
  const double n = static_cast<double>(passes) * frames.size();
  b.wall_ms = (WallMs() - w0) / n;
  b.cpu_ms = (ThreadCpuMs() - c0) / n;
  b.iterations = static_cast<int>(its / n);
  return b;
}

int Run(int argc, char** argv) {
  CLI::App app{"Benchmark the lsdslam core on a rendered orbit (sequential vs threaded)"};
  int width = 640, height = 480, frames = 150, track_frames = 10, passes = 5;
  std::string options_file;
  bool tracking_only = false;
  app.add_option("--width", width, "image width (multiple of 16)")->capture_default_str();
  app.add_option("--height", height, "image height (multiple of 16)")->capture_default_str();
  app.add_option("--frames", frames, "frames of the orbit (1.5 deg apart)")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  app.add_option("--track-frames", track_frames,
                 "frames tracked against the first one (ground-truth depth) in the tracking-only part")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--passes", passes, "repetitions of the tracking-only part")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_flag("--tracking-only", tracking_only, "skip the whole-system runs");
  app.add_option("--options", options_file, "lsdslam options YAML")->check(CLI::ExistingFile);
  serdp::tools::Parse(app, argc, argv);
  Options base = options_file.empty() ? Options() : LoadOptions(options_file);
  const PinholeCamera cam = bench::TestCamera(width, height);
  cam.Validate(kPyramidLevels);
  bench::Scene scene;
  std::vector<cv::Mat> images;
  for (int i = 0; i < frames; ++i) {
    const double a = i * 1.5 * M_PI / 180.0;
    cv::Mat img;
    scene.Render(cam, bench::LookAt({0.75 * std::sin(a), -0.15, -0.75 * std::cos(a)}, {0, 0, 0}), &img);
    images.push_back(img);
  }
  // Tracking only: keyframe = frame 0 with semi-dense ground-truth depth, odometry over the next
  // frames with the fast path and the reference (double, unbatched) path, same frames, same run.
  {
    cv::Mat img0;
    ImageF gt;
    const double a0 = 0;
    scene.Render(cam, bench::LookAt({0.75 * std::sin(a0), -0.15, -0.75 * std::cos(a0)}, {0, 0, 0}), &img0, &gt);
    auto kf = std::make_shared<Frame>(0, 0.0, cam, img0);
    ImageF var(cam.width, cam.height, -1.f);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        if (kf->max_gradient(0)(x, y) > base.min_use_grad && gt(x, y) > 0) var(x, y) = base.var_gt_init_initial;
    DepthMap dm(cam, base);
    dm.InitializeFromDepth(kf, gt, var);
    const auto ref = MakeTrackingReference(*kf, *kf->depth());
    std::vector<std::shared_ptr<Frame>> tf;
    const int nt = std::min(track_frames, frames - 1);
    for (int i = 1; i <= nt; ++i)
      tf.push_back(std::make_shared<Frame>(i, i / 30.0, cam, images[static_cast<size_t>(i)]));
    // Frame construction in steady state (buffers recycled, as in the running system), with the
    // gradients of the tracked levels (built on first access; level 0's only if tracked).
    const double fb0 = WallMs(), fc0 = ThreadCpuMs();
    float sink = 0;
    for (int i = 1; i <= nt; ++i) {
      Frame f(i, i / 30.0, cam, images[static_cast<size_t>(i)]);
      for (int l = base.tracking_coarsest_level; l >= base.tracking_finest_level; --l) sink += f.tracking_gx(l).data[0];
    }
    if (sink != 0) std::printf("(unexpected border gradient %g)\n", static_cast<double>(sink));
    const double frame_wall = (WallMs() - fb0) / nt, frame_cpu = (ThreadCpuMs() - fc0) / nt;
    TrackBench fast = BenchTracking(*ref, tf, base, passes, TrackSE3);
    TrackBench refp = BenchTracking(*ref, tf, base, passes, TrackSE3Reference);
    for (size_t i = 0; i < fast.poses.size(); ++i)
      fast.max_t_diff = std::max(fast.max_t_diff, (fast.poses[i].translation() - refp.poses[i].translation()).norm());
    std::printf("tracking only: %dx%d, levels %d..%d, %zu points at level %d, %d frames x %d passes\n", width, height,
                base.tracking_coarsest_level, base.tracking_finest_level,
                ref->points[static_cast<size_t>(base.tracking_finest_level)].size(), base.tracking_finest_level, nt,
                passes);
    std::printf("%-28s %12s %12s %12s\n", "", "fast", "reference", "ratio");
    std::printf("%-28s %12.2f %12.2f %12.2f\n", "tracking ms/frame (wall)", fast.wall_ms, refp.wall_ms,
                refp.wall_ms / fast.wall_ms);
    std::printf("%-28s %12.2f %12.2f %12.2f\n", "tracking ms/frame (cpu)", fast.cpu_ms, refp.cpu_ms,
                refp.cpu_ms / fast.cpu_ms);
    std::printf("%-28s %12.1f %12.1f\n", "tracking frames/s (cpu)", 1000.0 / fast.cpu_ms, 1000.0 / refp.cpu_ms);
    std::printf("%-28s %12d %12d\n", "LM iterations/frame", fast.iterations, refp.iterations);
    std::printf("%-28s %12.4f\n", "max |t_fast - t_ref| mm", fast.max_t_diff * 1e3);
    std::printf("%-28s %12.2f %12.2f\n", "frame build ms (wall, cpu)", frame_wall, frame_cpu);
  }
  if (tracking_only) return 0;
  Options seq = base;
  seq.threaded = false;
  Options thr = base;
  thr.threaded = true;
  const Result s = RunOnce(cam, images, seq);
  const Result t = RunOnce(cam, images, thr);
  std::printf("serdp_bench_lsdslam %dx%d, %d frames, %u hardware threads\n", width, height, frames,
              std::thread::hardware_concurrency());
  std::printf("%-28s %12s %12s\n", "", "sequential", "threaded");
  std::printf("%-28s %12.2f %12.2f\n", "tracking ms/frame", s.timing.tracking_ms, t.timing.tracking_ms);
  std::printf("%-28s %12.2f %12.2f\n", "tracking frames/s", 1000.0 / s.timing.tracking_ms,
              1000.0 / t.timing.tracking_ms);
  std::printf("%-28s %12.2f %12.2f\n", "tracking ms/frame (cpu)", s.timing.tracking_cpu_ms, t.timing.tracking_cpu_ms);
  std::printf("%-28s %12.2f %12.2f\n", "frame build ms", s.timing.frame_build_ms, t.timing.frame_build_ms);
  std::printf("%-28s %12.2f %12.2f\n", "mapping ms/update", s.timing.mapping_ms, t.timing.mapping_ms);
  std::printf("%-28s %12.2f %12.2f\n", "mapping ms/update (cpu)", s.timing.mapping_cpu_ms, t.timing.mapping_cpu_ms);
  std::printf("%-28s %12.2f %12.2f\n", "keyframe create ms", s.timing.keyframe_create_ms, t.timing.keyframe_create_ms);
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
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_lsdslam", argc, argv, Run); }
