#pragma once
// Calibration observations from a recorded sequence in the simulator's data set layout
// (docs/sim.md: mav0/cam0 images, sonar pings, target.yaml), read through serdp::input.
// Each camera frame is paired with the ping nearest in time; the reflector is found in the
// ping automatically (strongest compact return near the board's distance) unless a manual
// override gives its range and bearing for that frame.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/camera_sonar.h"
#include "calib/projection.h"
#include "calib/sequence.h"
#include "core/camera.h"

namespace serdp::oculus {
class PingView;
}

namespace serdp::calib {

// Polar image of an Oculus ping (rows = range bins, cols = beams, CV_32F samples).
SonarImage SonarImageFromPing(const oculus::PingView& ping);

// target.yaml (core::ReadTargetDescription) as a validated board + reflector.
TargetSpec ReadTargetYaml(const std::filesystem::path& path);

// Manual reflector positions: CSV lines "frame,range_m,bearing_deg" ('#' comments).
struct ManualDetection {
  double range = 0, bearing = 0;  // metres, radians
};
std::map<int, ManualDetection> ReadManualDetections(const std::filesystem::path& path);

// Each camera frame is paired with the ping nearest in time (the simulator renders the ping
// at the frame's timestamp).
class SimDataset : public CalibSequence {
 public:
  // Reads the frame times and each frame's nearest ping once (images are read on demand).
  // Throws IoError when the layout is incomplete, FormatError on malformed CSV.
  explicit SimDataset(const std::filesystem::path& dir);
  const std::filesystem::path& dir() const { return dir_; }
  int num_frames() const override { return static_cast<int>(frames_.size()); }
  int64_t frame_time(int i) const { return frames_.at(static_cast<size_t>(i)).t; }
  std::vector<int> PairedFrames() const override;
  void ForEachPairedFrame(const std::function<void(int frame, const cv::Mat& grey)>& fn) const override;
  cv::Mat LeftImage(int frame) const override;
  // The ping nearest in time to frame i.
  SonarImage PingForFrame(int i) const override;
  std::optional<TargetSpec> Target() const override;
  bool has_target() const;

 private:
  struct Frame {
    int64_t t = 0;
    std::shared_ptr<const std::vector<uint8_t>> ping;  // the nearest ping's bytes
  };
  std::filesystem::path dir_;
  std::vector<Frame> frames_;  // by frame number (cam0/data.csv row)
};

struct DatasetObservationOptions {
  DetectOptions detect;
  ReflectorSearchOptions reflector;  // expected range is set per frame from the board
  int frame_step = 1;                // use every n-th frame
  void Validate() const;
};

// Board pose (solvePnP with the left intrinsics) and reflector for every paired frame in
// which the board is found. Frames listed in `manual` take their range/bearing from it.
std::vector<TargetObservation> ObservationsFromDataset(const CalibSequence& data, const CameraIntrinsics& left,
                                                       const TargetSpec& target,
                                                       const std::map<int, ManualDetection>& manual,
                                                       const DatasetObservationOptions& options);

// Second pass once an extrinsic is known: looks for each automatically detected reflector
// again within +-range_window / +-bearing_window of where the extrinsic predicts it, which
// separates it from the board's own return. Observations listed in `manual` are kept.
void RedetectReflectors(const CalibSequence& data, const SonarExtrinsic& extrinsic,
                        const std::map<int, ManualDetection>& manual, double range_window_m, double bearing_window_rad,
                        std::vector<TargetObservation>* obs, SubCellMethod subcell = SubCellMethod::kCentroid);

// Target pose in the camera from detected corners (solvePnP, iterative), with the RMS
// reprojection error of the corners.
TargetObservation PoseFromCorners(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board,
                                  const CameraIntrinsics& cam);

}  // namespace serdp::calib
