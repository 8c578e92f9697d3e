#pragma once
// Time-ordered samples out of recorded tracks (left, right, sonar; each in time order): left
// and right frames paired by the one pairing rule (blackmagic::StereoPairer), pings held while
// a frame waits for its partner so that they come out in time order. What the .mov and MCAP
// kinds (and the ROS bag kind) share.
#include <deque>

#include "blackmagic/stereo_pairer.h"
#include "input/input.h"

namespace serdp::input::detail {

class TrackPairer {
 public:
  explicit TrackPairer(const InputOptions& options) : options_(options) {}
  // camera 0 = left, 1 = right (ignored when mono).
  void AddFrame(int camera, int64_t index, Timestamp t, cv::Mat image);
  void AddPing(Ping p);
  void Finish();  // end of the tracks: waiting frames counted unpaired, held pings released
  bool empty() const { return out_.empty(); }
  Sample Pop();
  int64_t unpaired() const { return pairer_.stats().dropped(); }
  void Reset();

 private:
  void ReleasePings(std::optional<Timestamp> before);
  bool waiting() const { return pairer_.pending(0) > 0 || pairer_.pending(1) > 0; }

  InputOptions options_;
  blackmagic::StereoPairer pairer_;
  std::deque<Sample> out_;
  std::deque<Ping> held_;
};

}  // namespace serdp::input::detail
