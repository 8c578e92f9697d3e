// The recorder's threads: capture -> bounded queue -> feeder -> MovWriter, and the sonar io
// thread straight into the writer's sonar path.
#include "pipeline.h"

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <thread>

#include "core/error.h"
#include "core/error_kinds.h"
#include "num.h"
#include "recorder/camera_source.h"

namespace serdp::recorder {

namespace bm = serdp::blackmagic;
namespace ve = serdp::videoencoder;

namespace {
cv::Mat To8BitBgr(const cv::Mat& m) {
  cv::Mat x = m;
  if (x.depth() == CV_16U) x.convertTo(x, CV_8U, 1.0 / 257.0);
  if (x.channels() == 1) cv::cvtColor(x, x, cv::COLOR_GRAY2BGR);
  if (x.channels() == 4) cv::cvtColor(x, x, cv::COLOR_BGRA2BGR);
  return x;
}
}  // namespace

void Recorder::Impl::RequestStop(StopReason reason, const std::string& error) {
  std::lock_guard l(state_mutex);
  if (!stop) {
    stop = true;
    stop_ns = clock->Now().ns;
    stop_reason = reason;
    stop_error = error;
  }
  state_cv.notify_all();
}

bool Recorder::Impl::Stopping() {
  std::lock_guard l(state_mutex);
  return stop;
}

std::shared_ptr<ve::MovWriter> Recorder::Impl::Writer() {
  std::lock_guard l(writer_mutex);
  return writer;
}

void Recorder::Impl::OpenCamera() {
  bm::SourceOptions so;
  so.clock = clock;
  so.stereo = opt.stereo;
  so.size = opt.size;
  so.fps = opt.fps;
  so.realtime = opt.realtime;
  so.loop = opt.loop;
  std::unique_ptr<bm::CaptureSource> src;
  if (injected_source) {
    src = std::move(injected_source);
  } else if (opt.camera == "sim") {
    src = OpenSimHead(so);
  } else {
    src = OpenCameraSource(opt.camera, so);
  }
  info = src->info();
  capture = std::make_unique<bm::SynchronizedCapture>(std::move(src));
  bm::CameraControlOutput* out = capture->source().camera_control();
  if (!out) {
    fallback_control = std::make_unique<bm::CollectingCameraControl>();
    out = fallback_control.get();
  }
  keys = std::make_unique<bm::CameraKeyController>(*out, opt.camera_address);
  spdlog::info("camera: {} ({} camera(s), {}x{} @ {:.3g} fps, {}-bit)", info.name, info.cameras, info.size.width,
               info.size.height, info.fps, info.bit_depth);
}

void Recorder::Impl::OpenSonar() {
  if (opt.sonar == "none") return;
  oculus::ClientOptions co;
  co.clock = clock;
  // Reconnect quickly after a sonar restart (the default backoff grows to 5 s).
  co.reconnect_backoff_max = std::chrono::milliseconds(1000);
  co.config.ping_rate = oculus::ParsePingRate(opt.ping_rate);
  if (opt.sim || opt.sim_sonar) {
    StartSimSonar();
    co.address = "auto";  // discovered from the simulator's status messages
    co.data_port = sim_data_port;
    co.status_port = sim_server_options.status_port;
    co.status_bind_address = "127.0.0.1";
  } else if (opt.sonar != "auto") {
    const auto colon = opt.sonar.find(':');
    co.address = opt.sonar.substr(0, colon);
    if (colon != std::string::npos) {
      const std::string port = opt.sonar.substr(colon + 1);
      char* end = nullptr;
      const long p = std::strtol(port.c_str(), &end, 10);
      SERDP_CHECK_ARG(end && *end == 0 && p > 0 && p < 65536, "--sonar IP:PORT: bad port '", port, "'");
      co.data_port = static_cast<uint16_t>(p);
    }
  }
  oculus::ClientCallbacks cb;
  cb.on_ping = [this](const oculus::Ping& p) { OnPing(p); };
  cb.on_connect = [](const std::string& ep) { spdlog::info("sonar connected: {}", ep); };
  cb.on_disconnect = [this](const std::string& why) {
    spdlog::warn("sonar link lost: {} (video continues; reconnecting)", why);
    std::lock_guard l(sonar_mutex);
    ++disconnects;
    if (pending_disconnect.empty()) pending_disconnect = "disconnect: " + why;
  };
  client = std::make_unique<oculus::Client>(co, cb);
  client->Start();
}

void Recorder::Impl::WaitForSonar() {
  if (!client) return;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(opt.sonar_connect_wait_s * 1000));
  while (client->counters().connects == 0 && std::chrono::steady_clock::now() < deadline && !Stopping())
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const oculus::ClientCounters c = client->counters();
  if (c.connects > 0 || Stopping()) return;
  const std::string what = "sonar " + (opt.sim ? std::string("(embedded simulator)") : opt.sonar) +
                           ": not connected within " + detail::Num(opt.sonar_connect_wait_s) + " s (" +
                           std::to_string(c.connect_failures) + " connection attempts failed" +
                           (c.last_error.empty() ? "" : ", last: " + c.last_error) + ")";
  if (!opt.sonar_optional) throw NoInputError(what + "; --sonar-optional records video without it");
  spdlog::warn("{}; --sonar-optional: RECORDING VIDEO WITHOUT SONAR (the gap is counted, reconnecting meanwhile)",
               what);
}

// io thread: straight to the writer's sonar path, stamped with the receive time.
void Recorder::Impl::OnPing(const oculus::Ping& p) {
  if (opt.display || opt.live_view) {
    std::lock_guard l(preview_mutex);
    preview_ping = p.data;
    preview_ping_t = p.t;
    ++preview_ping_sequence;
  }
  std::lock_guard l(sonar_mutex);
  ++pings_received;
  auto w = Writer();
  const Timestamp start(record_start_ns.load());
  // The recording window: [start, start + duration) and not after a stop request.
  const bool past_end = (opt.duration_s > 0 && p.t - start >= static_cast<int64_t>(opt.duration_s * 1e9)) || Stopping();
  if (!recording.load() || !w || p.t < start || past_end) {
    ++pings_not_recording;
    return;
  }
  const Timestamp prev = last_ping ? *last_ping : start;
  if (p.t - prev > static_cast<int64_t>(opt.sonar_gap_s * 1e9)) {
    SonarGap g{RecSeconds(prev), RecSeconds(p.t),
               pending_disconnect.empty() ? (last_ping ? "stall" : "no pings after start") : pending_disconnect};
    spdlog::warn("sonar gap of {:.2f} s ({}) ended at {:.2f} s", g.end_s - g.start_s, g.reason, g.end_s);
    gaps.push_back(g);
  }
  pending_disconnect.clear();
  last_ping = p.t;
  w->AddSonar(p.t, p.data);  // written, or counted by the writer as a drop with its reason
}

void Recorder::Impl::StartRecording() {
  std::lock_guard l(writer_mutex);
  if (writer) {  // resume after a pause: same file, the pause is a gap in time
    recording.store(true);
    spdlog::info("recording resumed");
    return;
  }
  ve::WriterOptions wo;
  const cv::Size size = info.size;
  SERDP_CHECK_THROW(size.width > 0 && size.height > 0, Error, "camera did not report its frame size; give --size WxH");
  track_names = info.cameras == 2 ? std::vector<std::string>{"left", "right"} : std::vector<std::string>{"cam0"};
  for (const auto& name : track_names) {
    ve::VideoTrackOptions t;
    t.title = name;
    t.width = size.width;
    t.height = size.height;
    t.nominal_fps = info.fps > 0 ? info.fps : 30.0;
    t.device = info.name;
    wo.video.push_back(t);
  }
  wo.sonar = opt.sonar != "none";
  wo.encoder = ve::ParseProresEncoder(opt.codec);
  wo.profile = ve::ParseProresProfile(opt.profile);
  wo.video_policy = ve::QueuePolicy::kBlock;  // the capture queue in front drops whole samples
  wo.sonar_policy = ve::QueuePolicy::kDrop;   // never block the sonar io thread
  wo.mux_queue = 256;
  const Timestamp start = clock->Now();
  wo.start_time = start;
  wo.clock = clock;
  wo.metadata["recorder.camera"] = opt.camera;
  wo.metadata["recorder.sonar"] = opt.sim ? "sim" : opt.sonar;
  wo.metadata["recorder.camera_control_destination"] = std::to_string(opt.camera_address);
  if (head) WriteSimCalibration(&wo);
  try {
    writer = std::make_shared<ve::MovWriter>(path, wo);
  } catch (const InvalidArgument&) {
    throw;
  } catch (const Error& e) {
    throw OutputError(e.what());
  }
  record_start_ns.store(start.ns);
  recording.store(true);
  spdlog::info("recording to {}", path.string());
}

void Recorder::Impl::ToggleRecording() {
  if (recording.load()) {
    recording.store(false);
    spdlog::info("recording paused (\\ or SIGUSR1 resumes)");
  } else {
    std::lock_guard l(state_mutex);
    start_requested.store(true);
    state_cv.notify_all();
  }
}

void Recorder::Impl::CaptureLoop() {
  const bool live = info.live || opt.force_live;
  const int64_t duration_ns = static_cast<int64_t>(opt.duration_s * 1e9);
  while (auto s = capture->Next()) {
    if (opt.display || opt.live_view) {
      std::lock_guard l(preview_mutex);
      preview_frames.clear();
      for (const auto& f : s->frames) preview_frames.push_back(f.image);
      preview_t = s->t();
      ++preview_sequence;
    }
    if (!recording.load()) continue;
    const Timestamp start(record_start_ns.load());
    if (s->t() < start) continue;  // captured before the recording started
    if (duration_ns > 0 && s->t() - start >= duration_ns) {
      RequestStop(StopReason::kDuration);
      break;
    }
    max_skew_ns.store(std::max(max_skew_ns.load(), s->skew_ns()));
    // Files can wait (back-pressure); live cameras cannot: drop and count whole samples.
    const bool ok = live ? queue->TryPush(std::move(*s)) : queue->Push(std::move(*s));
    if (!ok) {
      if (queue->stopped()) break;
      const int64_t n = dropped_queue_full.fetch_add(1) + 1;
      if (n == 1 || n % 100 == 0) spdlog::warn("encoder backlog: {} capture sample(s) dropped so far", n);
      continue;
    }
    const int64_t c = captured.fetch_add(1) + 1;
    if (opt.max_frames > 0 && c >= opt.max_frames) {
      RequestStop(StopReason::kFrames);
      break;
    }
  }
  RequestStop(StopReason::kEndOfInput);
}

void Recorder::Impl::FeedLoop() {
  while (auto s = queue->Pop()) {
    auto w = Writer();
    if (!w) continue;
    for (size_t k = 0; k < s->frames.size(); ++k) {
      try {
        const bool ok = w->AddVideoFrame(static_cast<int>(k), s->frames[k].t, s->frames[k].image);
        if (ok && k == 0 && head) gt_frame_times.push_back(s->frames[k].t);
      } catch (const InvalidArgument& e) {
        const int64_t n = dropped_bad_frame.fetch_add(1) + 1;
        if (n == 1) spdlog::error("frame rejected by the writer: {}", e.what());
      }
    }
  }
}

std::optional<std::string> Recorder::Impl::WriterFailure(const ve::WriterStats& st) const {
  uint64_t n = st.sonar.dropped[static_cast<int>(ve::DropReason::kEncodeError)];
  for (const auto& t : st.video) n += t.dropped[static_cast<int>(ve::DropReason::kEncodeError)];
  if (n == 0) return std::nullopt;
  return "writing " + path.string() + " failed (disk full, file size limit or I/O error)";
}

void Recorder::Impl::ShowPreview() {
  std::vector<cv::Mat> frames;
  oculus::SharedBytes ping;
  {
    std::lock_guard l(preview_mutex);
    frames = preview_frames;
    ping = preview_ping;
  }
  if (!frames.empty()) {
    std::vector<cv::Mat> small;
    for (const auto& f : frames) {
      cv::Mat s;
      cv::resize(To8BitBgr(f), s, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      small.push_back(s);
    }
    cv::Mat side;
    cv::hconcat(small, side);
    if (recording.load()) cv::circle(side, cv::Point(15, 15), 8, cv::Scalar(0, 0, 255), cv::FILLED);
    cv::imshow("Image", side);
  }
  if (ping) {
    if (auto v = oculus::PingView::TryParse(ping)) {
      if (!fan) {
        oculus::FanImageOptions fo;
        fo.width = 400;  // a preview; the height follows the fan's aspect ratio
        fan = std::make_unique<oculus::FanImageRenderer>(fo);
      }
      if (v->valid()) cv::imshow("Sonar", fan->Render(*v));
    }
  }
  const int key = cv::waitKey(30);
  if (key < 0) return;
  const int k = key & 0xFF;
  if (k == 'q') {
    RequestStop(StopReason::kKey);
  } else if (k == '\\') {
    ToggleRecording();
  } else {
    keys->HandleKey(k);
  }
}

}  // namespace serdp::recorder
