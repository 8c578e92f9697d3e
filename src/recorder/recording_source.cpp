// A ROS recording (.mcap with ROS 2 messages, ROS 1 .bag) as a camera: its image topics read
// through the input layer, which pairs left and right by header stamp with the one pairing
// rule; each frame is delivered at its recorded offset from the first frame against the
// source clock (paced unless --fast), as the other file sources do.
#include <opencv2/imgproc.hpp>

#include <condition_variable>
#include <deque>
#include <mutex>

#include "core/error.h"
#include "input/input.h"
#include "recorder/camera_source.h"

namespace serdp::recorder {
namespace {

class RecordingSource final : public blackmagic::CaptureSource {
 public:
  RecordingSource(const std::filesystem::path& path, const blackmagic::SourceOptions& options)
      : path_(path), options_(options), clock_(options.GetClock()) {
    Reopen();
    if (input_->cameras() < (options.stereo ? 2 : 1))
      throw IoError(path.string() + ": " + std::to_string(input_->cameras()) + " camera topic(s), " +
                    (options.stereo ? "stereo needs 2" : "need 1"));
    // The first two instants give the size and the nominal rate.
    for (int i = 0; i < 2; ++i)
      if (auto f = NextFrame()) ahead_.push_back(std::move(*f));
    if (ahead_.empty()) throw IoError(path.string() + ": no camera frames");
    info_.name = path.string() + (options.stereo ? " (stereo)" : "");
    info_.cameras = options.stereo ? 2 : 1;
    info_.size = options.size.width > 0 ? options.size : ahead_.front().left.size();
    info_.live = false;
    if (ahead_.size() == 2 && ahead_[1].t.ns > ahead_[0].t.ns)
      info_.fps = 1e9 / double(ahead_[1].t.ns - ahead_[0].t.ns);
    first_ns_ = ahead_.front().t.ns;
  }

  blackmagic::SourceInfo info() const override { return info_; }

  std::optional<blackmagic::VideoFrame> Read() override {
    while (pending_.empty()) {
      std::optional<input::Frame> f;
      if (!ahead_.empty()) {
        f = std::move(ahead_.front());
        ahead_.pop_front();
      } else {
        f = NextFrame();
      }
      if (!f && options_.loop && delivered_instants_ > 0) {  // start over; times keep increasing
        loop_offset_ns_ += last_offset_ns_ + (info_.fps > 0 ? static_cast<int64_t>(1e9 / info_.fps) : 33'333'333);
        Reopen();
        f = NextFrame();
        if (f) first_ns_ = f->t.ns;
      }
      if (!f) return std::nullopt;
      if (!started_) {
        start_ = clock_.Now();
        started_ = true;
      }
      last_offset_ns_ = f->t.ns - first_ns_;
      const Timestamp t = start_ + (last_offset_ns_ + loop_offset_ns_);
      if (options_.realtime && !WaitUntil(t)) return std::nullopt;
      Push(0, t, f->left);
      if (options_.stereo) Push(1, start_ + (f->t_right.ns - first_ns_ + loop_offset_ns_), f->right);
      ++delivered_instants_;
    }
    if (stopped()) return std::nullopt;
    blackmagic::VideoFrame v = std::move(pending_.front());
    pending_.pop_front();
    std::lock_guard lock(mutex_);
    ++stats_.delivered;
    return v;
  }

  void Stop() override {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    cv_.notify_all();
  }
  blackmagic::SourceStats stats() const override {
    std::lock_guard lock(mutex_);
    auto s = stats_;
    if (input_->bad_frames() > 0) s.drops["read_error"] = input_->bad_frames();
    if (input_->unpaired() > 0) s.drops["unpaired"] = input_->unpaired();
    return s;
  }

 private:
  void Reopen() {
    input::InputOptions o;
    o.pings = false;
    o.stereo = options_.stereo;
    input_ = input::Open(path_, o);
  }
  std::optional<input::Frame> NextFrame() {
    while (auto s = input_->Next())
      if (auto* f = std::get_if<input::Frame>(&*s)) return std::move(*f);
    return std::nullopt;
  }
  void Push(int camera, Timestamp t, const cv::Mat& img) {
    blackmagic::VideoFrame v;
    v.camera = camera;
    v.t = t;
    v.sequence = delivered_instants_;
    v.image = img;
    if (options_.size.width > 0 && img.size() != options_.size)
      cv::resize(img, v.image, options_.size, 0, 0, cv::INTER_AREA);
    pending_.push_back(std::move(v));
  }
  bool stopped() const {
    std::lock_guard lock(mutex_);
    return stopped_;
  }
  // Sleeps until the clock reaches t (a test clock may jump: polled at 1 ms at most).
  bool WaitUntil(Timestamp t) {
    std::unique_lock lock(mutex_);
    while (!stopped_) {
      const int64_t left = t - clock_.Now();
      if (left <= 0) return true;
      cv_.wait_for(lock, std::chrono::nanoseconds(std::min<int64_t>(left, 1'000'000)));
    }
    return false;
  }

  std::filesystem::path path_;
  blackmagic::SourceOptions options_;
  Clock& clock_;
  std::unique_ptr<input::Input> input_;
  std::deque<input::Frame> ahead_;
  std::deque<blackmagic::VideoFrame> pending_;
  blackmagic::SourceInfo info_;
  bool started_ = false;
  Timestamp start_;
  int64_t first_ns_ = 0, last_offset_ns_ = 0, loop_offset_ns_ = 0, delivered_instants_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
  blackmagic::SourceStats stats_;
};

}  // namespace

std::unique_ptr<blackmagic::CaptureSource> OpenRecordingSource(const std::filesystem::path& path,
                                                               const blackmagic::SourceOptions& options) {
  options.Validate();
  if (!std::filesystem::exists(path)) throw IoError("camera recording not found: " + path.string());
  return std::make_unique<RecordingSource>(path, options);
}

}  // namespace serdp::recorder
