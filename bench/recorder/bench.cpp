// Benchmark: (1) for each stereo size, record `seconds` of live-paced frames (pre-rendered
// simulator images, so rendering does not compete with encoding) plus the embedded sonar
// simulator through the real pipeline, and check for zero drops; (2) encode the same frames as
// fast as possible through the pipeline and through the ffmpeg CLI with the same encoder and
// profile, in the same run, and report the throughput ratio.
#include "bench.h"

// clang-format off
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
// clang-format on
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "blackmagic/capture_source.h"
#include "core/camera.h"
#include "core/error.h"
#include "recorder/recorder.h"
#include "sim/sensor_head.h"
#include "station/station.h"

namespace serdp::recorder {

namespace fs = std::filesystem;
namespace bm = serdp::blackmagic;

namespace {

// Cycles pre-rendered stereo frames, paced on the clock at `fps` (live) or unpaced.
class MemorySource final : public bm::CaptureSource {
 public:
  MemorySource(std::vector<std::array<cv::Mat, 2>> frames, double fps, bool paced, int64_t max_instants)
      : frames_(std::move(frames)), fps_(fps), paced_(paced), max_(max_instants) {
    info_.name = "memory (pre-rendered sim frames)";
    info_.cameras = 2;
    info_.size = frames_.at(0)[0].size();
    info_.fps = fps;
    info_.live = paced;
  }
  bm::SourceInfo info() const override { return info_; }
  std::optional<bm::VideoFrame> Read() override {
    std::unique_lock l(mutex_);
    if (stopped_ || (max_ > 0 && k_ >= max_)) return std::nullopt;
    if (k_ == 0 && !right_next_) start_ = SteadyClock::Instance().Now();
    const Timestamp t = start_ + static_cast<int64_t>(static_cast<double>(k_) * 1e9 / fps_);
    if (paced_ && !right_next_) {
      while (!stopped_ && SteadyClock::Instance().Now() < t)
        cv_.wait_for(l, std::chrono::nanoseconds(t - SteadyClock::Instance().Now()));
      if (stopped_) return std::nullopt;
    }
    bm::VideoFrame f;
    f.t = t;
    f.camera = right_next_ ? 1 : 0;
    f.sequence = k_;
    f.image = frames_[static_cast<size_t>(k_) % frames_.size()][right_next_ ? 1 : 0];
    if (right_next_) ++k_;
    right_next_ = !right_next_;
    ++delivered_;
    return f;
  }
  void Stop() override {
    std::lock_guard l(mutex_);
    stopped_ = true;
    cv_.notify_all();
  }
  bm::SourceStats stats() const override {
    std::lock_guard l(mutex_);
    bm::SourceStats s;
    s.delivered = delivered_;
    return s;
  }

 private:
  std::vector<std::array<cv::Mat, 2>> frames_;
  double fps_;
  bool paced_;
  int64_t max_;
  bm::SourceInfo info_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
  bool right_next_ = false;
  int64_t k_ = 0;
  int64_t delivered_ = 0;
  Timestamp start_;
};

// `step` apart on the gantry motion; `calibration` (optional) gets the head's.
std::vector<std::array<cv::Mat, 2>> RenderFrames(cv::Size size, int n, int step = 7, const fs::path& calibration = {}) {
  sim::SensorHeadOptions ho;
  ho.cameras.width = size.width;
  ho.cameras.height = size.height;
  ho.scene.tank.texture_resolution = 0.004;
  sim::SensorHead head(ho);
  if (!calibration.empty()) WriteStereoCalibration(calibration, head.calibration());
  std::vector<std::array<cv::Mat, 2>> out;
  for (int k = 0; k < n; ++k) {
    // Spread over the gantry motion so consecutive frames differ like a moving camera.
    sim::StereoFrame f = head.RenderStereo(static_cast<int64_t>(k) * step);
    std::array<cv::Mat, 2> pair;
    cv::cvtColor(f.left, pair[0], cv::COLOR_GRAY2BGR);  // cameras deliver colour
    cv::cvtColor(f.right, pair[1], cv::COLOR_GRAY2BGR);
    out.push_back(pair);
  }
  return out;
}

// One operator's page: a WebSocket client on its own thread reading every message until the
// station closes the connection.
class Page {
 public:
  explicit Page(uint16_t port)
      : thread_([this, port] {
          namespace beast = boost::beast;
          boost::asio::io_context io;
          beast::websocket::stream<boost::asio::ip::tcp::socket> ws(io);
          try {
            ws.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), port});
            ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
            beast::flat_buffer b;
            while (true) {
              ws.read(b);
              messages_.fetch_add(1);
              bytes_.fetch_add(static_cast<int64_t>(b.size()));
              b.consume(b.size());
            }
          } catch (const std::exception&) {  // the station went away: done
          }
        }) {}
  ~Page() { thread_.join(); }
  int64_t messages() const { return messages_.load(); }
  int64_t bytes() const { return bytes_.load(); }

 private:
  std::atomic<int64_t> messages_{0}, bytes_{0};
  std::thread thread_;
};

int64_t TotalDrops(const RecorderSummary& s) {
  int64_t n = 0;
  for (const auto& [k, v] : s.drops) n += v;
  return n;
}

double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

// serdp_recorder --ui --slam on consecutive orbit frames: the file lossless, the SLAM's share.
std::string SlamRun(const BenchOptions& bo, const fs::path& dir) {
  const fs::path calib = dir / "slam_calibration.yaml";
  spdlog::info("bench: rendering {} orbit frames at {}x{} for the SLAM run", bo.slam_frames, bo.slam_size.width,
               bo.slam_size.height);
  auto frames = RenderFrames(bo.slam_size, bo.slam_frames, 1, calib);
  RecorderOptions o;
  o.camera = "memory";
  o.stereo = true;
  o.max_frames = bo.slam_frames;
  o.codec = bo.codec;
  o.profile = bo.profile;
  o.output = dir / "slam.mov";
  o.min_free_mb = 0;
  o.queue_depth = bo.queue_depth;
  o.status_interval_s = 5;
  o.live_view = true;
  Recorder rec(o);
  rec.SetSource(std::make_unique<MemorySource>(frames, bo.fps, true, bo.slam_frames));
  station::StationOptions so;
  so.slam = true;
  so.slam_calib = calib.string();
  auto st = station::StartStation(rec, "127.0.0.1:0", so);
  const RecorderSummary s = rec.Run();
  st->Stop();  // finishes the SLAM
  const station::StationStats ss = st->stats();
  const int64_t written = s.frames_written.empty() ? 0 : s.frames_written[0];
  std::ostringstream js;
  js << "  \"slam\": {\"size\": \"" << bo.slam_size.width << "x" << bo.slam_size.height << "\", \"fps\": " << bo.fps
     << ", \"pairs\": " << bo.slam_frames << ", \"frames_per_track\": " << written << ", \"drops\": " << TotalDrops(s)
     << ", \"lossless\": " << (TotalDrops(s) == 0 && written == bo.slam_frames ? "true" : "false")
     << ", \"slam_pairs_fed\": " << ss.slam_pairs_fed << ", \"slam_pairs_skipped\": " << ss.slam_pairs_skipped
     << ", \"slam_frames_dropped\": " << ss.slam_frames_dropped << ", \"slam_poses\": " << ss.slam_poses << "},\n";
  return js.str();
}

}  // namespace

std::string RunBenchmark(const BenchOptions& bo) {
  SERDP_CHECK_ARG(!bo.sizes.empty() && bo.fps > 0 && bo.seconds > 0, "benchmark: bad options");
  const fs::path dir = fs::temp_directory_path() / ("serdp_recorder_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ostringstream js;
  js << "{\n  \"codec\": \"" << bo.codec << "\", \"profile\": \"" << bo.profile << "\", \"fps\": " << bo.fps
     << ", \"seconds\": " << bo.seconds << ", \"sonar_hz\": " << bo.sonar_hz << ", \"queue\": " << bo.queue_depth
     << ",\n  \"sustained\": [\n";
  std::string best = "none";
  bool first = true;
  std::vector<std::array<cv::Mat, 2>> largest;
  for (const cv::Size& size : bo.sizes) {
    auto frames = RenderFrames(size, 8);
    bool size_ok = true;
    for (int pages : bo.pages > 0 ? std::vector<int>{0, bo.pages} : std::vector<int>{-1}) {
      RecorderOptions o;
      o.camera = "memory";
      o.stereo = true;
      o.sim_sonar = bo.sonar_hz > 0;
      o.sonar = bo.sonar_hz > 0 ? "auto" : "none";
      o.ping_rate = bo.sonar_hz > 15 ? "highest" : bo.sonar_hz > 10 ? "high" : "normal";
      o.sim_ping_hz = bo.sonar_hz;
      o.duration_s = bo.seconds;
      o.codec = bo.codec;
      o.profile = bo.profile;
      o.output = dir / ("sustained_" + std::to_string(size.width) + ".mov");
      o.min_free_mb = 0;
      o.queue_depth = bo.queue_depth;
      o.status_interval_s = 5;
      o.live_view = pages >= 0;
      Recorder rec(o);
      rec.SetSource(std::make_unique<MemorySource>(frames, bo.fps, true, 0));
      // pages < 0: no station at all; 0: the station serves, nobody watches; > 0: pages watch.
      auto st = pages >= 0 ? station::StartStation(rec, "127.0.0.1:0") : nullptr;
      std::vector<std::unique_ptr<Page>> clients;
      for (int i = 0; i < pages; ++i) clients.push_back(std::make_unique<Page>(st->port()));
      spdlog::info("bench: {}x{} stereo at {} fps for {} s, {} page(s)", size.width, size.height, bo.fps, bo.seconds,
                   std::max(pages, 0));
      const RecorderSummary s = rec.Run();
      const station::StationStats ss = st ? st->stats() : station::StationStats{};
      if (st) st->Stop();  // closes the pages' connections
      int64_t page_messages = 0, page_bytes = 0;
      for (const auto& c : clients) {
        page_messages += c->messages();
        page_bytes += c->bytes();
      }
      clients.clear();
      const auto expected = static_cast<int64_t>(bo.seconds * bo.fps);
      const int64_t written = s.frames_written.empty() ? 0 : s.frames_written[0];
      const bool ok = TotalDrops(s) == 0 && written >= expected - 1 && s.exit_code == 0;
      const double ping_hz = s.duration_s > 0 ? static_cast<double>(s.pings_written) / s.duration_s : 0;
      js << (first ? "" : ",\n") << "    {\"size\": \"" << size.width << "x" << size.height
         << "\", \"frames_per_track\": " << written << ", \"expected\": " << expected
         << ", \"drops\": " << TotalDrops(s) << ", \"pings_per_s\": " << ping_hz
         << ", \"zero_drops\": " << (ok ? "true" : "false");
      if (pages >= 0)
        js << ", \"pages\": " << pages << ", \"page_messages\": " << page_messages
           << ", \"page_mb\": " << static_cast<double>(page_bytes) / 1e6
           << ", \"previews_encoded\": " << ss.previews_encoded << ", \"previews_deferred\": " << ss.previews_deferred
           << ", \"ws_dropped\": " << ss.ws_dropped;
      js << "}";
      first = false;
      size_ok = size_ok && ok;
      std::error_code ec;
      fs::remove(o.output, ec);
    }
    if (size_ok) best = std::to_string(size.width) + "x" + std::to_string(size.height);
    largest = std::move(frames);
  }
  js << "\n  ],\n  \"largest_sustained\": \"" << best << "\",\n";
  if (bo.slam_frames > 0) js << SlamRun(bo, dir);

  // Throughput: the last size, unpaced, pipeline vs ffmpeg CLI on the same frames.
  const cv::Size size = largest.at(0)[0].size();
  const int n = bo.throughput_frames;
  RecorderOptions o;
  o.camera = "memory";
  o.stereo = true;
  o.max_frames = n;
  o.codec = bo.codec;
  o.profile = bo.profile;
  o.output = dir / "throughput.mov";
  o.min_free_mb = 0;
  o.queue_depth = bo.queue_depth;
  o.status_interval_s = 5;
  Recorder rec(o);
  rec.SetSource(std::make_unique<MemorySource>(largest, bo.fps, false, n));
  auto t0 = std::chrono::steady_clock::now();
  const RecorderSummary s = rec.Run();
  const double pipeline_s = Seconds(t0);
  const int64_t pipeline_frames = s.frames_written.size() == 2 ? s.frames_written[0] + s.frames_written[1] : 0;

  // The same 2n frames as raw BGR for ffmpeg.
  const fs::path raw = dir / "frames.bgr";
  {
    std::ofstream f(raw, std::ios::binary);
    for (int k = 0; k < n; ++k)
      for (size_t c = 0; c < 2; ++c) {
        const cv::Mat& m = largest[static_cast<size_t>(k) % largest.size()][c];
        f.write(reinterpret_cast<const char*>(m.data), static_cast<std::streamsize>(m.total() * m.elemSize()));
      }
  }
  const int profile_num = bo.profile == "proxy" ? 0 : bo.profile == "lt" ? 1 : bo.profile == "standard" ? 2 : 3;
  std::ostringstream cmd;
  cmd << "ffmpeg -nostdin -hide_banner -loglevel error -y -f rawvideo -pix_fmt bgr24 -s " << size.width << "x"
      << size.height << " -r " << bo.fps << " -i " << raw.string() << " -c:v " << bo.codec << " -profile:v "
      << profile_num << " -pix_fmt yuv422p10le " << (dir / "ffmpeg.mov").string();
  t0 = std::chrono::steady_clock::now();
  const int rc = std::system(cmd.str().c_str());
  const double ffmpeg_s = Seconds(t0);
  const double pipeline_fps = static_cast<double>(pipeline_frames) / pipeline_s;
  const double ffmpeg_fps = rc == 0 ? 2.0 * n / ffmpeg_s : 0;
  js << "  \"throughput\": {\"size\": \"" << size.width << "x" << size.height << "\", \"frames\": " << 2 * n
     << ", \"pipeline_frames\": " << pipeline_frames << ", \"pipeline_s\": " << pipeline_s
     << ", \"pipeline_fps\": " << pipeline_fps << ", \"ffmpeg_s\": " << ffmpeg_s << ", \"ffmpeg_fps\": " << ffmpeg_fps
     << ", \"ratio\": " << (ffmpeg_fps > 0 ? pipeline_fps / ffmpeg_fps : 0) << ", \"ffmpeg_command\": \"" << cmd.str()
     << "\"}\n}\n";
  std::error_code ec;
  fs::remove_all(dir, ec);
  return js.str();
}

}  // namespace serdp::recorder
