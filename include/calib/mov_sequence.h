#pragma once
// Calibration input from a recording file, a serdp_recorder .mov, an .mcap or a ROS 1 .bag
// (read through serdp::input): the left video track
// (the first video track) and the sonar track's raw Oculus pings with their timestamps. Each
// ping is paired with the left frame nearest in time; pairs farther apart than
// SequenceOptions::max_pair_dt_ns are rejected, and a frame keeps only its nearest ping.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include "calib/sequence.h"

namespace serdp::calib {

struct PairingReport {
  int64_t left_frames = 0;
  int64_t pings = 0;             // sonar samples in the file
  int64_t unparsable = 0;        // sonar samples that are not Oculus ping results
  int64_t too_far = 0;           // pings whose nearest left frame is > max_pair_dt_ns away
  int64_t superseded = 0;        // pings nearer-paired by another ping of the same frame
  int64_t pairs = 0;             // frames with a ping
  int64_t worst_pair_dt_ns = 0;  // over the kept pairs
};

class MovSequence : public CalibSequence {
 public:
  // Scans the file once (no video decoding) and pairs pings with left frames.
  // Throws IoError / FormatError from the reader, FormatError when there is no video or no
  // sonar track.
  MovSequence(const std::filesystem::path& path, const SequenceOptions& options = {});
  ~MovSequence() override;

  int num_frames() const override;
  std::vector<int> PairedFrames() const override;
  // Decodes the file once more, in order.
  void ForEachPairedFrame(const std::function<void(int frame, const cv::Mat& grey)>& fn) const override;
  cv::Mat LeftImage(int frame) const override;
  SonarImage PingForFrame(int frame) const override;
  std::optional<TargetSpec> Target() const override { return std::nullopt; }
  const PairingReport& pairing() const { return report_; }
  // Left frame timestamp (ns, file time).
  int64_t frame_time(int frame) const;

 private:
  struct Pair {
    int64_t ping_pts = 0;
    int64_t dt = 0;  // |ping - frame|
    std::shared_ptr<const std::vector<uint8_t>> bytes;
  };
  input::InputOptions LeftImages(input::ImageMode mode) const;  // with the topics asked for
  std::filesystem::path path_;
  SequenceOptions options_;
  std::vector<int64_t> left_pts_;
  std::map<int, Pair> pairs_;
  PairingReport report_;
};

}  // namespace serdp::calib
