#pragma once
// The recording pipeline behind serdp_recorder (tool-internal library so tests can drive it):
//
//   capture thread --(bounded queue, drop-and-count)--> feeder thread --> MovWriter
//       (SynchronizedCapture: mono or pairs)              (per-track encoder threads, muxer)
//   oculus::Client io thread --(ping + receive time)--> MovWriter::AddSonar (own queue)
//   main thread: status line, stop conditions, disk watchdog, optional preview + keys.
//
// A full capture queue drops the whole sample (both frames of a pair) and counts it, so the
// two video tracks never drift apart. Sonar never waits behind video encoding.
#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/time.h"

namespace serdp::blackmagic {
class CaptureSource;
}

namespace serdp::recorder {

struct RecorderOptions {
  // sim | folder:DIR | euroc:DIR | video:FILE | v4l2:DEV | decklink[:N]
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
  cv::Size size;                     // requested/forced frame size (0 = native)
  double fps = 0;                    // requested rate (0 = source default)
  std::string codec = "prores_aw";   // prores_aw | prores_ks
  std::string profile = "standard";  // proxy | lt | standard | hq
  bool start_paused = false;         // wait for SIGUSR1 (or the \ key) before recording
  // Stop cleanly when free space would drop below this (plus room for finalizing).
  int64_t min_free_mb = 256;
  bool display = false;     // preview window (only when a display exists)
  size_t queue_depth = 16;  // capture samples buffered in front of the encoders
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
  // Ping rate asked of the sonar: normal (10 Hz) | high (15) | highest (40) | low | lowest.
  std::string ping_rate = "normal";
  // Embedded Oculus simulator without the simulated cameras (benchmarks with other sources).
  bool sim_sonar = false;
  // Treat the source as live (drop-and-count when the encoders fall behind) even when it is
  // a file or memory source (benchmarks).
  bool force_live = false;
  // Embedded simulator pings rendered from the simulated tank (same scene as the cameras)
  // instead of the oculus library's synthetic scene (default, cheaper).
  bool sim_head_sonar = false;
  // Simulated head motion (camera sim): orbit = the tank gantry orbit serdp_sim uses (r = 0.75 m
  // about the tank centre, <= 120 deg at <= 15 deg/s over --duration, 10 s when unset) |
  // static = the orbit's start pose | a TUM file (world_from_left_camera).
  std::string sim_trajectory = "orbit";

  void Validate() const;
};

struct SonarGap {
  double start_s = 0;  // recording time of the last ping before the gap
  double end_s = 0;    // recording time of the first ping after (or of the end)
  std::string reason;  // "disconnect: ...", "stall", "no pings at end"
};

struct RecorderSummary {
  std::string file;
  std::string stop_reason;  // duration | frames | signal | end_of_input | disk_low | write_error | key | error
  std::string error;        // message when stop_reason is write_error / disk_low / error
  std::string camera;
  bool stereo = false;
  double duration_s = 0;  // from the start of recording to the stop
  std::vector<std::string> track_names;
  std::vector<int64_t> frames_written;  // per video track
  int64_t samples_captured = 0;         // capture instants taken into the queue
  int64_t pings_written = 0;
  int64_t pings_received = 0;
  // Received outside the recording window (before the start, paused, after the stop): pings_received ==
  // pings_written + pings_not_recording + every writer_sonar_* drop.
  int64_t pings_not_recording = 0;
  std::map<std::string, int64_t> drops;  // reason -> count (only non-zero)
  double max_pair_skew_ms = 0;
  std::vector<SonarGap> sonar_gaps;
  int64_t sonar_connects = 0;
  int64_t sonar_reconnects = 0;
  int64_t sonar_disconnects = 0;
  // Camera sim: X.groundtruth.tum, X.calibration.yaml, X.sonar_extrinsic.yaml beside X.mov.
  std::string ground_truth;
  int64_t ground_truth_poses = 0;
  bool finalized = false;  // file rewritten with a full index
  int64_t file_bytes = 0;
  int exit_code = 0;

  std::string ToJson() const;
};

// The output file cannot be created (exit code 73).
class OutputError : public IoError {
 public:
  using IoError::IoError;
};

// Ground-truth files written beside a --sim recording X.mov (docs/recorder.md).
std::filesystem::path GroundTruthPath(const std::filesystem::path& mov);     // X.groundtruth.tum
std::filesystem::path CalibrationPath(const std::filesystem::path& mov);     // X.calibration.yaml
std::filesystem::path SonarExtrinsicPath(const std::filesystem::path& mov);  // X.sonar_extrinsic.yaml

class Recorder {
 public:
  explicit Recorder(RecorderOptions options);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Opens the sources and records until a stop condition; always finalizes what was
  // written. Throws serdp::Error only for set-up failures (bad camera spec, unopenable
  // output); failures while recording end up in the summary.
  RecorderSummary Run();

  // Uses `source` instead of opening options.camera (benchmarks, tests). Before Run().
  void SetSource(std::unique_ptr<blackmagic::CaptureSource> source);

  // Thread-safe; from the signal thread.
  void RequestStop(const std::string& reason);
  void ToggleRecording();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "vid_YYYYMMDD_HHMMSS.mov" in dir (local time); appends _2, _3 ... if the name exists.
std::filesystem::path TimestampedOutput(const std::filesystem::path& dir);

}  // namespace serdp::recorder
