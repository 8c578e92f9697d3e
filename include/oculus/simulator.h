#pragma once
// Protocol-true Oculus sonar simulator: status broadcasts on UDP, pings on TCP, driven by
// the fire messages clients send. Ping content comes from a pluggable PingSource.
//
// Extending: the synthetic test tank (library `sim`) implements PingSource::Render and is
// passed in SimulatorOptions::source. Render is called on the simulator's io thread, once
// per ping and per connected client, with the configuration that client last fired; it
// must be thread-compatible (no concurrent calls for one server) and should return
// quickly (at 40 Hz the budget is 25 ms).
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/time.h"
#include "oculus/messages.h"
#include "oculus/ping.h"
#include "oculus/sonar_image.h"

namespace serdp {
class Clock;
}

namespace serdp::oculus {

// Source of ping content for the simulator.
class PingSource {
 public:
  virtual ~PingSource() = default;
  // Renders one ping for `cfg` (intensities 0..1, quantized by the server) (range, frequency, gain, gamma...) with
  // n_beams beams (256 or 512, = cfg.n_beams) at time t (the simulator clock). The result's n_beams must equal n_beams;
  // n_ranges and range_resolution are the source's choice (see DefaultRangeGeometry for the sonar-like choice).
  virtual SonarImage Render(const FireConfig& cfg, int n_beams, Timestamp t) = 0;
  // Replay sources return a complete recorded message to send verbatim instead of
  // rendering (nullptr = call Render). Default: nullptr.
  virtual SharedBytes NextRecorded(const FireConfig& /*cfg*/, Timestamp /*t*/) { return nullptr; }
};

// M1200d-like geometry helpers for sources.
// Bearings: n_beams spaced uniformly in sin(bearing) over the aperture (130 deg at
// 1.2 MHz, 60 deg at 2.1 MHz), as a beamformer does: steps widen towards the edges
// (the real 2.1 MHz/256-beam table runs -3000..3000 with steps 22..26).
std::vector<int16_t> DefaultBearings(FreqMode freq, int n_beams);
// Range lines: resolution max(min_res, range/1000) with min_res 2.842 mm (2.1 MHz) or
// 4.9 mm (1.2 MHz); n_ranges = round(range / resolution). 2 m at 2.1 MHz -> 703 rows.
void DefaultRangeGeometry(const FireConfig& cfg, int* n_ranges, double* range_resolution);
// Speed of sound the simulated sonar reports: cfg.speed_of_sound, or Medwin's formula at
// 20 deg C for cfg.salinity when 0.
double SimulatedSpeedOfSound(const FireConfig& cfg);

// Quantizes a SonarImage for cfg.data_bits (v * max_value, clamped) into PingContent.
PingContent ToPingContent(const SonarImage& image, const FireConfig& cfg);

// Built-in synthetic scene: flat seabed, a few point-like spheres and a plane (a wall),
// rendered with the report's model: for each beam, intensity integrated over the elevation
// aperture of albedo * beam pattern * cos(incidence), plus speckle noise; then gain and
// gamma from the fire config.
struct SyntheticSceneOptions {
  double sonar_height_m = 0.8;  // above the seabed
  double tilt_down_deg = 15.0;  // sonar pitched down
  double seabed_albedo = 0.25;
  double noise_sigma = 0.03;   // additive noise floor (Rayleigh scale, 0..1 output units)
  int elevation_samples = 24;  // integration steps over the aperture
  uint64_t seed = 1;           // noise seed (deterministic)
  struct Sphere {
    double x, y, z;  // level frame at the sonar: x starboard, y down, z forward (m)
    double radius;
    double albedo;
  };
  // Level frame at the sonar (y down to the seabed at sonar_height_m); defaults rest on it.
  std::vector<Sphere> spheres = {
      {0.0, 0.68, 2.5, 0.12, 1.0}, {0.4, 0.65, 3.2, 0.15, 1.0}, {-0.5, 0.72, 1.8, 0.08, 0.8}};
  // A wall across the view at this forward distance (0 = none).
  double wall_distance_m = 3.8;
  double wall_albedo = 0.6;
  void Validate() const;
};
std::unique_ptr<PingSource> MakeSyntheticSource(const SyntheticSceneOptions& options = {});

// Replays the simple ping results of a raw or .oculus file in a loop, verbatim (ping ids
// as recorded). FormatError/IoError if the file holds no ping.
std::unique_ptr<PingSource> MakeReplaySource(const std::string& path);

// Faults the server can inject into the running stream (tests of the client's robustness).
enum class Fault {
  kDropConnections,   // close every client socket now
  kStall,             // stop sending pings for `duration` (sockets stay open)
  kGarbage,           // send `bytes` random bytes (never containing "SO") before the next ping
  kTruncatedMessage,  // send a ping header claiming the full size but only half the payload,
                      // then close the connection (a real sonar power loss)
  kOversizedMessage,  // send a header whose payloadSize exceeds kMaxMessageSize
  kStopBroadcast,     // stop the UDP status broadcasts
  kResumeBroadcast,
};

struct SimulatorOptions {
  std::string bind_address = "127.0.0.1";    // TCP listen address
  uint16_t data_port = kDefaultDataPort;     // 0 = ephemeral (see SimulatorServer::data_port)
  std::string status_address = "127.0.0.1";  // UDP destination of status broadcasts
  uint16_t status_port = kDefaultStatusPort;
  std::chrono::milliseconds status_interval{500};
  bool broadcast = true;  // SO_BROADCAST (needed for x.x.x.255)
  uint16_t device_id = 7892;
  uint16_t part_number = kPartNumberM1200d;
  // IP reported in the status message (so "auto" clients connect here); empty =
  // bind_address (or 127.0.0.1 if that is 0.0.0.0).
  std::string advertised_ip;
  // Caps the ping rate (Hz) below the protocol's table; 0 = table only.
  double max_ping_hz = 0;
  // Minimum interval between dummy messages while in standby.
  std::chrono::milliseconds dummy_interval{200};
  // nullptr = built-in synthetic scene.
  std::shared_ptr<PingSource> source;
  Clock* clock = nullptr;  // nullptr = SteadyClock::Instance()
  void Validate() const;
};

struct SimulatorStats {
  uint64_t clients_accepted = 0;
  uint64_t clients_connected = 0;  // right now
  uint64_t fire_messages = 0;
  uint64_t invalid_messages = 0;  // unparseable bytes from clients (resyncs)
  uint64_t pings_sent = 0;
  uint64_t pings_dropped = 0;  // not sent because the client's send queue was full
  uint64_t dummies_sent = 0;
  uint64_t status_sent = 0;
  uint64_t bytes_sent = 0;
};

// Called (on the io thread) when a ping goes out: the message and the send time.
using PingSentCallback = std::function<void(const SharedBytes&, Timestamp)>;

class SimulatorServer {
 public:
  explicit SimulatorServer(SimulatorOptions options);
  ~SimulatorServer();  // stops
  SimulatorServer(const SimulatorServer&) = delete;
  SimulatorServer& operator=(const SimulatorServer&) = delete;

  // Binds and starts the io thread. IoError if the port cannot be bound. Idempotent.
  void Start();
  // Closes sockets, joins the thread. Idempotent, thread-safe.
  void Stop();
  bool running() const;

  uint16_t data_port() const;  // actual TCP port (after Start; useful with port 0)
  SimulatorStats stats() const;
  // Last configuration fired by any client (default FireConfig before the first one).
  FireConfig last_config() const;
  // Fault injection (thread-safe). duration for kStall, bytes for kGarbage.
  void Inject(Fault fault, std::chrono::milliseconds duration = std::chrono::milliseconds(0), size_t bytes = 0);
  // Sends an arbitrary UDP datagram to the status destination (e.g. wrong sizes).
  void SendStatusDatagram(const Bytes& datagram);
  void SetPingSentCallback(PingSentCallback cb);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::oculus
