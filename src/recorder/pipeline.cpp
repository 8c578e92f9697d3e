#include "recorder.h"

#include <netinet/in.h>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "blackmagic/camera_keys.h"
#include "blackmagic/capture_source.h"
#include "blackmagic/sim_source.h"
#include "core/bounded_queue.h"
#include "core/camera.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/json.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "oculus/client.h"
#include "oculus/simulator.h"
#include "sim/sensor_head.h"
#include "videoencoder/writer.h"

namespace serdp::recorder {

namespace fs = std::filesystem;
namespace bm = serdp::blackmagic;
namespace ve = serdp::videoencoder;

void RecorderOptions::Validate() const {
  SERDP_CHECK_ARG(!camera.empty(), "--camera is empty");
  SERDP_CHECK_ARG(duration_s >= 0, "--duration must be >= 0, got ", duration_s);
  SERDP_CHECK_ARG(max_frames >= 0, "--frames must be >= 0, got ", max_frames);
  SERDP_CHECK_ARG(output.empty() || output_dir.empty(), "give either -o FILE or --output-dir DIR, not both");
  SERDP_CHECK_ARG(fps >= 0, "--fps must be >= 0, got ", fps);
  SERDP_CHECK_ARG(size.width >= 0 && size.height >= 0 && (size.width == 0) == (size.height == 0),
                  "--size must be WxH with positive numbers");
  SERDP_CHECK_ARG(size.width % 2 == 0, "--size: width must be even for ProRes 4:2:2, got ", size.width);
  SERDP_CHECK_ARG(codec == "prores_aw" || codec == "prores_ks", "--codec must be prores_aw or prores_ks, got '", codec,
                  "'");
  SERDP_CHECK_ARG(profile == "proxy" || profile == "lt" || profile == "standard" || profile == "hq",
                  "--profile must be proxy, lt, standard or hq, got '", profile, "'");
  SERDP_CHECK_ARG(min_free_mb >= 0, "--min-free-mb must be >= 0");
  SERDP_CHECK_ARG(queue_depth >= 1, "--queue must be >= 1");
  SERDP_CHECK_ARG(status_interval_s > 0, "status interval must be > 0");
  SERDP_CHECK_ARG(camera_address == 1 || camera_address == 2 || camera_address == 255,
                  "--camera-address must be 1, 2 or 255 (all), got ", static_cast<int>(camera_address));
  SERDP_CHECK_ARG(sonar_gap_s > 0, "--sonar-gap must be > 0");
  oculus::ParsePingRate(ping_rate);  // throws InvalidArgument for an unknown name
  SERDP_CHECK_ARG(!sim || camera == "sim", "--sim uses the simulated cameras; --camera ", camera,
                  " cannot be combined with it");
  SERDP_CHECK_ARG(sim_trajectory == "orbit" || sim_trajectory == "static" || fs::exists(sim_trajectory),
                  "--sim-trajectory must be orbit, static or an existing TUM file, got '", sim_trajectory, "'");
  SERDP_CHECK_ARG(!sim || sonar == "none" || sonar == "auto",
                  "--sim provides its own sonar: use --sonar auto or none, not '", sonar, "'");
}

namespace {
fs::path Beside(const fs::path& mov, const std::string& suffix) {
  fs::path p = mov;
  p.replace_extension();
  return p.string() + suffix;
}
}  // namespace
fs::path GroundTruthPath(const fs::path& mov) { return Beside(mov, ".groundtruth.tum"); }
fs::path CalibrationPath(const fs::path& mov) { return Beside(mov, ".calibration.yaml"); }
fs::path SonarExtrinsicPath(const fs::path& mov) { return Beside(mov, ".sonar_extrinsic.yaml"); }

fs::path TimestampedOutput(const fs::path& dir) {
  const std::string stamp = LocalTimeStamp();
  fs::path p = dir / ("vid_" + stamp + ".mov");
  for (int k = 2; fs::exists(p); ++k) p = dir / ("vid_" + stamp + "_" + std::to_string(k) + ".mov");
  return p;
}

namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", std::isfinite(v) ? v : 0.0);
  return buf;
}

// A free UDP port on loopback for the embedded simulator's status messages.
uint16_t FreeUdpPort() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  SERDP_CHECK_THROW(fd >= 0, IoError, "cannot create a UDP socket");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  ::close(fd);
  SERDP_CHECK_THROW(ok, IoError, "cannot find a free UDP port on 127.0.0.1");
  return ntohs(a.sin_port);
}

int64_t FreeBytes(const fs::path& dir) {
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) != 0) return -1;
  return static_cast<int64_t>(st.f_bavail) * static_cast<int64_t>(st.f_frsize);
}

cv::Mat To8BitBgr(const cv::Mat& m) {
  cv::Mat x = m;
  if (x.depth() == CV_16U) x.convertTo(x, CV_8U, 1.0 / 257.0);
  if (x.channels() == 1) cv::cvtColor(x, x, cv::COLOR_GRAY2BGR);
  if (x.channels() == 4) cv::cvtColor(x, x, cv::COLOR_BGRA2BGR);
  return x;
}

// Fan image of a ping: range 0 at the bottom centre, bearing 0 up, inferno colours.
cv::Mat RenderFan(const oculus::PingView& v, int height) {
  const int nb = v.n_beams(), nr = v.n_ranges();
  if (nb < 2 || nr < 1) return {};
  const double b0 = v.bearing_rad(0), b1 = v.bearing_rad(nb - 1);
  const double half = std::max(std::abs(b0), std::abs(b1));
  const int width = std::max(2, static_cast<int>(2.0 * height * std::sin(half)) + 2);
  cv::Mat out(height, width, CV_8UC1, cv::Scalar(0));
  const double maxv = v.max_sample_value();
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double dx = x - width / 2.0, dy = height - y;
      const double r = std::sqrt(dx * dx + dy * dy) / height;
      if (r >= 1.0) continue;
      const double b = std::atan2(dx, dy);
      if (b < b0 || b > b1) continue;
      const int beam = std::clamp(static_cast<int>((b - b0) / (b1 - b0) * (nb - 1) + 0.5), 0, nb - 1);
      const int bin = std::clamp(static_cast<int>(r * nr), 0, nr - 1);
      out.at<uint8_t>(y, x) = static_cast<uint8_t>(255.0 * v.sample(bin, beam) / maxv);
    }
  }
  cv::Mat color;
  cv::applyColorMap(out, color, cv::COLORMAP_INFERNO);
  return color;
}

}  // namespace

std::string RecorderSummary::ToJson() const {
  std::ostringstream o;
  o << "{\n";
  o << "  \"file\": \"" << JsonEscape(file) << "\",\n";
  o << "  \"finalized\": " << (finalized ? "true" : "false") << ",\n";
  o << "  \"file_bytes\": " << file_bytes << ",\n";
  o << "  \"stop_reason\": \"" << JsonEscape(stop_reason) << "\",\n";
  if (!error.empty()) o << "  \"error\": \"" << JsonEscape(error) << "\",\n";
  o << "  \"exit_code\": " << exit_code << ",\n";
  o << "  \"camera\": \"" << JsonEscape(camera) << "\",\n";
  o << "  \"stereo\": " << (stereo ? "true" : "false") << ",\n";
  o << "  \"duration_s\": " << Num(duration_s) << ",\n";
  o << "  \"samples_captured\": " << samples_captured << ",\n";
  o << "  \"frames\": {";
  for (size_t i = 0; i < track_names.size() && i < frames_written.size(); ++i)
    o << (i ? ", " : "") << "\"" << JsonEscape(track_names[i]) << "\": " << frames_written[i];
  o << "},\n";
  o << "  \"pings\": " << pings_written << ",\n";
  o << "  \"pings_received\": " << pings_received << ",\n";
  o << "  \"pings_not_recording\": " << pings_not_recording << ",\n";
  if (!ground_truth.empty())
    o << "  \"ground_truth\": \"" << JsonEscape(ground_truth) << "\",\n  \"ground_truth_poses\": " << ground_truth_poses
      << ",\n";
  o << "  \"max_pair_skew_ms\": " << Num(max_pair_skew_ms) << ",\n";
  o << "  \"drops\": {";
  bool first = true;
  for (const auto& [k, v] : drops) {
    o << (first ? "" : ", ") << "\"" << JsonEscape(k) << "\": " << v;
    first = false;
  }
  o << "},\n";
  o << "  \"sonar\": {\"connects\": " << sonar_connects << ", \"reconnects\": " << sonar_reconnects
    << ", \"disconnects\": " << sonar_disconnects << "},\n";
  o << "  \"sonar_gaps\": [";
  for (size_t i = 0; i < sonar_gaps.size(); ++i) {
    const auto& g = sonar_gaps[i];
    o << (i ? ", " : "") << "{\"start_s\": " << Num(g.start_s) << ", \"end_s\": " << Num(g.end_s)
      << ", \"duration_s\": " << Num(g.end_s - g.start_s) << ", \"reason\": \"" << JsonEscape(g.reason) << "\"}";
  }
  o << "]\n}\n";
  return o.str();
}

struct Recorder::Impl {
  RecorderOptions opt;
  Clock& clock = SteadyClock::Instance();
  fs::path path;

  std::shared_ptr<sim::SensorHead> head;
  std::unique_ptr<oculus::SimulatorServer> sim_server;
  oculus::SimulatorOptions sim_server_options;
  bool sim_server_configured = false;
  uint16_t sim_data_port = 0;
  std::unique_ptr<bm::CaptureSource> injected_source;
  std::unique_ptr<bm::SynchronizedCapture> capture;
  bm::SourceInfo info;
  std::unique_ptr<oculus::Client> client;
  std::unique_ptr<bm::CollectingCameraControl> fallback_control;
  std::unique_ptr<bm::CameraKeyController> keys;

  std::mutex writer_mutex;  // guards creation of `writer`
  std::shared_ptr<ve::MovWriter> writer;
  std::vector<std::string> track_names;

  std::unique_ptr<BoundedQueue<bm::CaptureSample>> queue;
  std::vector<Timestamp> gt_frame_times;  // capture times of the left frames the writer took (feed thread)

  // X.groundtruth.tum: per recorded left frame, its file pts (90 kHz ticks from the recording
  // start, exactly what MovReader and lsd_slam_cli report) and the left camera's world pose.
  int64_t WriteGroundTruth() {
    Trajectory traj;
    traj.reserve(gt_frame_times.size());
    const int64_t start = record_start_ns.load();
    for (const Timestamp t : gt_frame_times) {
      const int64_t ticks = static_cast<int64_t>(std::llround(static_cast<double>(t.ns - start) * 90000.0 / 1e9));
      traj.push_back(StampedPose::From(static_cast<double>(ticks) / 90000.0, head->WorldFromLeft(t)));
    }
    WriteTumTrajectory(GroundTruthPath(path), traj);
    return static_cast<int64_t>(traj.size());
  }

  // Stop / record state.
  std::mutex state_mutex;
  std::condition_variable state_cv;
  bool stop = false;
  int64_t stop_ns = 0;  // clock time of the first stop request
  std::string stop_reason;
  std::string stop_error;
  std::atomic<bool> recording{false};
  std::atomic<int64_t> record_start_ns{0};
  std::atomic<bool> start_requested{false};

  // Capture counters.
  std::atomic<int64_t> captured{0};
  std::atomic<int64_t> dropped_queue_full{0};
  std::atomic<int64_t> dropped_bad_frame{0};
  std::atomic<int64_t> max_skew_ns{0};

  // Sonar state (io thread vs main).
  std::mutex sonar_mutex;
  int64_t pings_received = 0;
  int64_t pings_not_recording = 0;
  std::optional<Timestamp> last_ping;
  std::string pending_disconnect;
  std::vector<SonarGap> gaps;
  int64_t disconnects = 0;

  // Preview.
  std::mutex preview_mutex;
  std::vector<cv::Mat> preview_frames;
  oculus::SharedBytes preview_ping;

  void RequestStop(const std::string& reason, const std::string& error = "") {
    std::lock_guard l(state_mutex);
    if (!stop) {
      stop = true;
      stop_ns = clock.Now().ns;
      stop_reason = reason;
      stop_error = error;
    }
    state_cv.notify_all();
  }
  bool Stopping() {
    std::lock_guard l(state_mutex);
    return stop;
  }
  double RecSeconds(Timestamp t) const { return static_cast<double>(t.ns - record_start_ns.load()) * 1e-9; }

  std::shared_ptr<ve::MovWriter> Writer() {
    std::lock_guard l(writer_mutex);
    return writer;
  }

  void OpenCamera() {
    bm::SourceOptions so;
    so.clock = &clock;
    so.stereo = opt.stereo;
    so.size = opt.size;
    so.fps = opt.fps;
    so.realtime = opt.realtime;
    so.loop = opt.loop;
    std::unique_ptr<bm::CaptureSource> src;
    if (injected_source) {
      src = std::move(injected_source);
    } else if (opt.camera == "sim") {
      sim::SensorHeadOptions ho;
      if (opt.size.width > 0) {
        ho.cameras.width = opt.size.width;
        ho.cameras.height = opt.size.height;
      }
      if (opt.fps > 0) ho.cameras.fps = opt.fps;
      ho.realtime = false;  // the capture source paces itself (interruptibly)
      // Cheaper than the defaults (recording tests, not rendering fidelity): 4 mm texels and
      // 16 elevation rays per sonar beam.
      ho.scene.tank.texture_resolution = 0.004;
      ho.sonar.elevation_samples = 16;
      if (opt.sim_trajectory == "orbit" || opt.sim_trajectory == "static") {
        // Same limits as serdp_sim's orbit: the arm sweeps at most 120 deg at up to 15 deg/s.
        if (opt.duration_s > 0) ho.gantry.duration = opt.duration_s;
        const double sweep = opt.sim_trajectory == "static" ? 0.0 : std::min(120.0, 15.0 * ho.gantry.duration);
        ho.gantry.arm_yaw_end_deg = ho.gantry.arm_yaw_start_deg + sweep;
        ho.gantry.head_yaw_sweep_deg *= opt.sim_trajectory == "static" ? 0.0 : std::min(1.0, ho.gantry.duration / 10.0);
      } else {
        ho.trajectory = ReadTumTrajectory(opt.sim_trajectory);
      }
      head = std::make_shared<sim::SensorHead>(ho, clock);
      src = bm::OpenSimCamera(head, so);
    } else {
      src = bm::OpenSource(opt.camera, so);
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

  void StartSimSonar() {
    if (!sim_server_configured) {
      sim_server_options.bind_address = "127.0.0.1";
      sim_server_options.status_address = "127.0.0.1";
      sim_server_options.status_port = FreeUdpPort();
      sim_server_options.broadcast = false;
      sim_server_options.max_ping_hz = opt.sim_ping_hz;
      // Default: the oculus library's synthetic scene (renders at the protocol rate); the
      // tank's ray-traced sonar is consistent with the cameras but slower (~1 Hz on 2 cores).
      sim_server_options.source = (head && opt.sim_head_sonar) ? head->MakePingSource() : nullptr;
      sim_server_options.clock = &clock;
      sim_server_configured = true;
    }
    sim_server_options.data_port = sim_data_port;  // 0 the first time: ephemeral; then the same port
    sim_server = std::make_unique<oculus::SimulatorServer>(sim_server_options);
    sim_server->Start();
    sim_data_port = sim_server->data_port();
    spdlog::info("embedded sonar simulator on 127.0.0.1:{} (status UDP {})", sim_data_port,
                 sim_server_options.status_port);
  }

  void OpenSonar() {
    if (opt.sonar == "none") return;
    oculus::ClientOptions co;
    co.clock = &clock;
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

  // io thread: straight to the writer's sonar path, stamped with the receive time.
  void OnPing(const oculus::Ping& p) {
    if (opt.display) {
      std::lock_guard l(preview_mutex);
      preview_ping = p.data;
    }
    std::lock_guard l(sonar_mutex);
    ++pings_received;
    auto w = Writer();
    const Timestamp start(record_start_ns.load());
    // The recording window: [start, start + duration) and not after a stop request.
    const bool past_end =
        (opt.duration_s > 0 && p.t - start >= static_cast<int64_t>(opt.duration_s * 1e9)) || Stopping();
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

  void StartRecording() {
    std::lock_guard l(writer_mutex);
    if (writer) {  // resume after a pause: same file, the pause is a gap in time
      recording.store(true);
      spdlog::info("recording resumed");
      return;
    }
    ve::WriterOptions wo;
    const cv::Size size = info.size;
    SERDP_CHECK_THROW(size.width > 0 && size.height > 0, Error,
                      "camera did not report its frame size; give --size WxH");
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
    const Timestamp start = clock.Now();
    wo.start_time = start;
    wo.clock = &clock;
    wo.metadata["recorder.camera"] = opt.camera;
    wo.metadata["recorder.sonar"] = opt.sim ? "sim" : opt.sonar;
    wo.metadata["recorder.camera_control_destination"] = std::to_string(opt.camera_address);
    if (head) {
      // The simulator's calibration and sonar extrinsic, beside the file and (calibration)
      // embedded, so SLAM and fusion can run on the recording itself.
      try {
        WriteStereoCalibration(CalibrationPath(path), head->calibration());
        WriteSonarExtrinsic(SonarExtrinsicPath(path), head->extrinsic());
      } catch (const Error& e) {
        throw OutputError(e.what());
      }
      std::ifstream in(CalibrationPath(path));
      std::stringstream text;
      text << in.rdbuf();
      wo.calibration = text.str();
      wo.metadata["recorder.sim_trajectory"] = opt.sim_trajectory;
    }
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

  void ToggleRecording() {
    if (recording.load()) {
      recording.store(false);
      spdlog::info("recording paused (\\ or SIGUSR1 resumes)");
    } else {
      std::lock_guard l(state_mutex);
      start_requested.store(true);
      state_cv.notify_all();
    }
  }

  void CaptureLoop() {
    const bool live = info.live || opt.force_live;
    const int64_t duration_ns = static_cast<int64_t>(opt.duration_s * 1e9);
    while (auto s = capture->Next()) {
      if (opt.display) {
        std::lock_guard l(preview_mutex);
        preview_frames.clear();
        for (const auto& f : s->frames) preview_frames.push_back(f.image);
      }
      if (!recording.load()) continue;
      const Timestamp start(record_start_ns.load());
      if (s->t() < start) continue;  // captured before the recording started
      if (duration_ns > 0 && s->t() - start >= duration_ns) {
        RequestStop("duration");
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
        RequestStop("frames");
        break;
      }
    }
    RequestStop("end_of_input");
  }

  void FeedLoop() {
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

  // Any sample the writer failed to write means the file can no longer grow.
  std::optional<std::string> WriterFailure(const ve::WriterStats& st) const {
    uint64_t n = st.sonar.dropped[static_cast<int>(ve::DropReason::kEncodeError)];
    for (const auto& t : st.video) n += t.dropped[static_cast<int>(ve::DropReason::kEncodeError)];
    if (n == 0) return std::nullopt;
    return "writing " + path.string() + " failed (disk full, file size limit or I/O error)";
  }

  void ShowPreview() {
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
        cv::Mat fan = RenderFan(*v, 300);
        if (!fan.empty()) cv::imshow("Sonar", fan);
      }
    }
    const int key = cv::waitKey(30);
    if (key < 0) return;
    const int k = key & 0xFF;
    if (k == 'q') {
      RequestStop("key");
    } else if (k == '\\') {
      ToggleRecording();
    } else {
      keys->HandleKey(k);
    }
  }
};

Recorder::Recorder(RecorderOptions options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->opt = std::move(options);
}

Recorder::~Recorder() = default;

void Recorder::RequestStop(const std::string& reason) { impl_->RequestStop(reason); }
void Recorder::ToggleRecording() { impl_->ToggleRecording(); }
void Recorder::SetSource(std::unique_ptr<bm::CaptureSource> source) { impl_->injected_source = std::move(source); }

RecorderSummary Recorder::Run() {
  Impl& m = *impl_;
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
  const fs::path out_dir = m.path.has_parent_path() ? m.path.parent_path() : fs::current_path();
  SERDP_CHECK_THROW(fs::is_directory(out_dir), OutputError, "output directory ", out_dir.string(), " does not exist");

  m.OpenCamera();
  m.queue = std::make_unique<BoundedQueue<bm::CaptureSample>>(opt.queue_depth);
  m.OpenSonar();

  bool display = opt.display;
  if (display) {
    const char* d = std::getenv("DISPLAY");
    if (!d || !*d) {
      spdlog::warn("--display: no DISPLAY, running headless");
      display = false;
    } else {
      spdlog::info("{}", bm::CameraKeyController::Help());
    }
  }
  m.opt.display = display;

  if (!opt.start_paused) {
    m.StartRecording();
  } else {
    spdlog::info("waiting for SIGUSR1 (or \\ in the preview) to start recording");
  }

  std::thread capture_thread([&m] { m.CaptureLoop(); });
  std::thread feed_thread([&m] { m.FeedLoop(); });

  // Supervision on this thread.
  const auto interval =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(opt.status_interval_s));
  auto next_status = std::chrono::steady_clock::now() + interval;
  std::vector<uint64_t> last_frames;
  int64_t last_pings = 0;
  auto last_status = std::chrono::steady_clock::now();
  bool in_outage = false;
  std::chrono::steady_clock::time_point outage_end{};
  bool outage_done = false;
  while (true) {
    if (display) {
      m.ShowPreview();
    } else {
      std::unique_lock l(m.state_mutex);
      m.state_cv.wait_for(l, std::chrono::milliseconds(50), [&] { return m.stop || m.start_requested.load(); });
    }
    if (m.Stopping()) break;
    if (m.start_requested.exchange(false)) {
      try {
        m.StartRecording();
      } catch (const std::exception& e) {
        m.RequestStop("error", e.what());
        break;
      }
    }
    const Timestamp now = m.clock.Now();
    if (m.recording.load() && opt.duration_s > 0 && m.RecSeconds(now) >= opt.duration_s + 1.0) {
      // The capture thread stops at the first frame past the duration; this covers a
      // source that stopped delivering.
      m.RequestStop("duration");
      break;
    }
    auto w = m.Writer();
    if (w) {
      if (auto fail = m.WriterFailure(w->Stats())) {
        spdlog::error("{}; stopping", *fail);
        m.RequestStop("write_error", *fail);
        break;
      }
    }
    // Embedded sonar outage (test hook).
    if (m.sim_server && opt.sim_sonar_outage_at_s >= 0 && !outage_done && !in_outage && m.recording.load() &&
        m.RecSeconds(now) >= opt.sim_sonar_outage_at_s) {
      spdlog::warn("test hook: stopping the sonar simulator for {:.1f} s", opt.sim_sonar_outage_s);
      m.sim_server->Stop();
      in_outage = true;
      outage_end = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                          std::chrono::duration<double>(opt.sim_sonar_outage_s));
    }
    if (in_outage && std::chrono::steady_clock::now() >= outage_end) {
      spdlog::warn("test hook: restarting the sonar simulator on port {}", m.sim_data_port);
      try {
        m.StartSimSonar();
      } catch (const std::exception& e) {
        spdlog::error("restarting the sonar simulator failed: {}", e.what());
      }
      in_outage = false;
      outage_done = true;
    }
    const auto wall = std::chrono::steady_clock::now();
    if (wall >= next_status) {
      next_status += interval;
      const double dt = std::chrono::duration<double>(wall - last_status).count();
      last_status = wall;
      std::ostringstream line;
      line << (m.recording.load() ? "REC " : "paused");
      if (m.recording.load()) line << Num(m.RecSeconds(now)) << " s";
      int64_t file_bytes = 0;
      int64_t drops = m.dropped_queue_full.load() + m.dropped_bad_frame.load();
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
        file_bytes = static_cast<int64_t>(fs::file_size(m.path, ec));
        if (ec) file_bytes = 0;
      }
      drops += m.capture->pairing_stats().dropped();
      int64_t pings;
      {
        std::lock_guard l(m.sonar_mutex);
        pings = m.pings_received;
      }
      if (opt.sonar != "none") line << " | sonar " << Num(static_cast<double>(pings - last_pings) / dt) << " pings/s";
      last_pings = pings;
      const int64_t free_b = FreeBytes(out_dir);
      line << " | queue " << m.queue->size() << "/" << m.queue->capacity() << " | drops " << drops << " | "
           << Num(static_cast<double>(file_bytes) / 1e6) << " MB | disk free " << Num(static_cast<double>(free_b) / 1e9)
           << " GB";
      if (opt.status_line) std::fprintf(stderr, "%s\n", line.str().c_str());
      // Disk watchdog: keep room for the final index rewrite (about the file's size).
      if (w && free_b >= 0 && free_b < opt.min_free_mb * 1'000'000 + file_bytes) {
        const std::string msg = "disk nearly full (" + Num(static_cast<double>(free_b) / 1e6) + " MB free, need " +
                                Num(static_cast<double>(opt.min_free_mb) + static_cast<double>(file_bytes) / 1e6) +
                                " MB to finalize safely)";
        spdlog::error("{}; stopping and finalizing {}", msg, m.path.string());
        m.RequestStop("disk_low", msg);
        break;
      }
    }
  }

  // Shutdown: capture first, then drain the queue into the encoders, then sonar, then close.
  m.capture->Stop();
  capture_thread.join();
  m.queue->Stop();
  feed_thread.join();
  if (m.client) m.client->Stop();
  if (m.sim_server) m.sim_server->Stop();
  const Timestamp end = m.clock.Now();

  RecorderSummary s;
  {
    std::lock_guard l(m.state_mutex);
    s.stop_reason = m.stop_reason;
    s.error = m.stop_error;
  }
  s.file = m.path.string();
  s.camera = m.info.name;
  s.stereo = m.info.cameras == 2;
  s.track_names = m.track_names;
  s.samples_captured = m.captured.load();
  s.max_pair_skew_ms = static_cast<double>(m.max_skew_ns.load()) * 1e-6;
  auto w = m.Writer();
  if (w) {
    s.duration_s = m.RecSeconds(end);
    ve::WriterStats st;
    try {
      st = w->Close();
      s.finalized = true;
    } catch (const std::exception& e) {
      st = w->Stats();
      spdlog::error("finishing {}: {}", m.path.string(), e.what());
      if (s.error.empty()) s.error = e.what();
      if (s.stop_reason != "write_error" && s.stop_reason != "disk_low") s.stop_reason = "write_error";
      // A failed index rewrite leaves a partial temporary; the fragmented file stays readable.
      std::error_code ec;
      fs::remove(m.path.string() + ".indexing", ec);
    }
    for (const auto& t : st.video) {
      s.frames_written.push_back(static_cast<int64_t>(t.written));
      for (int r = 0; r < static_cast<int>(ve::DropReason::kCount); ++r)
        if (t.dropped[r])
          s.drops["writer_" + t.title + "_" + ve::ToString(static_cast<ve::DropReason>(r))] +=
              static_cast<int64_t>(t.dropped[r]);
    }
    s.pings_written = static_cast<int64_t>(st.sonar.written);
    for (int r = 0; r < static_cast<int>(ve::DropReason::kCount); ++r)
      if (st.sonar.dropped[r])
        s.drops["writer_sonar_" + ve::ToString(static_cast<ve::DropReason>(r))] +=
            static_cast<int64_t>(st.sonar.dropped[r]);
    std::error_code ec;
    s.file_bytes = static_cast<int64_t>(fs::file_size(m.path, ec));
    if (m.head) {
      try {
        s.ground_truth_poses = m.WriteGroundTruth();
        s.ground_truth = GroundTruthPath(m.path).string();
      } catch (const std::exception& e) {
        spdlog::error("cannot write the ground truth: {}", e.what());
        if (s.error.empty()) s.error = e.what();
      }
    }
  } else {
    s.file.clear();
    s.track_names.clear();
  }
  if (m.dropped_queue_full.load()) s.drops["capture_queue_full"] = m.dropped_queue_full.load();
  if (m.dropped_bad_frame.load()) s.drops["bad_frame"] = m.dropped_bad_frame.load();
  const auto ps = m.capture->pairing_stats();
  if (ps.unpaired[0]) s.drops["unpaired_left"] = ps.unpaired[0];
  if (ps.unpaired[1]) s.drops["unpaired_right"] = ps.unpaired[1];
  if (ps.late[0]) s.drops["late_left"] = ps.late[0];
  if (ps.late[1]) s.drops["late_right"] = ps.late[1];
  for (const auto& [reason, n] : m.capture->source_stats().drops)
    if (n) s.drops["source_" + reason] = n;
  {
    std::lock_guard l(m.sonar_mutex);
    s.pings_received = m.pings_received;
    s.pings_not_recording = m.pings_not_recording;
    s.sonar_gaps = m.gaps;
    s.sonar_disconnects = m.disconnects;
    if (w && opt.sonar != "none") {
      const Timestamp last = m.last_ping ? *m.last_ping : Timestamp(m.record_start_ns.load());
      // End of the recording window (pings after it are not recorded): the stop request, or
      // start + duration.
      Timestamp window_end = end;
      {
        std::lock_guard sl(m.state_mutex);
        if (m.stop_ns > 0) window_end = Timestamp(std::min(window_end.ns, m.stop_ns));
      }
      if (opt.duration_s > 0)
        window_end =
            Timestamp(std::min(window_end.ns, m.record_start_ns.load() + static_cast<int64_t>(opt.duration_s * 1e9)));
      if (window_end - last > static_cast<int64_t>(opt.sonar_gap_s * 1e9))
        s.sonar_gaps.push_back({m.RecSeconds(last), m.RecSeconds(window_end),
                                m.pending_disconnect.empty() ? "no pings at end" : m.pending_disconnect});
    }
  }
  if (m.client) {
    const auto c = m.client->counters();
    s.sonar_connects = static_cast<int64_t>(c.connects);
    s.sonar_reconnects = static_cast<int64_t>(c.reconnects);
  }
  if (s.stop_reason == "signal") {
    s.exit_code = exit_code::kInterrupted;
  } else if (s.stop_reason == "write_error" || s.stop_reason == "disk_low") {
    s.exit_code = exit_code::kIoError;
  } else if (s.stop_reason == "error") {
    s.exit_code = exit_code::kFailure;
  }
  for (const auto& g : s.sonar_gaps)
    spdlog::warn("sonar gap {:.2f}-{:.2f} s ({:.2f} s): {}", g.start_s, g.end_s, g.end_s - g.start_s, g.reason);
  return s;
}

}  // namespace serdp::recorder
