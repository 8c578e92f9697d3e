#pragma once
// lsd_slam_cli --ui [ADDR:]PORT (docs/station.md): the SLAM's 3D view in the browser while it
// processes a recording. The trajectory (every second), the keyframe cloud (every 4 s, and at
// once for a page that just connected) and the run's progress go to every connected page over
// the station's WebSocket; the newest pose is marked. Same server and security rules as the
// recorder's station (loopback by default, a token otherwise).
//
//   auto view = station::StartSlamView("8080", "", "rec.mov");   // nullptr when "" (no --ui)
//   for (...) { slam.ProcessFrame(...); view->Update(slam, progress); }
//   slam.Finish();  view->Finish(slam, progress);                 // the final state, then closes
//
// Update and Finish run on the thread that feeds the SLAM (the SLAM's getters are read there,
// between frames); they cost nothing while no page is connected.
#include <cstdint>
#include <memory>
#include <string>

#include "station/station.h"

namespace serdp::lsdslam::stereo {
class StereoSlam;
}

namespace serdp::station {

struct SlamProgress {
  int64_t read = 0;       // pairs read from the input
  int64_t total = 0;      // pairs in the input (0 = unknown)
  int64_t processed = 0;  // pairs given to the SLAM
  int64_t dropped = 0;    // pairs skipped before the SLAM (--realtime, behind)
  double t = 0;           // the last pair's time in the input (s)
};

class SlamView {
 public:
  // `input` is only shown (its file name). Validates the options (InvalidArgument).
  SlamView(StationOptions options, std::string input);
  ~SlamView();  // stops
  SlamView(const SlamView&) = delete;
  SlamView& operator=(const SlamView&) = delete;

  void Start();  // binds and serves; CantCreateError if the address cannot be bound
  // After a frame: pushes what is due (see above) when a page is connected.
  void Update(const lsdslam::stereo::StereoSlam& slam, const SlamProgress& progress);
  // After slam.Finish(): the final trajectory and cloud ("done": true) to every page, waits (at
  // most 3 s) until they are written, then stops.
  void Finish(const lsdslam::stereo::StereoSlam& slam, const SlamProgress& progress);
  void Stop();  // idempotent
  uint16_t port() const;
  std::string url() const;  // what to open (with ?token=... when one is required)
  StationStats stats() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

// lsd_slam_cli --ui [ADDR:]PORT [--ui-token T]: a started view, nullptr when `listen` is empty
// (InvalidArgument for a bad address, CantCreateError if unbindable).
std::unique_ptr<SlamView> StartSlamView(const std::string& listen, const std::string& token, const std::string& input);

}  // namespace serdp::station
