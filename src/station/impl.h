#pragma once
// Station::Impl: the io thread's server state (station.cpp) and the preview thread
// (preview.cpp). Sessions live on the io thread only; the preview thread posts to it.
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "api.h"
#include "station/asio.h"
#include "station/station.h"

namespace serdp::station {

class WsSession;
struct Outgoing;

// The stereo SLAM on the live pairs (slam.cpp): its own thread takes the newest pair whenever it
// is free (the pairs in between are skipped for SLAM, counted; the file has them all), pushes
// the trajectory and cloud to the pages, and writes them beside the file at the end.
class LiveSlam {
 public:
  explicit LiveSlam(Station::Impl& station);
  ~LiveSlam();
  // Stops the thread, finishes the map, writes X.trajectory.tum and X.cloud.ply. Idempotent.
  void Finish();
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// One message to every client: text (status JSON) or binary (kind byte + JPEG).
struct Outgoing {
  std::shared_ptr<const std::string> data;
  bool binary = false;
};

struct Station::Impl {
  // First member: destroyed last, after everything that holds its executor.
  boost::asio::io_context io;
  StationOptions opt;
  recorder::Recorder& rec;
  Api api;
  std::optional<boost::asio::ip::tcp::acceptor> acceptor;
  std::thread io_thread, preview_thread;
  uint16_t bound_port = 0;
  bool started = false, stopped = false;

  std::set<std::shared_ptr<WsSession>> sessions;  // io thread only
  std::string three_js;                           // read once at Start
  std::unique_ptr<LiveSlam> slam;

  std::mutex wake_mutex;
  std::condition_variable wake_cv;
  bool stopping = false;  // guarded by wake_mutex

  std::atomic<int64_t> http_requests{0}, refused{0}, clients{0}, ws_sent{0}, ws_dropped{0}, previews{0};

  Impl(StationOptions o, recorder::Recorder& r) : opt(std::move(o)), rec(r), api(r) {}
  StationStats Stats() const;
  void Accept();               // io thread
  void Broadcast(Outgoing m);  // any thread
  void PreviewLoop();          // preview thread (preview.cpp)
};

}  // namespace serdp::station
