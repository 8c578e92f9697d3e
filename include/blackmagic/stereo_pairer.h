#pragma once
// Pairs left and right frames by capture timestamp. Two frames form a pair only when
// |t_left - t_right| <= tolerance (the sensor head requirement: cameras synchronized within
// 1/120 s). Frames that cannot be paired are counted (never merged with a wrong partner and
// never dropped silently):
//   unpaired  - no partner within tolerance (the other camera skipped that instant), or the
//               partner never came before max_pending newer frames queued up;
//   late      - the frame's time is not after the previous frame of its camera (out of
//               order or duplicated), so pairing it would reorder the stream.
// Each camera's timestamps should increase; the two cameras may arrive interleaved in any
// order (one callback thread per camera, or both in one callback).
#include <array>
#include <cstdint>
#include <deque>
#include <vector>

#include "blackmagic/frame.h"

namespace serdp::blackmagic {

struct PairerOptions {
  // Largest accepted |t_left - t_right|. Default 1/120 s.
  int64_t tolerance_ns = 1'000'000'000LL / 120;
  // Frames held per camera while waiting for the partner; when exceeded the oldest is
  // counted unpaired. Default 8 (about a quarter second at 30 fps).
  size_t max_pending = 8;

  void Validate() const;
};

struct PairerStats {
  int64_t pairs = 0;
  std::array<int64_t, 2> unpaired{0, 0};  // per camera
  std::array<int64_t, 2> late{0, 0};      // per camera
  int64_t max_skew_ns = 0;                // largest |t_left - t_right| among emitted pairs

  int64_t dropped() const { return unpaired[0] + unpaired[1] + late[0] + late[1]; }
};

class StereoPairer {
 public:
  explicit StereoPairer(PairerOptions options = {});

  // Adds one frame (camera 0 or 1); returns the pairs this frame completed, oldest first.
  std::vector<CaptureSample> Add(VideoFrame frame);

  // End of stream: everything still waiting is counted unpaired.
  void Flush();

  const PairerStats& stats() const { return stats_; }
  size_t pending(int camera) const { return pending_.at(static_cast<size_t>(camera)).size(); }

 private:
  void Match(std::vector<CaptureSample>* out);

  PairerOptions options_;
  PairerStats stats_;
  std::array<std::deque<VideoFrame>, 2> pending_;
  std::array<bool, 2> have_last_{false, false};
  std::array<Timestamp, 2> last_t_{};
};

}  // namespace serdp::blackmagic
