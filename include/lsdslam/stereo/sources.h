#pragma once
// Stereo inputs for lsd_slam_cli: an EuRoC mav0 folder (also the simulator's data sets), two
// image folders, or a serdp/UW-APL .mov (videoencoder reader). Each yields raw pairs in time
// order and, where the input carries one, its calibration (docs/stereo.md).
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/camera.h"

namespace serdp::lsdslam::stereo {

struct StereoInputFrame {
  double timestamp = 0;  // seconds
  cv::Mat left, right;   // 8-bit grey or BGR, as recorded (distorted)
};

class StereoSource {
 public:
  virtual ~StereoSource() = default;
  virtual std::optional<StereoInputFrame> Next() = 0;
  virtual int64_t size() const { return -1; }     // pairs, -1 = unknown
  virtual int64_t unpaired() const { return 0; }  // frames without a partner (skipped, counted)
  // Calibration found with the input (EuRoC sensor.yaml / calibration.yaml, .mov metadata).
  virtual std::optional<StereoCalibration> Calibration() const { return std::nullopt; }
  virtual std::string Describe() const = 0;
};

// mav0 folder (or its parent). Pairs = cam0/data.csv entries whose image exists in both
// cam0/data and cam1/data. Calibration: calibration.yaml beside mav0 (simulator data sets)
// when present, else the two sensor.yaml files. Throws IoError when the folder is not EuRoC.
std::unique_ptr<StereoSource> OpenEurocSource(const std::filesystem::path& dir);

// Two folders of images paired by file name (sorted). Timestamps: the file stem as integer
// nanoseconds when it is all digits (EuRoC/sim naming), else index / fps.
std::unique_ptr<StereoSource> OpenFolderPairSource(const std::filesystem::path& left_dir,
                                                   const std::filesystem::path& right_dir, double fps = 30.0);

// QuickTime recording: video tracks 0 and 1 = left and right, paired by pts (5 ms). The
// calibration comes from the `serdp_calibration` metadata tag (OpenCV stereo YAML text) if set.
std::unique_ptr<StereoSource> OpenMovSource(const std::filesystem::path& path);

// Picks by INPUT: a .mov/.mp4 file -> OpenMovSource, a folder -> OpenEurocSource.
std::unique_ptr<StereoSource> OpenStereoSource(const std::filesystem::path& input);

}  // namespace serdp::lsdslam::stereo
