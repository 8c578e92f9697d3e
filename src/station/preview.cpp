// The preview thread: at a low priority, polls the recorder's latest frames and ping, encodes
// scaled JPEGs (camera previews, the sonar fan with its rings and labels) and the status, and
// hands them to the io thread for every client. Nothing is encoded while no page is connected.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>

#include "images.h"
#include "impl.h"
#include "oculus/fan_image.h"
#include "recorder/recorder.h"

namespace serdp::station {

cv::Mat PreviewImage(const cv::Mat& frame, int width) {
  cv::Mat x = frame;
  if (x.depth() == CV_16U) x.convertTo(x, CV_8U, 1.0 / 257.0);
  if (x.depth() != CV_8U) return {};
  if (x.channels() == 1) cv::cvtColor(x, x, cv::COLOR_GRAY2BGR);
  if (x.channels() == 4) cv::cvtColor(x, x, cv::COLOR_BGRA2BGR);
  if (x.cols > width) {
    cv::Mat s;
    cv::resize(x, s, cv::Size(width, std::max(1, x.rows * width / x.cols)), 0, 0, cv::INTER_AREA);
    x = s;
  }
  return x;
}

// Binary message: kind byte (0 left / cam0, 1 right, 2 sonar fan) + JPEG.
std::shared_ptr<const std::string> EncodeJpeg(int kind, const cv::Mat& bgr, int quality) {
  std::vector<uint8_t> buf;
  if (bgr.empty() || !cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, quality})) return nullptr;
  auto s = std::make_shared<std::string>();
  s->reserve(buf.size() + 1);
  if (kind >= 0) s->push_back(static_cast<char>(kind));
  s->append(buf.begin(), buf.end());
  return s;
}

void Station::Impl::PreviewLoop() {
  // Lowest priority for this thread only (Linux: nice is per thread): capture and encoding first.
  if (::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 19) != 0)
    spdlog::debug("station: cannot lower the preview thread's priority");
  using Clock = std::chrono::steady_clock;
  const auto preview_period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt.preview_fps));
  const auto status_period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt.status_hz));
  auto next_preview = Clock::now(), next_status = Clock::now();
  oculus::FanImageOptions fo;
  fo.width = opt.fan_width;
  oculus::FanImageRenderer fan(fo);
  oculus::SharedBytes last_ping;
  int backoff = 1;          // preview period multiplier: capture first when the recording drops
  int64_t last_drops = -1;  // capture drops at the last preview round
  while (true) {
    {
      std::unique_lock l(wake_mutex);
      wake_cv.wait_until(l, std::min(next_preview, next_status), [this] { return stopping; });
      if (stopping) return;
    }
    const auto now = Clock::now();
    if (clients.load() == 0) {  // nobody watching: cost nothing
      next_preview = next_status = now + preview_period;
      last_ping.reset();
      continue;
    }
    try {
      if (now >= next_status) {
        next_status = now + status_period;
        Broadcast({std::make_shared<const std::string>(api.StatusJson(Stats())), false});
      }
      if (now >= next_preview) {
        // The encoders' backlog (not a source's own late frames): what the previews compete with.
        // A queue more than a quarter full means the encoders are behind: yield before they drop.
        const recorder::LiveStatus rs = rec.Status();
        const auto q = rs.drops.find("capture_queue_full");
        const int64_t drops = q == rs.drops.end() ? 0 : q->second;
        const bool dropping = last_drops >= 0 && drops > last_drops;
        const bool behind = rs.capture_queue_capacity > 0 && rs.capture_queue * 4 > rs.capture_queue_capacity;
        last_drops = drops;
        backoff = dropping || behind ? std::min(backoff * 2, 8) : std::max(backoff / 2, 1);
        next_preview = now + preview_period * backoff;
        if (dropping || behind) {
          previews_deferred.fetch_add(1);
          continue;
        }
        const std::vector<cv::Mat> frames = rec.LatestFrames();
        for (size_t i = 0; i < frames.size() && i < 2; ++i) {
          if (auto m = EncodeJpeg(static_cast<int>(i), PreviewImage(frames[i], opt.preview_width), opt.jpeg_quality)) {
            previews.fetch_add(1);
            Broadcast({std::move(m), true});
          }
        }
        const oculus::SharedBytes ping = rec.LatestPing();
        if (ping && ping != last_ping) {
          last_ping = ping;
          if (auto v = oculus::PingView::TryParse(ping)) {
            if (auto m = EncodeJpeg(2, fan.Render(*v), opt.jpeg_quality)) {
              previews.fetch_add(1);
              Broadcast({std::move(m), true});
            }
          }
        }
      }
    } catch (const std::exception& e) {  // a preview must never end the recording
      spdlog::warn("station: preview: {}", e.what());
    }
  }
}

}  // namespace serdp::station
