#pragma once
// The recording pipeline behind serdp_recorder (docs/recorder.md):
//
//   capture thread --(bounded queue, drop-and-count)--> feeder thread --> MovWriter
//       (SynchronizedCapture: mono or pairs)              (per-track encoder threads, muxer)
//   oculus::Client io thread --(ping + receive time)--> MovWriter::AddSonar (own queue)
//   calling thread (Run): status line, stop conditions, disk watchdog, optional preview + keys.
//
// A full capture queue drops the whole sample (both frames of a pair) and counts it, so the
// two video tracks never drift apart. Sonar never waits behind video encoding.
//
//   recorder::RecorderOptions o;  o.sim = true;  o.stereo = true;  o.duration_s = 4;  o.output = "rec.mov";
//   recorder::Recorder rec(o);
//   const recorder::RecorderSummary s = rec.Run();   // s.ToJson(), s.exit_code
#include <opencv2/core.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/error_kinds.h"
#include "oculus/messages.h"
#include "oculus/ping.h"
#include "recorder/options.h"
#include "recorder/summary.h"

namespace serdp::blackmagic {
class CaptureSource;
}

namespace serdp::recorder {

// The output file cannot be created (exit code 73).
class OutputError : public CantCreateError {
 public:
  using CantCreateError::CantCreateError;
};

// A snapshot of a running recording for a live view (the operator's station): what the status
// line prints, and more. Counters are totals since the start of Run.
struct LiveStatus {
  bool running = false;    // Run has opened the sources and not yet finished
  bool recording = false;  // writing now (false: waiting to start, paused or stopping)
  bool stopping = false;
  std::string file;  // "" until the recording starts
  double duration_s = 0;
  int64_t record_start_ns = 0;  // clock time of the file's time zero (0 until recording)
  std::string camera;           // source name
  int cameras = 0;
  cv::Size size;
  double fps = 0;
  std::vector<std::string> track_names;
  std::vector<int64_t> frames;  // per track, taken by the writer
  int64_t samples_captured = 0;
  std::map<std::string, int64_t> drops;  // reason -> count (only non-zero), the summary's names
  // Capture samples waiting for the encoders, and the queue's depth (--queue): a filling queue
  // means the encoders are behind, before anything is dropped.
  int64_t capture_queue = 0;
  int64_t capture_queue_capacity = 0;
  int64_t file_bytes = 0;
  int64_t disk_free_bytes = -1;  // of the output directory; -1 unknown
  bool sonar = false;            // a sonar is configured
  bool sonar_connected = false;
  std::string sonar_address;
  int64_t pings_received = 0;
  int64_t pings_written = 0;
  int64_t sonar_gaps = 0;
  int64_t sonar_disconnects = 0;
};

class Recorder {
 public:
  // Validates the options (InvalidArgument).
  explicit Recorder(RecorderOptions options);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Opens the sources and records until a stop condition; always finalizes what was
  // written. Throws serdp::Error only for set-up failures (bad camera spec: InvalidArgument,
  // unopenable input: IoError, unopenable output: OutputError); failures while recording end
  // up in the summary. Once per Recorder.
  RecorderSummary Run();

  // Uses `source` instead of opening options.camera (benchmarks, tests). Before Run().
  void SetSource(std::unique_ptr<blackmagic::CaptureSource> source);

  // Thread-safe (e.g. from a signal thread); the first request wins.
  void RequestStop(StopReason reason);
  void ToggleRecording();
  // True from the start of recording until a stop (or pause); thread-safe.
  bool recording() const;
  // Starts (or resumes) recording / pauses it; thread-safe, no-ops when already so.
  void StartRecording();
  void PauseRecording();

  // Live view (RecorderOptions::live_view), thread-safe, while Run runs.
  LiveStatus Status() const;
  // The latest capture instant (one frame per camera, shared buffers: do not write into them)
  // and the latest ping; empty / nullptr before the first.
  // `t` / `sequence` (optional) get its capture time and a count that grows with every instant.
  std::vector<cv::Mat> LatestFrames(Timestamp* t = nullptr, int64_t* sequence = nullptr) const;
  // The same for the latest ping: its receive time (the clock of the frames) and a count of pings.
  oculus::SharedBytes LatestPing(Timestamp* t = nullptr, int64_t* sequence = nullptr) const;
  // One camera-control command group to the source's camera-control output (the SDI output of
  // a DeckLink, else the log). InvalidArgument for a bad group; Error before Run opened the source.
  void SendCameraControl(const std::vector<uint8_t>& command_group);
  // The sonar's fire configuration; SetSonarConfig re-fires at once (InvalidArgument if invalid,
  // Error when there is no sonar).
  bool has_sonar() const;
  oculus::FireConfig SonarConfig() const;
  void SetSonarConfig(const oculus::FireConfig& config);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::recorder
