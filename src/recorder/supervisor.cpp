// Recorder::Run on the calling thread: set-up, supervision (stop conditions, writer failures,
// status line, disk watchdog, the sonar-outage test hook, preview), then the ordered shutdown
// and the summary.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "core/output.h"
#include "num.h"
#include "pipeline.h"

namespace serdp::recorder {

namespace fs = std::filesystem;
namespace bm = serdp::blackmagic;
namespace ve = serdp::videoencoder;

namespace {
using detail::FreeBytes;
using detail::Num;


std::chrono::nanoseconds Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}
}  // namespace

Recorder::Recorder(RecorderOptions options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->opt = std::move(options);
  impl_->clock = &impl_->opt.GetClock();
}

Recorder::~Recorder() {
  // The sonar io thread calls into Impl: stop it before any member goes (a set-up failure
  // leaves Run before its shutdown).
  if (impl_->client) impl_->client->Stop();
  if (impl_->sim_server) impl_->sim_server->Stop();
}

void Recorder::RequestStop(StopReason reason) { impl_->RequestStop(reason); }
void Recorder::ToggleRecording() { impl_->ToggleRecording(); }
bool Recorder::recording() const { return impl_->recording.load(); }
void Recorder::SetSource(std::unique_ptr<bm::CaptureSource> source) { impl_->injected_source = std::move(source); }

RecorderSummary Recorder::Run() {
  Impl& m = *impl_;
  SERDP_CHECK_ARG(!m.ran, "Recorder::Run: runs once per Recorder");
  m.ran = true;
  const RecorderOptions& opt = m.opt;
  if (!opt.output.empty()) {
    m.path = opt.output;
  } else {
    const fs::path dir = opt.output_dir.empty() ? fs::current_path() : opt.output_dir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    SERDP_CHECK_THROW(fs::is_directory(dir), OutputError, "cannot create output directory ", dir.string());
    m.path = TimestampedOutput(dir);
  }
  {
    // An earlier recording and its side files are never replaced silently, nor an input file.
    std::vector<fs::path> inputs;
    if (const auto colon = opt.camera.find(':'); colon != std::string::npos) {
      std::stringstream list(opt.camera.substr(colon + 1));
      for (std::string item; std::getline(list, item, ',');) inputs.emplace_back(item);
    }
    if (opt.sim_trajectory != "orbit" && opt.sim_trajectory != "static") inputs.emplace_back(opt.sim_trajectory);
    for (const fs::path& p : {m.path, GroundTruthPath(m.path), CalibrationPath(m.path), SonarExtrinsicPath(m.path)})
      CheckOutput(p, OutputKind::kFile, opt.overwrite, inputs, "-o");
  }
  const fs::path out_dir = m.path.has_parent_path() ? m.path.parent_path() : fs::current_path();
  SERDP_CHECK_THROW(fs::is_directory(out_dir), OutputError, "output directory ", out_dir.string(), " does not exist");
  m.status_dir = out_dir;

  m.OpenCamera();
  m.queue = std::make_unique<BoundedQueue<bm::CaptureSample>>(opt.queue_depth);
  m.OpenSonar();
  m.WaitForSonar();
  m.sources_open.store(true);

  if (opt.display) {
    const char* d = std::getenv("DISPLAY");
    if (!d || !*d) {
      spdlog::warn("--display: no DISPLAY, running headless");
      m.opt.display = false;
    } else {
      spdlog::info("{}", bm::CameraKeyController::Help());
    }
  }

  if (!opt.start_paused) {
    m.StartRecording();
  } else {
    spdlog::info("waiting for SIGUSR1 (or \\ in the preview, or the station's record button) to start recording");
  }

  std::thread capture_thread([&m] { m.CaptureLoop(); });
  std::thread feed_thread([&m] { m.FeedLoop(); });
  m.Supervise(out_dir);

  // Shutdown: capture first, then drain the queue into the encoders, then sonar, then close.
  m.capture->Stop();
  capture_thread.join();
  m.queue->Stop();
  feed_thread.join();
  if (m.client) m.client->Stop();
  if (m.sim_server) m.sim_server->Stop();
  m.sources_open.store(false);
  return m.Finish();
}

void Recorder::Impl::Supervise(const fs::path& out_dir) {
  const auto interval = Seconds(opt.status_interval_s);
  auto next_status = std::chrono::steady_clock::now() + interval;
  std::vector<uint64_t> last_frames;
  int64_t last_pings = 0;
  auto last_status = std::chrono::steady_clock::now();
  bool in_outage = false, outage_done = false;
  std::chrono::steady_clock::time_point outage_end{};
  while (true) {
    if (opt.display) {
      ShowPreview();
    } else {
      std::unique_lock l(state_mutex);
      state_cv.wait_for(l, std::chrono::milliseconds(50), [&] { return stop || start_requested.load(); });
    }
    if (Stopping()) return;
    if (start_requested.exchange(false)) {
      try {
        StartRecording();
      } catch (const std::exception& e) {
        RequestStop(StopReason::kError, e.what());
        return;
      }
    }
    const Timestamp now = clock->Now();
    if (recording.load() && opt.duration_s > 0 && RecSeconds(now) >= opt.duration_s + 1.0) {
      // The capture thread stops at the first frame past the duration; this covers a
      // source that stopped delivering.
      RequestStop(StopReason::kDuration);
      return;
    }
    auto w = Writer();
    if (w) {
      if (auto fail = WriterFailure(w->Stats())) {
        spdlog::error("{}; stopping", *fail);
        RequestStop(StopReason::kWriteError, *fail);
        return;
      }
    }
    // Embedded sonar outage (test hook).
    if (sim_server && opt.sim_sonar_outage_at_s >= 0 && !outage_done && !in_outage && recording.load() &&
        RecSeconds(now) >= opt.sim_sonar_outage_at_s) {
      spdlog::warn("test hook: stopping the sonar simulator for {:.1f} s", opt.sim_sonar_outage_s);
      sim_server->Stop();
      in_outage = true;
      outage_end = std::chrono::steady_clock::now() + Seconds(opt.sim_sonar_outage_s);
    }
    if (in_outage && std::chrono::steady_clock::now() >= outage_end) {
      spdlog::warn("test hook: restarting the sonar simulator on port {}", sim_data_port);
      try {
        StartSimSonar();
      } catch (const std::exception& e) {
        spdlog::error("restarting the sonar simulator failed: {}", e.what());
      }
      in_outage = false;
      outage_done = true;
    }
    const auto wall = std::chrono::steady_clock::now();
    if (wall < next_status) continue;
    next_status += interval;
    const double dt = std::chrono::duration<double>(wall - last_status).count();
    last_status = wall;
    std::ostringstream line;
    line << (recording.load() ? "REC " : "paused");
    if (recording.load()) line << Num(RecSeconds(now)) << " s";
    int64_t file_bytes = 0;
    int64_t drops = dropped_queue_full.load() + dropped_bad_frame.load();
    if (w) {
      const auto st = w->Stats();
      last_frames.resize(st.video.size(), 0);
      for (size_t i = 0; i < st.video.size(); ++i) {
        line << " | " << st.video[i].title << " " << Num(static_cast<double>(st.video[i].added - last_frames[i]) / dt)
             << " fps";
        last_frames[i] = st.video[i].added;
        drops += static_cast<int64_t>(st.video[i].total_dropped());
      }
      drops += static_cast<int64_t>(st.sonar.total_dropped());
      std::error_code ec;
      file_bytes = static_cast<int64_t>(fs::file_size(path, ec));
      if (ec) file_bytes = 0;
    }
    drops += capture->pairing_stats().dropped();
    int64_t pings;
    {
      std::lock_guard l(sonar_mutex);
      pings = pings_received;
    }
    if (opt.sonar != "none") line << " | sonar " << Num(static_cast<double>(pings - last_pings) / dt) << " pings/s";
    last_pings = pings;
    const int64_t free_b = FreeBytes(out_dir);
    line << " | queue " << queue->size() << "/" << queue->capacity() << " | drops " << drops << " | "
         << Num(static_cast<double>(file_bytes) / 1e6) << " MB | disk free " << Num(static_cast<double>(free_b) / 1e9)
         << " GB";
    if (opt.status_line) std::fprintf(stderr, "%s\n", line.str().c_str());
    // Disk watchdog: keep room for the final index rewrite (about the file's size).
    if (w && free_b >= 0 && free_b < opt.min_free_mb * 1'000'000 + file_bytes) {
      const std::string msg = "disk nearly full (" + Num(static_cast<double>(free_b) / 1e6) + " MB free, need " +
                              Num(static_cast<double>(opt.min_free_mb) + static_cast<double>(file_bytes) / 1e6) +
                              " MB to finalize safely)";
      spdlog::error("{}; stopping and finalizing {}", msg, path.string());
      RequestStop(StopReason::kDiskLow, msg);
      return;
    }
  }
}

}  // namespace serdp::recorder
