#include "sim/capture_source.h"

#include <condition_variable>
#include <deque>
#include <mutex>

#include "core/error.h"

namespace serdp::sim {

using blackmagic::CameraControlOutput;
using blackmagic::CaptureSource;
using blackmagic::CollectingCameraControl;
using blackmagic::SourceInfo;
using blackmagic::SourceOptions;
using blackmagic::SourceStats;
using blackmagic::VideoFrame;

namespace {

class SimSource final : public CaptureSource {
 public:
  SimSource(std::shared_ptr<SensorHead> head, const SourceOptions& options)
      : head_(std::move(head)), options_(options), clock_(options.GetClock()) {
    SERDP_CHECK_ARG(head_ != nullptr, "sim: null sensor head");
    const auto& cams = head_->options().cameras;
    info_.name = options.stereo ? "sim (stereo)" : "sim";
    info_.cameras = options.stereo ? 2 : 1;
    info_.size = cv::Size(cams.width, cams.height);
    info_.fps = cams.fps;
    info_.live = true;
    info_.bit_depth = 8;
  }

  SourceInfo info() const override { return info_; }

  std::optional<VideoFrame> Read() override {
    if (!pending_.empty()) return Pop();
    if (options_.realtime) {
      // Like a camera, the simulator cannot deliver frames late: when rendering falls behind,
      // skip to the newest frame that is due and count the ones passed over.
      // Streaming starts at the first Read: frames due before it were never "captured".
      const Timestamp now = clock_.Now();
      int64_t skipped = 0;
      while (head_->FrameTime(index_ + 1) <= now) {
        ++index_;
        ++skipped;
      }
      if (!streaming_) skipped = 0;
      streaming_ = true;
      if (skipped > 0) {
        std::lock_guard lock(mutex_);
        stats_.drops["render_late"] += skipped;
      }
    }
    const Timestamp t = head_->FrameTime(index_);
    if (options_.realtime) {
      std::unique_lock lock(mutex_);
      while (!stopped_) {
        const int64_t left = t - clock_.Now();
        if (left <= 0) break;
        const int64_t step = (&clock_ == &SteadyClock::Instance()) ? left : std::min<int64_t>(left, 1'000'000);
        cv_.wait_for(lock, std::chrono::nanoseconds(step));
      }
      if (stopped_) return std::nullopt;
    } else {
      std::lock_guard lock(mutex_);
      if (stopped_) return std::nullopt;
    }
    StereoFrame f = head_->RenderStereo(index_);
    VideoFrame l, r;
    l.t = r.t = f.t;
    l.camera = 0;
    r.camera = 1;
    l.sequence = r.sequence = index_;
    l.image = f.left;
    r.image = f.right;
    ++index_;
    pending_.push_back(std::move(l));
    if (options_.stereo) pending_.push_back(std::move(r));
    return Pop();
  }

  void Stop() override {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    cv_.notify_all();
  }

  SourceStats stats() const override {
    std::lock_guard lock(mutex_);
    return stats_;
  }

  CameraControlOutput* camera_control() override { return &control_; }

 private:
  VideoFrame Pop() {
    VideoFrame f = std::move(pending_.front());
    pending_.pop_front();
    std::lock_guard lock(mutex_);
    ++stats_.delivered;
    return f;
  }

  std::shared_ptr<SensorHead> head_;
  SourceOptions options_;
  Clock& clock_;
  SourceInfo info_;
  int64_t index_ = 0;
  bool streaming_ = false;
  std::deque<VideoFrame> pending_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
  SourceStats stats_;
  CollectingCameraControl control_;
};

}  // namespace

SensorHeadOptions CaptureHeadOptions(cv::Size size, double fps) {
  SensorHeadOptions ho;
  if (size.width > 0 && size.height > 0) {
    ho.cameras.width = size.width;
    ho.cameras.height = size.height;
  }
  if (fps > 0) ho.cameras.fps = fps;
  ho.realtime = false;                       // the capture source paces itself (interruptibly)
  ho.scene.tank.texture_resolution = 0.004;  // 4 mm texels: builds in a fraction of the time
  ho.sonar.elevation_samples = 16;
  return ho;
}

std::unique_ptr<CaptureSource> OpenSimCamera(std::shared_ptr<SensorHead> head, const SourceOptions& options) {
  options.Validate();
  return std::make_unique<SimSource>(std::move(head), options);
}

std::unique_ptr<CaptureSource> OpenDefaultSimCamera(const SourceOptions& options) {
  options.Validate();
  auto head = std::make_shared<SensorHead>(CaptureHeadOptions(options.size, options.fps), options.GetClock());
  return OpenSimCamera(std::move(head), options);
}

}  // namespace serdp::sim
