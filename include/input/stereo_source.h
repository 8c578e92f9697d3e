#pragma once
// Stereo pairs for the stereo SLAM (lsd_slam_cli, fusion): any Input (input.h) read as a
// stream of left/right pairs in time order, with the calibration the input carries
// (docs/stereo.md). Pings are not read.
#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/camera.h"
#include "input/input.h"

namespace serdp::input {

struct StereoInputFrame {
  double timestamp = 0;  // seconds
  cv::Mat left, right;   // 8-bit grey or BGR, as recorded (distorted)
};

// A pair as read, paired but not yet decoded (for the inputs that defer decoding: image
// folders; other kinds hand it decoded). Cheap to read, copy and drop.
struct StereoRecord {
  double timestamp = 0;  // seconds
  Frame frame;
};

class StereoSource {
 public:
  // `input` must have been opened with frames and stereo on (pings are skipped); with
  // defer_decode (StereoOptions) pairs are decoded only by Decode.
  explicit StereoSource(std::unique_ptr<Input> input);
  // The next pair decoded; unreadable pairs are skipped and counted (bad_frames).
  std::optional<StereoInputFrame> Next();
  // Two steps, for a consumer that decodes only the pairs it takes (lsd_slam_cli --realtime):
  // the next pair's record, then its images. Decode returns nullopt for an unreadable pair
  // (warned, counted in bad_frames); a record never decoded counts nowhere. Decode may run on
  // another thread than NextRecord, one call per record.
  std::optional<StereoRecord> NextRecord();
  std::optional<StereoInputFrame> Decode(const StereoRecord& record);
  int64_t decoded() const { return decoded_.load(); }          // pairs Decode (or Next) delivered
  int64_t size() const { return input_->frame_count(); }       // pairs, -1 = unknown
  int64_t unpaired() const { return input_->unpaired(); }      // frames without a partner (skipped, counted)
  int64_t bad_frames() const { return input_->bad_frames(); }  // unreadable frames (skipped, counted)
  // Calibration found with the input (calibration.yaml / EuRoC sensor.yaml, .mov metadata).
  std::optional<StereoCalibration> Calibration() const { return input_->Calibration(); }
  std::string Describe() const { return input_->Describe(); }
  const Input& input() const { return *input_; }

 private:
  std::unique_ptr<Input> input_;
  std::atomic<int64_t> decoded_{0};
};

// What StereoSource reads: frames as stereo pairs, as recorded, no pings, decoding deferred.
InputOptions StereoOptions();

// mav0 folder (or its parent). Pairs = cam0/data.csv entries whose image exists in both
// cam0/data and cam1/data. Calibration: calibration.yaml beside mav0 (simulator data sets)
// when present, else the two sensor.yaml files. Throws IoError when the folder is not EuRoC.
std::unique_ptr<StereoSource> OpenEurocSource(const std::filesystem::path& dir);

// Two folders of images paired by file name (sorted); see OpenFolderPair.
std::unique_ptr<StereoSource> OpenFolderPairSource(const std::filesystem::path& left_dir,
                                                   const std::filesystem::path& right_dir, double fps = 30.0);

// QuickTime recording: video tracks 0 and 1 = left and right, paired by the pairing rule
// (input.h). Calibration: X.calibration.yaml beside the file, else the `serdp_calibration`
// metadata tag (OpenCV stereo YAML text).
std::unique_ptr<StereoSource> OpenMovSource(const std::filesystem::path& path);

// Any input Open() knows (a .mov/.mp4 file, an .mcap, an EuRoC / sim folder); `topics`
// choose the image topics of a ROS recording.
std::unique_ptr<StereoSource> OpenStereoSource(const std::filesystem::path& input, const RosTopics& topics = {});

}  // namespace serdp::input
