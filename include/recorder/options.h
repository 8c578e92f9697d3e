#pragma once
// What serdp_recorder records and when it stops (docs/recorder.md): the options of
// recorder::Recorder, one per command-line flag.
#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/time.h"

namespace serdp::recorder {

struct RecorderOptions {
  // sim | folder:DIR | euroc:DIR | video:FILE | v4l2:DEV | decklink[:N] (OpenCameraSource)
  std::string camera = "sim";
  bool stereo = false;
  // none | auto | IP[:PORT]. With sim = true, "auto" reaches the embedded simulator.
  std::string sonar = "none";
  // Embedded sensor head: simulated cameras in process + an oculus simulator on loopback.
  bool sim = false;
  double duration_s = 0;             // 0 = until stopped
  int64_t max_frames = 0;            // capture instants to record; 0 = unlimited
  std::filesystem::path output;      // -o FILE.mov
  std::filesystem::path output_dir;  // or DIR/vid_YYYYMMDD_HHMMSS.mov
  // Replace an existing FILE.mov and its side files (--force); never a camera's input file.
  bool overwrite = false;
  cv::Size size;                     // requested/forced frame size (0 = native)
  double fps = 0;                    // requested rate (0 = source default)
  std::string codec = "prores_aw";   // prores_aw | prores_ks
  std::string profile = "standard";  // proxy | lt | standard | hq
  bool start_paused = false;         // wait for SIGUSR1 (the \ key, the station) before recording
  // Stop cleanly when free space would drop below this (plus room for finalizing).
  int64_t min_free_mb = 256;
  bool display = false;    // preview window (only when a display exists)
  bool live_view = false;  // keep the latest frames and ping for Recorder::LatestFrames (--ui)
  // Capture samples buffered in front of the encoders: 2 s at 30 fps, so a transient slowdown of
  // the encoders is absorbed in memory instead of dropped (1080p stereo, 8-bit: up to ~750 MB).
  size_t queue_depth = 60;
  double status_interval_s = 1.0;
  bool status_line = true;       // the once-per-interval status line on stderr (-q: off)
  uint8_t camera_address = 255;  // camera-control destination: 1, 2 or 255 (all)
  bool realtime = true;          // file sources: play at recorded speed
  bool loop = false;             // file sources: loop
  // Test hook: stop the embedded sonar simulator at `outage_at_s` after the start of the
  // recording for `outage_s` seconds, then restart it on the same port.
  double sim_sonar_outage_at_s = -1;
  double sim_sonar_outage_s = 0;
  // Sonar ping rate cap of the embedded simulator (Hz, 0 = protocol table).
  double sim_ping_hz = 0;
  double sonar_gap_s = 1.0;  // a silence longer than this is reported as a sonar gap
  // A sonar (--sonar auto|IP, or the embedded simulator) must connect within this many seconds
  // of the start, else Run throws NoInputError (exit 66) before any file is written; with
  // sonar_optional it records video alone (loud warning, the gap counted, reconnect retried).
  double sonar_connect_wait_s = 5.0;
  bool sonar_optional = false;
  // Ping rate asked of the sonar: normal (10 Hz) | high (15) | highest (40) | low | lowest.
  std::string ping_rate = "normal";
  // Embedded Oculus simulator without the simulated cameras (benchmarks with other sources).
  bool sim_sonar = false;
  // Treat the source as live (drop-and-count when the encoders fall behind) even when it is
  // a file or memory source (benchmarks).
  bool force_live = false;
  // Embedded simulator pings rendered from the simulated tank, the scene the cameras see
  // (default); false = the oculus library's synthetic sphere scene (--sim-synthetic-sonar).
  bool sim_head_sonar = true;
  // Simulated head motion (camera sim): orbit = the tank gantry orbit serdp_sim uses (r = 0.75 m
  // about the tank centre, within the gantry limits of sim/motion.h over --duration, 10 s when
  // unset) | static = the orbit's start pose | a TUM file (world_from_left_camera).
  std::string sim_trajectory = "orbit";
  // Clock of every timestamp (capture, pings, the writer's time zero, stop conditions).
  // Default (nullptr): SteadyClock::Instance(). Tests pass a ManualClock; a source given with
  // Recorder::SetSource must stamp on the same clock. Status line and outage hook pace on
  // real time whatever the clock.
  Clock* clock = nullptr;

  void Validate() const;  // InvalidArgument naming the flag
  Clock& GetClock() const { return clock ? *clock : SteadyClock::Instance(); }
};

// Ground-truth files written beside a --sim recording X.mov (docs/recorder.md).
std::filesystem::path GroundTruthPath(const std::filesystem::path& mov);     // X.groundtruth.tum
std::filesystem::path CalibrationPath(const std::filesystem::path& mov);     // X.calibration.yaml
std::filesystem::path SonarExtrinsicPath(const std::filesystem::path& mov);  // X.sonar_extrinsic.yaml

// "vid_YYYYMMDD_HHMMSS.mov" in dir (local time); appends _2, _3 ... if the name exists.
std::filesystem::path TimestampedOutput(const std::filesystem::path& dir);

}  // namespace serdp::recorder
