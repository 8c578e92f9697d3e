#pragma once
// MovWriter: the multi-track QuickTime recording (N ProRes 422 video tracks + a `gpmd` sonar
// track with GPMF/OCUS payloads + timecode + metadata), on one monotonic clock.
//
// Threading: AddVideoFrame/AddSonar are thread-safe and meant to be called from capture
// threads. Each video track has its own encoder thread (tracks encode in parallel); one mux
// thread interleaves by time and writes. Queues are bounded; a full queue blocks the caller
// (QueuePolicy::kBlock) or drops the sample (kDrop); every drop is counted by reason.
//
// Crash safety: the file is written as fragmented MOV (fragments <= fragment_duration_s), so a
// kill -9 loses at most the open fragment. Close() then rewrites it into a normal, fully
// indexed (moov at the end) .mov at the same path (atomic rename). See docs/container.md.
#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/time.h"

namespace serdp::videoencoder {

enum class ProresEncoder { kAw, kKs };                     // FFmpeg prores_aw (fast) / prores_ks (quality)
enum class ProresProfile { kProxy, kLt, kStandard, kHq };  // apco / apcs / apcn / apch
enum class QueuePolicy { kBlock, kDrop };

ProresProfile ParseProresProfile(const std::string& name);  // "proxy" | "lt" | "standard" | "hq"
std::string ToString(ProresProfile profile);
ProresEncoder ParseProresEncoder(const std::string& name);  // "prores_aw" | "prores_ks"
std::string ToString(ProresEncoder encoder);

struct VideoTrackOptions {
  std::string title = "cam0";  // "left"/"right" for stereo, "cam0" for mono
  int width = 0;               // frames must have exactly this size
  int height = 0;
  double nominal_fps = 30.0;  // for the timecode track and the rate tag only; pts come from timestamps
  std::string device;         // e.g. "DeckLink Duo 2 (1)"; stored as metadata
  void Validate() const;
};

struct WriterOptions {
  std::vector<VideoTrackOptions> video;  // 1 (mono) or 2 (stereo: left, right) tracks
  bool sonar = true;                     // add the gpmd sonar track
  std::string sonar_device = "Oculus M1200d";
  ProresEncoder encoder = ProresEncoder::kAw;
  ProresProfile profile = ProresProfile::kStandard;
  // Fragment length: at most this much (plus what is still queued) is lost on a crash. (0, 10].
  double fragment_duration_s = 0.5;
  // Rewrite into a normally indexed file on Close(); false keeps the fragmented file.
  bool finalize_indexed = true;
  // Queue capacities (frames per video track; pings; encoded packets to the muxer).
  size_t video_queue = 8;
  size_t sonar_queue = 256;
  size_t mux_queue = 64;
  QueuePolicy video_policy = QueuePolicy::kBlock;
  QueuePolicy sonar_policy = QueuePolicy::kBlock;
  // Time zero of the file. Unset: the first sample added (any track). Samples earlier than
  // time zero are dropped (DropReason::kBeforeStart), so recorders should set it at start.
  std::optional<Timestamp> start_time;
  // The clock timestamps come from; used to relate time zero to the wall clock.
  const Clock* clock = nullptr;  // nullptr = SteadyClock::Instance()
  // Wall-clock ns since the Unix epoch at time zero; unset = derived from `clock` when the
  // first sample arrives.
  std::optional<int64_t> wall_epoch_ns;
  std::string calibration;                      // e.g. stereo YAML text, stored as metadata
  std::map<std::string, std::string> metadata;  // extra global tags (key -> value)
  int encoder_threads = 0;                      // FFmpeg threads per encoder; 0 = auto
  // Nice increment (Linux, per thread) of the encoder threads and FFmpeg's workers: when the
  // encoders saturate the CPU, capture and the sonar client (normal priority) still run, so
  // frames are dropped and counted rather than pings starved. 0 = same priority as the caller.
  int encoder_nice = 5;
  void Validate() const;
};

enum class DropReason {
  kQueueFull = 0,  // QueuePolicy::kDrop and the queue was full
  kBeforeStart,    // timestamp earlier than time zero
  kNonMonotonic,   // timestamp not after the track's previous sample
  kTooLarge,       // ping larger than kGpmfMaxPingBytes
  kClosed,         // added after Close() began
  kEncodeError,    // encoder or muxer failed on this sample
  kCount
};
std::string ToString(DropReason reason);

struct TrackStats {
  std::string title;
  uint64_t added = 0;    // samples accepted into the queue
  uint64_t written = 0;  // samples handed to the muxer
  uint64_t dropped[static_cast<int>(DropReason::kCount)] = {};
  uint64_t bytes = 0;  // payload bytes written
  size_t queue_high_water = 0;
  uint64_t total_dropped() const;
};

struct WriterStats {
  std::vector<TrackStats> video;  // one per video track
  TrackStats sonar;
  uint64_t fragments = 0;        // fragments cut while recording (the trailer writes one more)
  double finalize_seconds = 0;   // time spent rewriting to the indexed file
  std::string ToString() const;  // one line per track with drop reasons
};

class MovWriter {
 public:
  // Creates the file and starts the threads. Throws InvalidArgument / IoError.
  MovWriter(std::filesystem::path path, WriterOptions options);
  ~MovWriter();  // calls Close() if needed (errors are logged, not thrown)
  MovWriter(const MovWriter&) = delete;
  MovWriter& operator=(const MovWriter&) = delete;

  // 8-bit or 16-bit, 1 (grey), 3 (BGR) or 4 (BGRA) channels, size as configured. The Mat is
  // shared, not copied: do not write into it afterwards. Returns false if dropped (counted).
  // Throws InvalidArgument for a bad track index, size or type.
  bool AddVideoFrame(int track, Timestamp t, cv::Mat frame);
  // The raw Oculus message exactly as received. Returns false if dropped (counted).
  bool AddSonar(Timestamp t, std::shared_ptr<const std::vector<uint8_t>> ping);

  WriterStats Stats() const;
  // Drains queues, flushes encoders, writes the trailer and (by default) the indexed file.
  // Rethrows the first error a worker hit. Idempotent.
  WriterStats Close();

  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::videoencoder
