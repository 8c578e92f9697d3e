#pragma once
// What a recording did: the JSON summary serdp_recorder prints on stdout (docs/recorder.md).
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace serdp::recorder {

// Why the recording ended. ToString gives the summary's "stop_reason" strings.
enum class StopReason {
  kNone,        // "none": not stopped (a summary never carries it after Run)
  kDuration,    // "duration": --duration reached
  kFrames,      // "frames": --frames capture instants recorded
  kEndOfInput,  // "end_of_input": the source ended (file sources)
  kSignal,      // "signal": SIGINT/SIGTERM (exit code 130)
  kKey,         // "key": q in the preview
  kOperator,    // "operator": the station's stop button
  kDiskLow,     // "disk_low": free space would not leave room to finalize (exit code 74)
  kWriteError,  // "write_error": the writer could not write a sample or finalize (exit code 74)
  kError,       // "error": anything else after the start (exit code 1)
};
std::string_view ToString(StopReason reason);
// The tool's exit code for a recording that ended this way (core/exit_codes.h).
int StopExitCode(StopReason reason);

struct SonarGap {
  double start_s = 0;  // recording time of the last ping before the gap
  double end_s = 0;    // recording time of the first ping after (or of the end)
  std::string reason;  // "disconnect: ...", "stall", "no pings at end"
};

struct RecorderSummary {
  std::string file;
  StopReason stop_reason = StopReason::kNone;
  std::string error;  // message when stop_reason is write_error / disk_low / error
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
  int64_t sonar_connect_failures = 0;  // connection attempts that failed
  // Camera sim: X.groundtruth.tum, X.calibration.yaml, X.sonar_extrinsic.yaml beside X.mov.
  std::string ground_truth;
  int64_t ground_truth_poses = 0;
  bool finalized = false;  // file rewritten with a full index
  int64_t file_bytes = 0;
  int exit_code = 0;

  // Sum of the writer's sonar drops (the writer_sonar_* entries of drops).
  int64_t sonar_drops() const;
  std::string ToJson() const;
};

}  // namespace serdp::recorder
