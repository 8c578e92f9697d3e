// serdp_bench_stereo_slam: metric stereo SLAM throughput on a recorded (e.g. serdp_sim) EuRoC
// set: sequential and threaded offline on preloaded frames, and real time read from the files
// through input::StereoFeed as lsd_slam_cli --realtime (paced at the timestamps, stale pairs
// skipped undecoded, decoding included), each with fps, process CPU ms per frame, per-stage ms and
// p50/p99 tracking latency. The peer, measured before each mode in the same run: OpenCV
// SGBM_3WAY (issue 16's settings, the SLAM's disparity range) on the first rectified pair; each
// mode prints its process CPU ms per processed frame over SGBM's CPU ms per pair (CPU time, so
// the ratio holds on a loaded machine; wall times do not).
//   serdp_bench_stereo_slam MAV0 [--frames N] [--repeat R] [--modes sequential,threaded,realtime]
//                           [--options options.yaml] [--gt groundtruth.tum] [--mean-downsample K]
// Then (--modes ... ,stages) the real-time tracking path's per-frame stages on the caller thread,
// thread CPU ms per frame, each against its peer in the same loop (frames alternate): left
// rectify, normalisation with the real-time mean (and with the exact one; peer: the OpenCV-
// expression reference, exact), frame build with the gradients
// of the tracked levels (peer: every level's gradients and max-gradient, the eager build). The
// tracker itself against its reference: serdp_bench_lsdslam.
// stdout: one JSON object per mode. Exit codes as every tool (docs/cli.md): 66 input missing.
#include <CLI/CLI.hpp>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_tool.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/output.h"
#include "core/stats.h"
#include "eval/report.h"
#include "input/stereo_feed.h"
#include "input/stereo_source.h"
#include "lsdslam/frame.h"
#include "lsdslam/options.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/illumination.h"
#include "lsdslam/stereo/rectifier.h"
#include "lsdslam/stereo/stereo_slam.h"

namespace {

using namespace serdp;
using namespace serdp::lsdslam::stereo;
using Clock = std::chrono::steady_clock;

double ProcessCpuMs() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return (u.ru_utime.tv_sec + u.ru_stime.tv_sec) * 1e3 + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-3;
}

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string one;
  f >> one;
  return one.empty() ? "null" : one;
}

struct PeerMs {
  double wall = 0, cpu = 0;  // median wall ms, mean process CPU ms per run
};

// SGBM_3WAY on the rectified pair, `repeat` runs after a warm-up.
PeerMs SgbmMs(const cv::Mat& l, const cv::Mat& r, int max_disp, int repeat) {
  SgbmOptions so;
  so.max_disparity = max_disp;
  ComputeSgbmDisparity(l, r, so);
  std::vector<double> ms;
  const double c0 = ProcessCpuMs();
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = Clock::now();
    ComputeSgbmDisparity(l, r, so);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return {Median(ms), (ProcessCpuMs() - c0) / repeat};
}

struct BenchArgs {
  std::string dir, options_yaml, gt;
  int frames = 0;           // 0 = all
  int mean_downsample = 0;  // 0 = the defaults
};

void RunMode(const std::string& mode, const StereoCalibration& calib, const std::vector<input::StereoInputFrame>& in,
             const BenchArgs& args, const PeerMs& sgbm) {
  StereoSlamOptions so;
  const std::string& options_yaml = args.options_yaml;
  if (args.mean_downsample > 0)
    so.illumination_mean_downsample = so.realtime_illumination_mean_downsample = args.mean_downsample;
  if (!options_yaml.empty()) so.slam = lsdslam::LoadOptions(options_yaml);
  so.slam.threaded = mode != "sequential";
  so.slam.block_until_mapped = mode != "realtime";
  const std::string load0 = LoadAverage();
  StereoSlam slam(calib, so);
  const double c0 = ProcessCpuMs();
  const auto w0 = Clock::now();
  int processed = 0, paced_drops = 0;
  if (mode == "realtime") {  // lsd_slam_cli --realtime's feed: the same pacing and skipping rules
    auto src = input::OpenEurocSource(args.dir);
    input::StereoFeed feed(*src, {true, args.frames});
    while (auto f = feed.Next({}, [&] { slam.NoteSkippedFrames(1); })) {
      slam.ProcessFrame(f->timestamp, f->left, f->right);
      ++processed;
    }
    feed.Stop();
    paced_drops = static_cast<int>(feed.counts().skipped);
  } else {
    for (const auto& f : in) {
      slam.ProcessFrame(f.timestamp, f.left, f.right);
      ++processed;
    }
  }
  slam.Finish();
  const double wall_s = std::chrono::duration<double>(Clock::now() - w0).count();
  const double cpu_ms = ProcessCpuMs() - c0;
  const StereoTiming t = slam.timing();
  const int dropped = paced_drops + t.slam.frames_dropped;
  const int tracked = processed - t.slam.frames_dropped;
  const double per_frame = cpu_ms / std::max(tracked, 1);
  std::printf(
      "{\"mode\": \"%s\", \"load_avg\": [%s, %s], \"frames\": %zu, \"processed\": %d, \"dropped\": %d, "
      "\"processed_share\": %.3f, \"keyframes_created\": %d,\n \"wall_s\": %.2f, \"fps\": %.2f, "
      "\"cpu_ms_per_processed_frame\": %.1f, \"latency_ms\": {\"p50\": %.1f, \"p99\": %.1f},\n \"stage_ms\": "
      "{\"rectify\": %.1f, \"normalise\": %.1f, \"stereo\": %.1f, \"frame_build\": %.1f, \"tracking\": %.1f, "
      "\"tracking_cpu\": %.1f, "
      "\"mapping\": %.1f, \"mapping_cpu\": %.1f, \"keyframe_create\": %.1f, \"keyframe_finalize\": %.1f, "
      "\"constraint_search\": %.1f},\n \"sgbm3way_ms\": %.1f, \"sgbm3way_cpu_ms\": %.1f, "
      "\"cpu_per_frame_over_sgbm3way_cpu\": %.2f}\n",
      mode.c_str(), load0.c_str(), LoadAverage().c_str(), in.size(), tracked, dropped,
      static_cast<double>(tracked) / std::max<size_t>(in.size(), 1), t.slam.keyframes_created, wall_s,
      tracked / std::max(wall_s, 1e-9), per_frame, t.latency_p50_ms, t.latency_p99_ms, t.rectify_ms, t.normalise_ms,
      t.stereo_ms, t.slam.frame_build_ms, t.slam.tracking_ms, t.slam.tracking_cpu_ms, t.slam.mapping_ms,
      t.slam.mapping_cpu_ms, t.slam.keyframe_create_ms, t.slam.keyframe_finalize_ms, t.slam.constraint_search_ms,
      sgbm.wall, sgbm.cpu, per_frame / std::max(sgbm.cpu, 1e-9));
  if (!args.gt.empty()) std::printf(" %s\n", eval::EvaluateTrajectory(args.gt, slam.GetTrajectory()).summary.c_str());
  std::fflush(stdout);
}

// Thread CPU ms per frame of the real-time tracking path's stages before the tracker, each with
// its peer on the same frame right after it.
void RunStages(const StereoCalibration& calib, const std::vector<input::StereoInputFrame>& in) {
  const StereoSlamOptions so;
  const StereoRectifier rect(calib);
  const RectifiedGeometry& g = rect.Geometry();
  lsdslam::PinholeCamera cam{g.width, g.height, g.f, g.f, g.cx, g.cy};
  const double sigma = so.illumination_sigma_px * g.width / 320.0, blur = so.tracking_blur_px * g.width / 320.0;
  const bool split = !so.tracking_blur_maps;
  int finest = so.slam.tracking_finest_level;  // as StereoSlam in real time
  while (finest < so.slam.tracking_coarsest_level && (g.width >> finest) >= 2 * so.realtime_tracking_max_width_px)
    ++finest;
  double rect_ms = 0, norm_ms = 0, norm_exact_ms = 0, norm_ref_ms = 0, build_ms = 0, build_eager_ms = 0;
  float sink = 0;  // keeps the lazy builds observable
  const std::string load0 = LoadAverage();
  for (size_t i = 0; i < in.size(); ++i) {
    double c = ThreadCpuMs();
    cv::Mat lr;
    rect.Rectify(in[i].left, cv::Mat(), &lr, nullptr);
    rect_ms += ThreadCpuMs() - c;
    c = ThreadCpuMs();
    const lsdslam::stereo::detail::SlamImages a =
        lsdslam::stereo::detail::NormalisedImages(lr, sigma, blur, split, so.realtime_illumination_mean_downsample);
    norm_ms += ThreadCpuMs() - c;
    c = ThreadCpuMs();
    lsdslam::stereo::detail::NormalisedImages(lr, sigma, blur, split, 1);
    norm_exact_ms += ThreadCpuMs() - c;
    c = ThreadCpuMs();
    const lsdslam::stereo::detail::SlamImages b =
        lsdslam::stereo::detail::NormalisedImagesReference(lr, sigma, blur, split);
    norm_ref_ms += ThreadCpuMs() - c;
    c = ThreadCpuMs();
    {
      lsdslam::Frame f(static_cast<int>(i), in[i].timestamp, cam, a.mapping, a.tracking);
      for (int l = so.slam.tracking_coarsest_level; l >= finest; --l) sink += f.tracking_gx(l).data[0];
      build_ms += ThreadCpuMs() - c;
    }
    c = ThreadCpuMs();
    {
      lsdslam::Frame f(static_cast<int>(i), in[i].timestamp, cam, b.mapping, b.tracking);
      for (int l = 0; l < lsdslam::kPyramidLevels; ++l)
        sink += f.tracking_gx(l).data[0] + f.max_gradient(l).data[0] + f.tracking_max_gradient(l).data[0];
      build_eager_ms += ThreadCpuMs() - c;
    }
  }
  const double n = static_cast<double>(in.size());
  std::printf(
      "{\"mode\": \"stages\", \"load_avg\": [%s, %s], \"frames\": %zu, \"size\": [%d, %d], \"tracked_levels\": "
      "[%d, %d], \"mean_downsample\": %d,\n \"thread_cpu_ms\": {\"rectify_left\": %.3f, \"normalise\": %.3f, "
      "\"normalise_exact_mean\": %.3f, \"normalise_reference\": %.3f, \"frame_build\": %.3f, "
      "\"frame_build_eager\": %.3f},\n \"normalise_over_reference\": %.3f, \"normalise_exact_over_reference\": %.3f, "
      "\"frame_build_over_eager\": %.3f, \"sink\": %g}\n",
      load0.c_str(), LoadAverage().c_str(), in.size(), g.width, g.height, so.slam.tracking_coarsest_level, finest,
      so.realtime_illumination_mean_downsample, rect_ms / n, norm_ms / n, norm_exact_ms / n, norm_ref_ms / n,
      build_ms / n, build_eager_ms / n, norm_ms / std::max(norm_ref_ms, 1e-9),
      norm_exact_ms / std::max(norm_ref_ms, 1e-9), build_ms / std::max(build_eager_ms, 1e-9),
      static_cast<double>(sink));
  std::fflush(stdout);
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_bench_stereo_slam: stereo SLAM fps and stage ms vs OpenCV SGBM_3WAY, same run"};
  std::string modes = "sequential,threaded,realtime,stages";
  BenchArgs args;
  int repeat = 5;
  std::string& dir = args.dir;
  int& frames = args.frames;
  app.add_option("MAV0", dir, "EuRoC mav0 folder (e.g. serdp_sim -o DIR: DIR/mav0)")->required();
  app.add_option("--frames", frames, "first N pairs only (0 = all)")->check(CLI::NonNegativeNumber);
  app.add_option("--repeat", repeat, "SGBM_3WAY runs per measurement (median)")->check(CLI::Range(1, 100));
  app.add_option("--gt", args.gt, "ground truth (TUM): print each mode's trajectory evaluation")
      ->check(CLI::ExistingFile);
  app.add_option("--mean-downsample", args.mean_downsample,
                 "illumination_mean_downsample for every mode (1, 2 or 4; 0 = the defaults)")
      ->check(CLI::IsMember({0, 1, 2, 4}));
  app.add_option("--options", args.options_yaml, "lsdslam options YAML (an options.yaml of lsd_slam_cli, edited)")
      ->check(CLI::ExistingFile);
  app.add_option("--modes", modes, "comma list of sequential, threaded, realtime, stages")->capture_default_str();
  tools::Parse(app, argc, argv);
  auto src = input::OpenEurocSource(dir);
  const auto calib = src->Calibration();
  if (!calib) throw InvalidData(dir + ": no calibration");
  std::vector<input::StereoInputFrame> in;
  while (auto f = src->Next()) {
    in.push_back(std::move(*f));
    if (frames > 0 && static_cast<int>(in.size()) >= frames) break;
  }
  if (in.empty()) throw InvalidData(dir + ": no frames");
  const StereoRectifier rect(*calib);
  cv::Mat l, r;
  rect.Rectify(in[0].left, in[0].right, &l, &r);
  const RectifiedGeometry& g = rect.Geometry();
  const int max_disp = MaxDisparityForDepth(g.f, g.baseline, StereoSlamOptions{}.min_depth_m, l.cols);
  std::stringstream ms(modes);
  for (std::string m; std::getline(ms, m, ',');) {
    if (m == "stages") {
      RunStages(*calib, in);
      continue;
    }
    if (m != "sequential" && m != "threaded" && m != "realtime") throw InvalidArgument("unknown mode " + m);
    RunMode(m, *calib, in, args, SgbmMs(l, r, max_disp, repeat));
  }
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_stereo_slam", argc, argv, Run); }
