#pragma once
// Stereo pairs for a consumer that may fall behind (lsd_slam_cli, the station): the source's
// records are read ahead on their own thread (core/decode_ahead.h, never past max_frames).
// Offline every pair is decoded there, in order, and handed out. In real time each pair is due
// at its timestamp after the first one's (core PaceFrame): Next() sleeps until it is due, skips
// a pair more than a frame period late when a newer one is read (undecoded, counted, as a camera
// delivers only the frames taken), and asks the read-ahead thread to decode the pair it expects
// to be taken next: the newest due when the current frame's processing will end, guessed from
// the previous frame's.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stop_token>

#include "core/decode_ahead.h"
#include "input/stereo_source.h"

namespace serdp::input {

struct StereoFeedOptions {
  bool realtime = false;
  int64_t max_frames = 0;  // 0 = all
  size_t read_ahead = 8;   // records read ahead
  void Check() const;      // InvalidArgument
};

struct StereoFeedCounts {
  int64_t read = 0;                    // pairs handed out or skipped (unreadable pairs are not read)
  int64_t taken = 0;                   // handed out by Next()
  int64_t skipped = 0;                 // real time: stale, skipped undecoded
  double first_t = NAN, last_t = NAN;  // timestamps of the first / last pair read (s)
  double period = 0;                   // the last gap between two pairs read (s)
  // first to last pair plus one period (s; 0 before any pair)
  double duration() const { return std::isnan(first_t) ? 0 : last_t - first_t + (period > 0 ? period : 0); }
};

class StereoFeed {
 public:
  using Reader = DecodeAhead<StereoRecord, StereoInputFrame>;
  // `source` must outlive the feed (or its Stop()).
  StereoFeed(StereoSource& source, const StereoFeedOptions& options);
  ~StereoFeed();
  StereoFeed(const StereoFeed&) = delete;
  StereoFeed& operator=(const StereoFeed&) = delete;

  // The next pair to process; nullopt at the end, at max_frames, or when `stop` is requested.
  // on_skip runs once per pair skipped as stale (after the counts are updated).
  std::optional<StereoInputFrame> Next(const std::stop_token& stop = {}, const std::function<void()>& on_skip = {});
  const StereoFeedCounts& counts() const { return counts_; }
  Reader::Stats decode_stats() const { return reader_->stats(); }
  // Stops and joins the read-ahead thread: the source may be used again (its counts are final).
  void Stop() { reader_->Stop(); }

 private:
  void Count(double t);
  StereoFeedOptions options_;
  std::unique_ptr<Reader> reader_;
  StereoFeedCounts counts_;
  std::chrono::steady_clock::time_point wall0_{}, handed_out_{};
  bool started_ = false;
};

}  // namespace serdp::input
