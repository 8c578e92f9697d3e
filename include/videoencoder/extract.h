#pragma once
// What serdp_player does with a recording: --info JSON, --extract frame folders + pings.raw +
// index.csv, --euroc data sets, sonar fan images. Kept in the library so the tool stays thin.
#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>

#include "oculus/ping.h"
#include "videoencoder/reader.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::videoencoder {

// JSON description of the file: tracks (kind, codec, codec tag, size, measured frame rate,
// sample count, first/last pts in s), sonar ping count (and how many parse as Oculus pings),
// recovery state and global metadata. Reads every sonar payload, never video payloads.
std::string InfoJson(const std::filesystem::path& file);

enum class ImageFormat { kPng, kTiff16 };

struct ExtractOptions {
  std::filesystem::path out_dir;    // --extract DIR (empty = no frame folders)
  std::filesystem::path euroc_dir;  // --euroc DIR (empty = none)
  double from_s = 0;                // first pts (s) to extract
  std::optional<double> to_s;       // last pts (s), inclusive; unset = to the end
  int every = 1;                    // every Nth video frame per track (by sample index)
  ImageFormat format = ImageFormat::kPng;
  bool sonar_png = false;     // also DIR/sonar/NNNNNN.png fan images
  bool sonar_overlay = true;  // range rings (m) and bearing labels (deg) on those fans
  int png_compression = 1;    // zlib level for PNGs (OpenCV); 1 = fast
  int writer_threads = 0;     // image-writing threads; 0 = hardware concurrency
  bool play = false;          // pace samples in real time (pts) while extracting/showing
  // Stop requested (serdp_player on SIGINT/SIGTERM): the loop ends at the next sample and every
  // output (images queued, index.csv, pings.raw, data.csv) is finished up to there.
  std::stop_token stop;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ExtractResult {
  int64_t frames = 0;             // video frames written (all tracks)
  int64_t pings = 0;              // pings written to pings.raw
  int64_t samples = 0;            // samples visited in range
  int64_t frames_unreadable = 0;  // video frames that did not decode: skipped, not in index.csv
  bool interrupted = false;       // options.stop ended it early
  std::string ToString() const;
};

// Called for each sample in range (for --play windows); may be empty.
using SampleCallback = std::function<void(const Sample&, const MovReader&)>;
// Progress: (done, total) samples.
using ProgressCallback = std::function<void(int64_t, int64_t)>;

// Throws IoError when an output cannot be created or written.
ExtractResult Extract(MovReader& reader, const ExtractOptions& options, const SampleCallback& on_sample = {},
                      const ProgressCallback& progress = {});

// Fan image of a ping (range 0 at the bottom centre, zero bearing up, inferno colour map),
// height = n_ranges pixels. CV_8UC3. `overlay`: range rings in metres and bearing labels
// (oculus::DrawFanOverlay).
cv::Mat RenderSonarFan(const oculus::PingView& ping, bool overlay = false);

}  // namespace serdp::videoencoder
