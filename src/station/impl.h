#pragma once
// The server every page shares (station.cpp): HTTP requests, WebSocket clients with bounded
// queues, the token / Origin / Host rules. Station::Impl (the recorder's page, preview.cpp,
// slam.cpp) and the player's page (player.cpp) derive from it and add their API and threads.
// Sessions live on the io thread only; other threads post to it (Broadcast).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <thread>

#include "api.h"
#include "core/trajectory.h"
#include "station/asio.h"
#include "station/station.h"

namespace serdp {
class JsonWriter;
}
namespace serdp::lsdslam::stereo {
class StereoSlam;
}

namespace serdp::station {

class WsSession;

// The SLAM members of a "slam" message (slam.cpp): dropped_by_slam, poses, trajectory [x, y, z,
// ...], last_t and, with `cloud`, cloud_points and cloud (subsampled to about 20 000 points).
// Call on the thread that feeds the SLAM.
void SlamMembers(JsonWriter& j, const lsdslam::stereo::StereoSlam& slam, bool cloud);

// One message to every client: text (JSON) or binary (kind byte + JPEG).
struct Outgoing {
  std::shared_ptr<const std::string> data;
  bool binary = false;
};

struct Server {
  // First member: destroyed last, after everything that holds its executor.
  boost::asio::io_context io;
  StationOptions opt;
  std::string index = "/";  // the compiled-in page served at "/"
  std::optional<boost::asio::ip::tcp::acceptor> acceptor;
  std::thread io_thread;
  uint16_t bound_port = 0;
  bool started = false, stopped = false;

  std::set<std::shared_ptr<WsSession>> sessions;  // io thread only
  std::string three_js;                           // read once at Listen

  std::mutex wake_mutex;
  std::condition_variable wake_cv;
  bool stopping = false;  // guarded by wake_mutex

  std::atomic<int64_t> http_requests{0}, refused{0}, clients{0}, ws_sent{0}, ws_dropped{0}, previews{0},
      previews_deferred{0};

  explicit Server(StationOptions o) : opt(std::move(o)) {}
  virtual ~Server() = default;
  // An /api/ request that passed the security checks (io thread).
  virtual Reply Route(std::string_view method, std::string_view path, const Query& query) = 0;
  virtual StationStats Stats() const;

  // Binds (random token for a non-loopback address), reads three.js, starts the io thread.
  // CantCreateError if the address cannot be bound.
  void Listen();
  // Wakes the workers (stopping = true): call, join them, then Close().
  void Wake();
  // Closes the acceptor and every session, joins the io thread.
  void Close();
  std::string Url() const;
  void Accept();               // io thread
  void Broadcast(Outgoing m);  // any thread
  // Waits (at most `max`) until every client's queue has been written: the last message of a
  // run reaches the pages before Close. Any thread but the io thread.
  void Flush(std::chrono::milliseconds max);
};

// The stereo SLAM on the live pairs (slam.cpp): its own thread takes the newest pair whenever it
// is free (the pairs in between are skipped for SLAM, counted; the file has them all), pushes
// the trajectory and cloud to the pages, and writes them beside the file at the end.
class LiveSlam {
 public:
  explicit LiveSlam(Station::Impl& station);
  ~LiveSlam();
  // Stops the thread, finishes the map, writes X.trajectory.tum and X.cloud.ply. Idempotent.
  void Finish();
  void AddStats(StationStats* s) const;  // the slam_* counters
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// serdp_recorder --fuse (fuse.cpp): the pings fused into an occupancy grid with the live SLAM's
// poses on its own thread; occupied voxels to the pages ("fusion" messages). At the end
// X.occupied.ply, X.mesh.ply and X.fusion.json beside the file: from every ping and stereo
// frame of the finalized file with the final trajectory (StationOptions::fuse_final_pass), or
// from the live grid.
class LiveFusion {
 public:
  LiveFusion(Station::Impl& station, const std::filesystem::path& mov, int64_t record_start_ns,
             const std::filesystem::path& extrinsic, double voxel);
  ~LiveFusion();
  void SetTrajectory(Trajectory t);  // the SLAM's newest, after each pair (the SLAM's thread)
  // Stops the thread, fuses the pings still waiting with the final trajectory (written to
  // `trajectory_file`, which the final pass reads), writes the outputs. Idempotent.
  void Finish(const Trajectory& final_trajectory, const std::filesystem::path& trajectory_file);
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

struct Station::Impl : Server {
  recorder::Recorder& rec;
  Api api;
  std::thread preview_thread;
  std::unique_ptr<LiveSlam> slam;

  Impl(StationOptions o, recorder::Recorder& r) : Server(std::move(o)), rec(r), api(r) {}
  Reply Route(std::string_view method, std::string_view path, const Query& query) override {
    return api.Handle(method, path, query, Stats());
  }
  StationStats Stats() const override;
  void PreviewLoop();  // preview thread (preview.cpp)
};

}  // namespace serdp::station
