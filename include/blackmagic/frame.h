#pragma once
// Captured camera frames. Every frame carries its capture time on the shared monotonic
// clock (the same serdp::Clock the sonar client stamps pings with), taken where the frame
// entered the process (SDK/driver callback, file read schedule, simulator render).
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "core/time.h"

namespace serdp::blackmagic {

// One image from one camera.
struct VideoFrame {
  Timestamp t;           // capture time on the shared clock
  int camera = 0;        // 0 = left (cam0), 1 = right (cam1)
  int64_t sequence = 0;  // per-camera counter assigned by the source; gaps mean source drops
  // CV_8UC1 / CV_8UC3 (BGR), or CV_16UC1 / CV_16UC3 (BGR) for deeper sources: 10-bit SDI
  // video is converted to 16-bit BGR (full 16-bit scale) so it stays >8-bit up to the encoder.
  cv::Mat image;
};

// One capture instant: a single frame (mono) or a left/right pair whose timestamps agree
// within the pairing tolerance. frames[i].camera == i.
struct CaptureSample {
  std::vector<VideoFrame> frames;

  bool stereo() const { return frames.size() == 2; }
  Timestamp t() const { return frames.empty() ? Timestamp() : frames.front().t; }
  // |t_left - t_right| in ns (0 for mono).
  int64_t skew_ns() const {
    if (frames.size() < 2) return 0;
    const int64_t d = frames[0].t - frames[1].t;
    return d < 0 ? -d : d;
  }
};

}  // namespace serdp::blackmagic
