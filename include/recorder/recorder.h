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
#include <memory>

#include "core/error.h"
#include "core/error_kinds.h"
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::recorder
