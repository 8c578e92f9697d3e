#pragma once
// MovReader: reads our recordings (also while/after a crash, up to the last complete
// fragment), files of the original UW-APL recorder (sonar at stream 0, video at 1 and 2,
// GPMF/OCUS payloads) and plain ProRes .mov files from the ffmpeg CLI. Samples come out in
// time order across tracks; video decoded to cv::Mat (8- or 16-bit BGR), sonar as the raw
// Oculus message bytes.
#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/time.h"
#include "oculus/ping.h"

namespace serdp::videoencoder {

enum class TrackKind { kVideo, kSonar, kTimecode, kOther };
std::string ToString(TrackKind kind);

struct TrackInfo {
  int stream_index = -1;  // libavformat stream index (= mov track order)
  TrackKind kind = TrackKind::kOther;
  std::string role;       // "left", "right", "cam0", "cam1".. for video; "sonar"; "timecode"
  std::string codec;      // FFmpeg codec name, e.g. "prores", "bin_data"
  std::string codec_tag;  // FourCC, e.g. "apcn", "gpmd", "tmcd"
  int width = 0, height = 0;
  double frame_rate = 0;  // measured: (samples-1)/(last-first); 0 when unknown
  int64_t sample_count = 0;
  double first_pts_s = 0, last_pts_s = 0;
};

struct RecoveryInfo {
  bool fragmented = false;    // moof boxes present (our crash-safe layout)
  bool truncated = false;     // the file ends inside a box (crash, kill, full disk)
  uint64_t file_bytes = 0;    // size on disk
  uint64_t usable_bytes = 0;  // bytes read: up to the end of the last complete fragment
  int fragments = 0;          // complete fragments used
  std::string ToString() const;
};

// A video sample's encoded packet (ReaderOptions::defer_decode); valid while its reader lives.
struct EncodedVideo;

struct ReaderOptions {
  bool decode_video = true;  // false: video samples carry no image (fast scans)
  int depth = 8;             // 8 -> CV_8UC3, 16 -> CV_16UC3 (BGR)
  bool sonar = true;         // include sonar samples
  bool video = true;         // include video samples (false: sonar-only scans never read video)
  int decoder_threads = 0;   // 0 = auto
  // With decode_video: tracks of an intra-only codec (ProRes, what our recorder writes: every
  // frame decodes alone) hand out their packets (VideoSample::packet) for MovReader::Decode,
  // so a consumer decodes only the frames it uses. Other codecs decode in order as before.
  bool defer_decode = false;
  void Validate() const;
};

struct VideoSample {
  int track = 0;      // index into MovReader::video_tracks()
  int64_t index = 0;  // sample number within the track
  Timestamp pts;      // file time (ns since the recording's time zero)
  cv::Mat image;      // empty if decode_video is false, or until MovReader::Decode(*packet)
  // Set when the track defers decoding (ReaderOptions::defer_decode).
  std::shared_ptr<const EncodedVideo> packet;
};

struct SonarSample {
  int64_t index = 0;
  Timestamp pts;
  uint64_t wall_us = 0;                               // GPMF STMP (µs since the Unix epoch)
  std::shared_ptr<const std::vector<uint8_t>> bytes;  // the raw Oculus message
  // The bytes parsed as an Oculus simple ping result; nullopt (error set) if they are not one.
  std::optional<oculus::PingView> View(std::string* error = nullptr) const {
    return oculus::PingView::TryParse(bytes, error);
  }
};

using Sample = std::variant<VideoSample, SonarSample>;

class MovReader {
 public:
  // Throws IoError (cannot open), FormatError (not a MOV/MP4 file, no index, corrupt).
  explicit MovReader(const std::filesystem::path& path, ReaderOptions options = {});
  ~MovReader();
  MovReader(const MovReader&) = delete;
  MovReader& operator=(const MovReader&) = delete;

  const std::vector<TrackInfo>& tracks() const;
  // The video tracks in order (left, right / cam0), as indices into tracks().
  const std::vector<int>& video_tracks() const;
  int sonar_track() const;  // index into tracks(), -1 if none
  const RecoveryInfo& recovery() const;
  const std::map<std::string, std::string>& metadata() const;  // global tags

  // Next sample in time order (ties: video tracks in order, then sonar); nullopt at the end.
  std::optional<Sample> Next();
  // Positions every track at its first sample with pts >= t.
  void Seek(Timestamp t);
  // A deferred sample's image (as ReaderOptions::depth); empty when it does not decode (warned,
  // counted in corrupt_frames). Safe to call from another thread than Next().
  cv::Mat Decode(const EncodedVideo& packet);
  // Sonar payloads that could not be parsed (skipped with a warning).
  int64_t corrupt_samples() const;
  // Video samples that did not decode (so far): returned with an empty image, counted, warned
  // about; one bad frame never ends the stream.
  int64_t corrupt_frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::videoencoder
