// The embedded simulated sensor head (--sim, --camera sim): the head's set-up is the sim
// library's (CaptureHeadOptions, the gantry limits); here: its motion from --sim-trajectory,
// the Oculus simulator on loopback, and the ground truth written beside the recording.
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "pipeline.h"
#include "sim/capture_source.h"
#include "sim/motion.h"
#include "videoencoder/reader.h"

namespace serdp::recorder {

namespace bm = serdp::blackmagic;
namespace ve = serdp::videoencoder;

namespace {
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
}  // namespace

std::unique_ptr<bm::CaptureSource> Recorder::Impl::OpenSimHead(const bm::SourceOptions& so) {
  sim::SensorHeadOptions ho = sim::CaptureHeadOptions(opt.size, opt.fps);
  if (opt.sim_trajectory == "orbit" || opt.sim_trajectory == "static") {
    // The gantry moves over the recording (its default 10 s when no --duration).
    const double d = opt.duration_s > 0 ? opt.duration_s : sim::GantryOptions{}.duration;
    ho.gantry = opt.sim_trajectory == "static" ? sim::StaticGantry(d, ho.gantry) : sim::OrbitGantry(d, 0, ho.gantry);
  } else {
    ho.trajectory = ReadTumTrajectory(opt.sim_trajectory);
  }
  head = std::make_shared<sim::SensorHead>(ho, *clock);
  return sim::OpenSimCamera(head, so);
}

void Recorder::Impl::StartSimSonar() {
  if (!sim_server_configured) {
    sim_server_options.bind_address = "127.0.0.1";
    sim_server_options.status_address = "127.0.0.1";
    sim_server_options.status_port = FreeUdpPort();
    sim_server_options.broadcast = false;
    sim_server_options.max_ping_hz = opt.sim_ping_hz;
    // Default: pings ray-traced from the tank the cameras see; --sim-synthetic-sonar: the
    // oculus library's synthetic sphere scene.
    sim_server_options.source = (head && opt.sim_head_sonar) ? head->MakePingSource() : nullptr;
    sim_server_options.clock = clock;
    sim_server_configured = true;
  }
  sim_server_options.data_port = sim_data_port;  // 0 the first time: ephemeral; then the same port
  sim_server = std::make_unique<oculus::SimulatorServer>(sim_server_options);
  sim_server->Start();
  sim_data_port = sim_server->data_port();
  spdlog::info("embedded sonar simulator on 127.0.0.1:{} (status UDP {})", sim_data_port,
               sim_server_options.status_port);
}

void Recorder::Impl::WriteSimCalibration(ve::WriterOptions* wo) {
  // Beside the file and (calibration) embedded, so SLAM and fusion can run on the recording itself.
  try {
    WriteStereoCalibration(CalibrationPath(path), head->calibration());
    WriteSonarExtrinsic(SonarExtrinsicPath(path), head->extrinsic());
  } catch (const Error& e) {
    throw OutputError(e.what());
  }
  std::ifstream in(CalibrationPath(path));
  std::stringstream text;
  text << in.rdbuf();
  wo->calibration = text.str();
  wo->metadata["recorder.sim_trajectory"] = opt.sim_trajectory;
}

// Per recorded left frame: its file pts (90 kHz ticks from the recording start, exactly what
// MovReader and lsd_slam_cli report) and the left camera's world pose.
int64_t Recorder::Impl::WriteGroundTruth(bool from_file) {
  // One pose per left frame, at its file time in the video time base (1/90000 s).
  const int64_t start = record_start_ns.load();
  auto ticks_of = [](int64_t ns) {
    return static_cast<int64_t>(std::llround(static_cast<double>(ns) * 90000.0 / 1e9));
  };
  std::set<int64_t> in_file;
  if (from_file) {
    // After a write error the file holds fewer frames than the writer took: list those it holds
    // (the contract is one pose per frame in the file). A file nothing can be read from has none.
    try {
      ve::ReaderOptions ro;
      ro.decode_video = false;
      ro.sonar = false;
      ve::MovReader reader(path, ro);
      while (auto sample = reader.Next())
        if (const auto* v = std::get_if<ve::VideoSample>(&*sample); v && v->track == 0)
          in_file.insert(ticks_of(v->pts.ns));
    } catch (const std::exception& e) {
      spdlog::warn("{}: unreadable after the write error ({}): the ground truth lists no pose", path.string(),
                   e.what());
    }
  }
  Trajectory traj;
  traj.reserve(gt_frame_times.size());
  for (const Timestamp t : gt_frame_times) {
    const int64_t ticks = ticks_of(t.ns - start);
    if (from_file && !in_file.count(ticks) && !in_file.count(ticks - 1) && !in_file.count(ticks + 1)) continue;
    traj.push_back(StampedPose::From(static_cast<double>(ticks) / 90000.0, head->WorldFromLeft(t)));
  }
  WriteTumTrajectory(GroundTruthPath(path), traj);
  return static_cast<int64_t>(traj.size());
}

}  // namespace serdp::recorder
