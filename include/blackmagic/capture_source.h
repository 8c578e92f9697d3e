#pragma once
// Capture sources: anything that delivers camera frames stamped on the shared clock.
//
//   auto src = OpenSource("euroc:/data/V1_01", opts);   // or folder:, video:, v4l2:, decklink
//   SynchronizedCapture cap(std::move(src));
//   while (auto sample = cap.Next()) { ... sample->frames[0], frames[1] ... }
//
// A source hands out single frames (camera 0 or 1) in capture order; SynchronizedCapture
// turns them into mono samples or timestamp-matched stereo pairs (StereoPairer).
#include <atomic>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "blackmagic/camera_control.h"
#include "blackmagic/frame.h"
#include "blackmagic/stereo_pairer.h"
#include "core/time.h"

namespace serdp::blackmagic {

struct SourceInfo {
  std::string name;   // e.g. "euroc:/data/V1_01 (stereo)"
  int cameras = 1;    // 1 mono, 2 stereo
  cv::Size size;      // frame size; (0,0) when unknown before the first frame
  double fps = 0;     // nominal rate, 0 if unknown
  bool live = false;  // frames arrive in real time (driver, simulator); else read from files
  int bit_depth = 8;  // 8, or 10/16 for deep sources (delivered as CV_16U)
};

// Counters of a source. drops maps a reason ("no_input_signal", "queue_full",
// "read_error", "missing_file", ...) to a count.
struct SourceStats {
  int64_t delivered = 0;
  std::map<std::string, int64_t> drops;
};

class CaptureSource {
 public:
  virtual ~CaptureSource() = default;
  virtual SourceInfo info() const = 0;

  // Blocks until the next frame of any camera. std::nullopt at the end of the stream or
  // after Stop(). Called from one thread at a time.
  virtual std::optional<VideoFrame> Read() = 0;

  // Thread-safe; makes a blocked or later Read return std::nullopt.
  virtual void Stop() = 0;

  virtual SourceStats stats() const = 0;

  // Where camera-control packets for this source's cameras go (DeckLink: SDI VANC on the
  // output; simulator: applied to the simulated cameras), or nullptr when the source has no
  // control path. Owned by the source.
  virtual CameraControlOutput* camera_control() { return nullptr; }
};

// Options shared by the sources the factory builds.
struct SourceOptions {
  // Clock for capture timestamps. Default (nullptr): SteadyClock::Instance().
  Clock* clock = nullptr;
  // Open two cameras (left/right). File sources look for cam0/cam1 or left/right subfolders,
  // video sources split side-by-side frames or take "A,B" as two files, v4l2 takes "A,B".
  bool stereo = false;
  // File sources: deliver frames at their recorded/nominal times against the clock
  // (true, default) or as fast as they can be read (false; timestamps are still the
  // recorded offsets from the start, so pairing and file pts are unchanged).
  bool realtime = true;
  // Resize every frame to this size when non-empty (file sources); requested capture size
  // for live devices (V4L2, simulator). Default: native size.
  cv::Size size;
  // Nominal rate: for image folders without timestamps (default 0 means 30 fps) and the
  // requested rate of live devices (0 = device default).
  double fps = 0;
  // Repeat file sources from the start when they end (timestamps keep increasing).
  bool loop = false;

  void Validate() const;
  Clock& GetClock() const;
};

// Builds a source from a spec: folder:DIR | euroc:DIR | video:FILE[,FILE2] |
// v4l2:DEV[,DEV2] | decklink[:N]. Throws InvalidArgument for an unknown kind, IoError when
// the input cannot be opened, Error when the backend is not compiled in (decklink).
// The simulated head ("sim") is a source of the sim library, above this one:
// recorder::OpenCameraSource resolves it and forwards every other spec here.
std::unique_ptr<CaptureSource> OpenSource(const std::string& spec, const SourceOptions& options);

// Image folder: all *.png/*.jpg/*.jpeg/*.tif/*.tiff/*.bmp/*.pgm/*.ppm files sorted by name,
// at options.fps (default 30). Stereo: DIR/left + DIR/right, or DIR/cam0 + DIR/cam1
// (the i-th files of both form a pair; both get the same timestamp).
std::unique_ptr<CaptureSource> OpenImageFolder(const std::filesystem::path& dir, const SourceOptions& options);

// EuRoC MAV layout: DIR/mav0/camK/data.csv ("#timestamp [ns],filename") and camK/data/.
// DIR may be the dataset root or mav0 itself. Timestamps keep the recorded spacing:
// t = start + (t_csv - first t_csv). CSV rows whose image file is missing are skipped and
// counted as "missing_file".
std::unique_ptr<CaptureSource> OpenEuroc(const std::filesystem::path& dir, const SourceOptions& options);

// Any file OpenCV's FFmpeg backend can read. Timestamps follow the container's frame
// times. Stereo: "A,B" two files frame by frame, or one side-by-side file split in half.
std::unique_ptr<CaptureSource> OpenVideoFile(const std::string& files, const SourceOptions& options);

// V4L2 device(s) through OpenCV (e.g. "/dev/video0" or "0"; stereo "/dev/video0,/dev/video1",
// grabbed back to back then retrieved). Timestamp = clock time right after the grab.
std::unique_ptr<CaptureSource> OpenV4l2(const std::string& devices, const SourceOptions& options);

// Mono samples, or stereo pairs matched by timestamp. Thread-compatible: Next() from one
// thread, Stop() from any.
class SynchronizedCapture {
 public:
  explicit SynchronizedCapture(std::unique_ptr<CaptureSource> source, PairerOptions pairing = {});

  // Next mono frame or complete pair; std::nullopt at end of stream or after Stop().
  std::optional<CaptureSample> Next();
  void Stop();

  SourceInfo info() const { return source_->info(); }
  SourceStats source_stats() const { return source_->stats(); }
  // Pairing counters (stereo only); safe to read from any thread.
  PairerStats pairing_stats() const;
  CaptureSource& source() { return *source_; }

 private:
  std::unique_ptr<CaptureSource> source_;
  StereoPairer pairer_;
  std::deque<CaptureSample> ready_;
  mutable std::mutex stats_mutex_;
  PairerStats stats_snapshot_;
  bool stereo_;
  bool flushed_ = false;
};

}  // namespace serdp::blackmagic
