#pragma once
// Writes a simulated data set (EuRoC layout + sonar + ground truth) and measures rendering
// speed. The layout and file formats are documented in docs/sim.md.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/time.h"
#include "sim/sensor_head.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::sim {

struct DatasetOptions {
  SensorHeadOptions head;
  int frames = 100;                // stereo frames to write
  bool write_depth = true;         // mav0/depth0 and mav0/disp0 ground-truth maps
  bool write_ply = true;           // scene.ply
  double ply_spacing = 0.005;      // [m]
  int png_compression = 1;         // 0..9 (speed vs size)
  Timestamp start{1'000'000'000};  // timestamp of frame 0 [ns]
  bool quiet = false;              // no progress bar
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct DatasetSummary {
  int64_t frames = 0;
  int64_t pings = 0;
  uint64_t ping_bytes = 0;
  double seconds = 0;  // wall time
};

// Creates dir (and parents) and writes everything. IoError when files cannot be written.
DatasetSummary WriteDataset(const DatasetOptions& options, const std::filesystem::path& dir);

// Calibration-target sequence (chessboard with an acoustic reflector at its origin corner)
// moved through `frames` distinct poses in front of a fixed head; see docs/sim.md.
struct CalibTargetOptions {
  SensorHeadOptions head;  // scene and trajectory are replaced
  int frames = 30;
  ChessboardSpec board;
  double min_distance = 0.6, max_distance = 1.3;  // board distance from the sonar [m]
  // Sonar gain for the sequence: low enough that the reflector's return does not clip at 255
  // (as one sets the gain when calibrating), so its peak can be located to a fraction of a cell.
  double sonar_gain_percent = 9;
  // Acoustic albedo of the board (the scene default is 0.5): a quiet board (plastic) makes the
  // reflector stand out of the board's own return.
  double board_acoustic = 0.3;
  Timestamp start{1'000'000'000};
  bool quiet = false;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};
DatasetSummary WriteCalibTargetDataset(const CalibTargetOptions& options, const std::filesystem::path& dir);

// Removes from `dir` what an earlier WriteDataset / WriteCalibTargetDataset wrote there (the
// mav0 and sonar folders, the calibration, scene, ground-truth and options files), nothing else:
// writing over an earlier data set (serdp_sim --force) then leaves none of its frames mixed in.
// Throws CantCreateError when something cannot be removed.
void RemoveDataset(const std::filesystem::path& dir);

struct BenchResult {
  std::string what;
  int width = 0, height = 0;
  double rate_parallel = 0;    // frames (or pings) per second with TBB on all cores
  double rate_sequential = 0;  // the same on one thread (the peer)
  // Process CPU seconds per item (all threads), parallel run: on a shared machine the wall
  // rates above depend on the load, this does not; cores / cpu_per_item is the idle-machine
  // rate with perfect scaling.
  double cpu_per_item = 0;
};
// Renders stereo frames at 640x480 and 1280x720 and pings, in parallel and sequentially.
std::vector<BenchResult> RunBenchmark(const SensorHeadOptions& base, double seconds_per_case = 2.0);

}  // namespace serdp::sim
