#include "input/track_pairer.h"

namespace serdp::input::detail {

void TrackPairer::AddFrame(int camera, int64_t index, Timestamp t, cv::Mat image) {
  if (camera > 1 || (!options_.stereo && camera != 0)) return;
  if (!options_.stereo) {
    Frame f;
    f.index = index;
    f.t = t;
    f.left = std::move(image);
    out_.push_back(std::move(f));
    return;
  }
  blackmagic::VideoFrame v;
  v.t = t;
  v.camera = camera;
  v.sequence = index;
  v.image = std::move(image);
  for (auto& pair : pairer_.Add(std::move(v))) {
    // Pings held while a frame waited for its partner come out in time order.
    ReleasePings(pair.frames[0].t);
    Frame f;
    f.stereo = true;
    f.index = pair.frames[0].sequence;
    f.t = pair.frames[0].t;
    f.right_index = pair.frames[1].sequence;
    f.t_right = pair.frames[1].t;
    f.left = std::move(pair.frames[0].image);
    f.right = std::move(pair.frames[1].image);
    out_.push_back(std::move(f));
  }
  if (!waiting()) ReleasePings(std::nullopt);
}

void TrackPairer::AddPing(Ping p) {
  if (options_.stereo && options_.frames && waiting())
    held_.push_back(std::move(p));
  else
    out_.push_back(std::move(p));
}

void TrackPairer::Finish() {
  pairer_.Flush();
  ReleasePings(std::nullopt);
}

Sample TrackPairer::Pop() {
  Sample s = std::move(out_.front());
  out_.pop_front();
  return s;
}

void TrackPairer::Reset() {
  out_.clear();
  held_.clear();
  pairer_ = blackmagic::StereoPairer();
}

void TrackPairer::ReleasePings(std::optional<Timestamp> before) {
  while (!held_.empty() && (!before || held_.front().t < *before)) {
    out_.push_back(std::move(held_.front()));
    held_.pop_front();
  }
}

}  // namespace serdp::input::detail
