#pragma once
// The operator's station (docs/station.md): an HTTP + WebSocket server, run beside a
// recorder::Recorder, that serves one page with both camera previews, the sonar fan, the
// recording's counters and the camera / sonar / record controls.
//
//   station::StationOptions so;  station::ParseListen("8080", &so);
//   station::Station st(so, recorder);  st.Start();   // prints nothing; st.url() to show
//   recorder.Run();  st.Stop();
//
// Threads: one io thread (Boost.Beast, hidden here) and one low-priority preview thread that
// polls the recorder (Recorder::LatestFrames / LatestPing / Status), encodes JPEGs and pushes
// them to every WebSocket client. Each client has a bounded queue: a slow or vanished browser
// loses messages (counted), never blocks anything else. The recorder's threads never call
// into the station.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace serdp {
class YamlWriter;
}
namespace serdp::recorder {
class Recorder;
}

namespace serdp::station {

struct StationOptions {
  std::string address = "127.0.0.1";  // IPv4 or IPv6 literal to listen on
  uint16_t port = 8080;               // 0 = any free port (tests)
  // Required on every HTTP request and on the WebSocket when set. A non-loopback address
  // without one gets a random one at Start (printed with the URL).
  std::string token;
  double preview_fps = 4;   // camera previews and fan per second (0.5..30)
  int preview_width = 480;  // camera preview width in pixels (64..1920), height by aspect
  int fan_width = 480;      // sonar fan image width (64..1920)
  int jpeg_quality = 75;    // 10..100
  double status_hz = 2;     // status messages per second (0.2..20)
  size_t client_queue = 8;  // messages waiting per WebSocket client before dropping (1..1024)
  // serdp_recorder --slam: the stereo SLAM on the live pairs (station/slam.cpp), its trajectory
  // and cloud in the page's 3D view and, at the end, X.trajectory.tum / X.cloud.ply beside X.mov.
  bool slam = false;
  std::string slam_calib;  // stereo calibration; "" = the one the recording writes beside the file (sim)
  // serdp_recorder --fuse (needs slam): the pings fused with the SLAM's poses (station/fuse.cpp),
  // occupied voxels in the 3D view, X.occupied.ply / X.mesh.ply / X.fusion.json at the end.
  bool fuse = false;
  std::string fuse_extrinsic;  // camera-to-sonar extrinsic; "" = X.sonar_extrinsic.yaml beside the file (sim)
  double fuse_voxel_m = 0.05;  // voxel side (0.005..0.5 m): coarse, the whole fan is carved live
  // At the end, the outputs come from every ping and stereo frame of the finalized file, fused
  // with the final trajectory (fusion::RunPipeline, sonar + vision) at this voxel side; the
  // live grid (which sees only the pings the thread keeps up with) when false or when that fails.
  bool fuse_final_pass = true;
  double fuse_final_voxel_m = 0.01;    // 0.005..0.5 m
  int send_buffer_bytes = 262144;      // kernel send buffer per client (bounds what a stalled one holds)
  void Validate() const;               // InvalidArgument naming the field
  void Describe(YamlWriter& y) const;  // every field but the token
};

// "[ADDR:]PORT" (IPv6 as [ADDR]:PORT) into options.address / port; InvalidArgument if malformed.
void ParseListen(const std::string& listen, StationOptions* options);
// True for 127.0.0.0/8 and ::1.
bool IsLoopback(const std::string& address);

struct StationStats {
  int64_t http_requests = 0;
  int64_t refused = 0;           // requests / upgrades without the token or from another origin
  int64_t clients = 0;           // WebSocket clients connected now
  int64_t ws_sent = 0;           // messages written to clients
  int64_t ws_dropped = 0;        // messages dropped because a client's queue was full
  int64_t previews_encoded = 0;  // JPEGs (cameras + fan) encoded
  // Preview rounds skipped because the encoders are behind: their queue dropped capture samples
  // since the last round (capture_queue_full) or is more than a quarter full. The previews back
  // off (period doubled, up to 8x) while they are.
  int64_t previews_deferred = 0;
  int64_t controls_applied = 0;  // camera / sonar / record controls accepted
  int64_t controls_refused = 0;  // refused by validation (nothing sent)
  // --slam: pairs the SLAM took and skipped (it was busy; the file has them all), frames its
  // mapping dropped, poses in its trajectory (after Stop).
  int64_t slam_pairs_fed = 0, slam_pairs_skipped = 0, slam_frames_dropped = 0, slam_poses = 0;
};

class Station {
 public:
  // Validates the options (InvalidArgument). `recorder` must outlive the station.
  Station(StationOptions options, recorder::Recorder& recorder);
  ~Station();  // stops
  Station(const Station&) = delete;
  Station& operator=(const Station&) = delete;

  // Binds and starts the threads; CantCreateError if the address cannot be bound.
  void Start();
  // Closes every connection and joins the threads. Idempotent.
  void Stop();

  uint16_t port() const;             // the bound port (after Start)
  const std::string& token() const;  // "" when none is required
  // http://ADDR:PORT/ (with ?token=... when one is required): what to open in a browser.
  std::string url() const;
  StationStats stats() const;

  struct Impl;  // src/station/impl.h (its sessions name it)

 private:
  std::shared_ptr<Impl> impl_;
};

// serdp_recorder --ui [ADDR:]PORT [--ui-token T]: a started station for `recorder` with
// `options` (address and port from `listen`), nullptr when `listen` is empty
// (InvalidArgument for a bad address or option, CantCreateError if unbindable).
std::unique_ptr<Station> StartStation(recorder::Recorder& recorder, const std::string& listen,
                                      StationOptions options = {});

}  // namespace serdp::station
