// serdp_bench_recorder (serdp_recorder --bench runs it): the sustained stereo rates of the
// recording pipeline and the encode throughput against the ffmpeg CLI on the same frames.
// JSON on stdout. Contract: docs/recorder.md.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <string>

#include "bench.h"
#include "common/run_tool.h"
#include "common/size_arg.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"

namespace {

using namespace serdp;

int Run(int argc, char** argv) {
  CLI::App app{"serdp_recorder benchmark: sustained stereo rates and encode throughput vs the ffmpeg CLI"};
  recorder::BenchOptions bo;
  std::string size_str;
  double fps = 0, duration = 0;
  int verbosity = 0;
  app.add_option("--size", size_str, "one stereo size WxH (default: 640x480, 1280x720, 1920x1080)");
  app.add_option("--fps", fps, "frame rate (default 30)")->check(CLI::NonNegativeNumber);
  app.add_option("--duration", duration, "seconds per size (default 60)")->check(CLI::NonNegativeNumber);
  app.add_option("--codec", bo.codec, "ProRes encoder")->capture_default_str();
  app.add_option("--profile", bo.profile, "ProRes profile")->capture_default_str();
  app.add_option("--pages", bo.pages,
                 "record each size twice: station serving with no page, then with N pages connected")
      ->check(CLI::Range(0, 8));
  app.add_option("--slam-frames", bo.slam_frames,
                 "then record N consecutive 640x480 orbit frames with the station's live SLAM (--ui --slam): "
                 "the file must stay lossless, the SLAM reports what it took and skipped")
      ->check(CLI::Range(0, 100000));
  app.add_option("--queue", bo.queue_depth,
                 "capture samples buffered in front of the encoders (serdp_recorder --queue)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_flag("-v", verbosity, "more logging (-vv trace)");
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{verbosity});
  if (!size_str.empty()) {
    int w = 0, h = 0;
    if (!tools::ParseFrameSize(size_str, &w, &h))
      throw InvalidArgument("--size must be WxH (e.g. 1920x1080), got '" + size_str + "'");
    bo.sizes = {cv::Size(w, h)};
  }
  if (fps > 0) bo.fps = fps;
  if (duration > 0) bo.seconds = duration;
  std::cout << recorder::RunBenchmark(bo) << std::flush;
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_recorder", argc, argv, Run); }
