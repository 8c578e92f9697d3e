#include "input/stereo_feed.h"

#include "core/error.h"
#include "core/output.h"

namespace serdp::input {

using Clock = std::chrono::steady_clock;

void StereoFeedOptions::Check() const {
  SERDP_CHECK_ARG(max_frames >= 0, "StereoFeedOptions.max_frames must be >= 0");
  SERDP_CHECK_ARG(read_ahead > 0, "StereoFeedOptions.read_ahead must be > 0");
}

StereoFeed::StereoFeed(StereoSource& source, const StereoFeedOptions& options) : options_(options) {
  options_.Check();
  reader_ = std::make_unique<Reader>(
      [&source] { return source.NextRecord(); }, [&source](const StereoRecord& r) { return source.Decode(r); },
      options_.read_ahead, options_.max_frames, options_.realtime ? Reader::Mode::kOnRequest : Reader::Mode::kAll);
}

StereoFeed::~StereoFeed() { reader_->Stop(); }

void StereoFeed::Count(double t) {
  ++counts_.read;
  if (std::isnan(counts_.first_t)) counts_.first_t = t;
  if (!std::isnan(counts_.last_t)) counts_.period = t - counts_.last_t;
  counts_.last_t = t;
}

std::optional<StereoInputFrame> StereoFeed::Next(const std::stop_token& stop, const std::function<void()>& on_skip) {
  // The previous frame's processing: from its hand-out to this call.
  const double busy_s = started_ ? std::chrono::duration<double>(Clock::now() - handed_out_).count() : 0;
  if (!started_) wall0_ = Clock::now();
  started_ = true;
  while (options_.max_frames == 0 || counts_.read < options_.max_frames) {
    if (stop.stop_requested()) return std::nullopt;
    const StereoRecord* r = reader_->Front();
    if (!r) return std::nullopt;
    const double t = r->timestamp;
    if (options_.realtime) {
      const double t0 = std::isnan(counts_.first_t) ? t : counts_.first_t;
      const double prev = counts_.last_t;
      const PaceVerdict pace = PaceFrame(wall0_, t - t0, std::isnan(prev) ? 0 : t - prev, counts_.taken == 0, stop);
      if (pace == PaceVerdict::kStopped) return std::nullopt;
      // Behind by more than a frame period, with a newer pair read: skipped undecoded. The
      // newest is always taken, and the one decoded ahead when at most two periods late.
      const double now_t = t0 + std::chrono::duration<double>(Clock::now() - wall0_).count();
      const bool late_ok = now_t - t <= 2 * (t - prev) && reader_->FrontIsNewestDecoded();
      if (pace == PaceVerdict::kStale && reader_->ready() > 0 && !late_ok) {
        reader_->Skip();
        Count(t);
        ++counts_.skipped;
        if (on_skip) on_skip();
        continue;
      }
    }
    std::optional<StereoInputFrame> f = reader_->Take();
    if (!f) continue;  // unreadable: warned and counted by the source, not a pair read
    Count(f->timestamp);
    ++counts_.taken;
    handed_out_ = Clock::now();
    if (options_.realtime)
      reader_->Prefetch(counts_.first_t + std::chrono::duration<double>(handed_out_ - wall0_).count() + busy_s);
    return f;
  }
  return std::nullopt;
}

}  // namespace serdp::input
