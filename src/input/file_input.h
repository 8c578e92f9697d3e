#pragma once
// An input made of image files (and, for serdp_sim data sets, the sonar ping index and its
// raw file): what the EuRoC / sim folder kind and the two-folder input are built on.
#include <atomic>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/euroc.h"
#include "input/input.h"

namespace serdp::input::detail {

struct FileFrame {
  int64_t index = 0;
  int64_t t_ns = 0;
  std::filesystem::path left, right;  // right empty: mono only
};

// Reads one image in the requested mode. Throws IoError naming the file.
cv::Mat ReadImage(const std::filesystem::path& path, ImageMode mode);

// Lower-cased extension of `p` (".png").
std::string LowerExtension(const std::filesystem::path& p);

// Image file names in `dir` (sorted).
std::vector<std::string> ImageNames(const std::filesystem::path& dir);

bool AllDigits(const std::string& s);

class FileInput : public Input {
 public:
  struct Pings {
    std::filesystem::path raw;
    std::vector<euroc::PingRow> rows;  // sorted by time (stable)
  };
  // `frames` are sorted by time here (stable); with stereo options each must have a right
  // file (the caller leaves out, and counts in `unpaired`, those without). `euroc_mav0`: the
  // mav0 folder whose cam0/cam1 sensor.yaml are the calibration when files.calibration does
  // not exist (empty: none).
  FileInput(std::string kind, std::string what, std::vector<FileFrame> frames, int cameras, int64_t unpaired,
            std::optional<Pings> pings, InputFiles files, std::filesystem::path euroc_mav0,
            const InputOptions& options);

  std::string kind() const override { return kind_; }
  std::string Describe() const override { return what_; }
  std::optional<Sample> Next() override;
  void Seek(Timestamp t) override;
  int64_t frame_count() const override { return options_.frames ? static_cast<int64_t>(frames_.size()) : 0; }
  int cameras() const override { return cameras_; }
  bool has_pings() const override { return pings_.has_value(); }
  int64_t unpaired() const override { return unpaired_; }
  int64_t bad_frames() const override { return bad_frames_.load(); }
  bool Decode(Frame& frame) override;
  std::optional<StereoCalibration> Calibration() const override;

 private:
  Ping ReadPing(size_t i);
  // Reads the images of `f` into `out`; false (warned, counted) when one cannot be read.
  bool ReadImages(const FileFrame& f, Frame& out);

  std::string kind_, what_;
  std::vector<FileFrame> frames_;
  int cameras_;
  int64_t unpaired_;
  std::atomic<int64_t> bad_frames_{0};  // Decode may run on another thread
  std::optional<Pings> pings_;
  std::filesystem::path mav0_;
  InputOptions options_;
  size_t next_frame_ = 0, next_ping_ = 0;
  std::ifstream raw_;
};

}  // namespace serdp::input::detail
