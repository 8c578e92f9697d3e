#pragma once
// serdp_player FILE --ui [ADDR:]PORT (docs/station.md): a recording in the browser. A timeline
// to scrub or play (1x, 2x, every frame as fast as it decodes); at time t the page shows the
// left and right frames and the sonar ping whose pts are nearest t, and, when the SLAM's
// outputs are beside the file (X.trajectory.tum, X.cloud.ply) or in an lsd_slam_cli -o folder,
// the trajectory and cloud in the 3D view with the pose nearest t marked. Same server and
// security rules as the recorder's station (loopback by default, a token otherwise).
//
//   station::PlayerOptions po;  po.file = "rec.mov";  station::ParseListen("8080", &po.station);
//   station::Player p(po);  p.Start();  ... p.url() ...  p.Stop();
#include <cstdint>
#include <memory>
#include <string>

#include "station/station.h"

namespace serdp::station {

struct PlayerOptions {
  StationOptions station;  // address, port, token (the preview fields are not used)
  std::string file;        // the recording (.mov)
  // An lsd_slam_cli -o folder (trajectory.tum, cloud.ply); "" = X.trajectory.tum / X.cloud.ply
  // beside X.mov when present (serdp_recorder --slam writes them).
  std::string slam_dir;
  int image_width = 640;         // camera frames are scaled down to this width (64..1920)
  int fan_width = 480;           // sonar fan image width (64..1920)
  int jpeg_quality = 80;         // 10..100
  int max_cloud_points = 50000;  // cloud points sent to the page (subsampled above)
  void Validate() const;         // InvalidArgument naming the field
};

class Player {
 public:
  // Opens the file and reads its sample times (IoError / NoInputError, FormatError), the SLAM
  // outputs if any (FormatError if malformed; NoInputError if slam_dir has no trajectory.tum).
  explicit Player(PlayerOptions options);
  ~Player();  // stops
  Player(const Player&) = delete;
  Player& operator=(const Player&) = delete;

  void Start();  // binds and serves; CantCreateError if the address cannot be bound
  void Stop();   // idempotent
  uint16_t port() const;
  std::string url() const;  // what to open (with ?token=... when one is required)
  StationStats stats() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace serdp::station
