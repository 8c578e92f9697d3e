#pragma once
// serdp_recorder --bench: sustained-rate and encode-throughput benchmark (docs/recorder.md).
#include <opencv2/core.hpp>

#include <cstddef>
#include <string>
#include <vector>

#include "recorder/options.h"

namespace serdp::recorder {

struct BenchOptions {
  // Stereo sizes tried in order (largest sustained one is reported).
  std::vector<cv::Size> sizes = {{640, 480}, {1280, 720}, {1920, 1080}};
  double fps = 30;
  double seconds = 60;         // per size, real time
  double sonar_hz = 40;        // embedded simulator ping rate
  int throughput_frames = 60;  // stereo pairs for the as-fast-as-possible comparison with ffmpeg
  std::string codec = "prores_aw";
  std::string profile = "standard";
  // > 0: each size is recorded twice in the same run, with the operator's station serving and
  // no page, then with this many pages connected (reading every preview), to show what the
  // pages cost the recording (docs/station.md).
  int pages = 0;
  // > 0: one more run with the station's live SLAM (serdp_recorder --ui --slam) on this many
  // consecutive orbit frames at slam_size, live-paced at fps: the file must stay lossless while
  // the SLAM takes what it can (its pairs taken / skipped reported).
  int slam_frames = 0;
  cv::Size slam_size{640, 480};
  size_t queue_depth = RecorderOptions{}.queue_depth;  // capture samples in front of the encoders
};

// Runs the benchmark, returns a JSON report.
std::string RunBenchmark(const BenchOptions& options);

}  // namespace serdp::recorder
