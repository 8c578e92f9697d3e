#pragma once
// A calibration recording: left camera frames, each paired with one sonar ping. Two sources:
// a serdp_sim data set directory (SimDataset, sim_dataset.h) and a recording file: a
// serdp_recorder .mov, an .mcap or a ROS 1 .bag (MovSequence, mov_sequence.h), all read
// through serdp::input. The calibration pipeline
// sees only this interface.
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/projection.h"
#include "input/input.h"

namespace serdp::calib {

// target.yaml: inner_corners_cols, inner_corners_rows, square_size, reflector_board [x y z].
struct TargetSpec {
  ChessboardSpec board;
  Eigen::Vector3d reflector_in_target = Eigen::Vector3d::Zero();
};

class CalibSequence {
 public:
  virtual ~CalibSequence() = default;
  // Left camera frames in the input (paired or not); frame numbers are 0-based indices.
  virtual int num_frames() const = 0;
  // Frames that have a sonar ping paired with them, ascending.
  virtual std::vector<int> PairedFrames() const = 0;
  // Visits the paired frames in order with their left image (8-bit grey), in one pass.
  virtual void ForEachPairedFrame(const std::function<void(int frame, const cv::Mat& grey)>& fn) const = 0;
  // Left image of one frame (8-bit BGR). Throws InvalidArgument when out of range.
  virtual cv::Mat LeftImage(int frame) const = 0;
  // The ping paired with a frame. Throws InvalidArgument when the frame has none.
  virtual SonarImage PingForFrame(int frame) const = 0;
  // The target description stored with the input (target.yaml), if any.
  virtual std::optional<TargetSpec> Target() const = 0;
};

struct SequenceOptions {
  // .mov: a ping is paired with the nearest left frame when their timestamps differ by at
  // most this (ns); 20 ms is less than a frame period at 30 fps, so a ping never pairs with
  // a frame it did not overlap. Each frame keeps the nearest of the pings paired with it.
  int64_t max_pair_dt_ns = 20'000'000;
  input::RosTopics topics;  // .mcap / .bag: the topics read (empty = docs/ros.md defaults)
  void Validate() const;
};

// SimDataset for a directory, MovSequence for a recording file (.mov/.mp4, .mcap, .bag).
// Throws IoError (missing), InvalidArgument (neither), FormatError (malformed).
std::unique_ptr<CalibSequence> OpenCalibSequence(const std::filesystem::path& input,
                                                 const SequenceOptions& options = {});

}  // namespace serdp::calib
