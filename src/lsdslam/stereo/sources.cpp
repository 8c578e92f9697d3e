#include "lsdslam/stereo/sources.h"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>
#include <variant>
#include <vector>

#include "core/error.h"
#include "lsdslam/stereo/calibration_io.h"
#include "videoencoder/reader.h"

namespace serdp::lsdslam::stereo {
namespace fs = std::filesystem;
namespace {

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

cv::Mat ReadImage(const fs::path& p) {
  cv::Mat img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  if (img.empty()) throw IoError("cannot read image " + p.string());
  if (img.depth() != CV_8U) {
    cv::Mat e;
    img.convertTo(e, CV_8U, img.depth() == CV_16U ? 1.0 / 256 : 1.0);
    img = e;
  }
  return img;
}

struct FilePair {
  double t;
  fs::path left, right;
};

class FilePairSource : public StereoSource {
 public:
  FilePairSource(std::vector<FilePair> pairs, int64_t unpaired, std::optional<StereoCalibration> calib,
                 std::string what)
      : pairs_(std::move(pairs)), unpaired_(unpaired), calib_(std::move(calib)), what_(std::move(what)) {}
  std::optional<StereoInputFrame> Next() override {
    if (next_ >= pairs_.size()) return std::nullopt;
    const FilePair& p = pairs_[next_++];
    return StereoInputFrame{p.t, ReadImage(p.left), ReadImage(p.right)};
  }
  int64_t size() const override { return static_cast<int64_t>(pairs_.size()); }
  int64_t unpaired() const override { return unpaired_; }
  std::optional<StereoCalibration> Calibration() const override { return calib_; }
  std::string Describe() const override { return what_; }

 private:
  std::vector<FilePair> pairs_;
  size_t next_ = 0;
  int64_t unpaired_;
  std::optional<StereoCalibration> calib_;
  std::string what_;
};

std::vector<std::string> ImageNames(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" || ext == ".tif" ||
        ext == ".tiff" || ext == ".bmp")
      names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

class MovSource : public StereoSource {
 public:
  explicit MovSource(const fs::path& path) : path_(path) {
    videoencoder::ReaderOptions ro;
    ro.sonar = false;
    reader_ = std::make_unique<videoencoder::MovReader>(path, ro);
    if (reader_->video_tracks().size() < 2)
      throw FormatError(path.string() + ": needs two video tracks (left, right), found " +
                        std::to_string(reader_->video_tracks().size()));
    const auto& v0 = reader_->tracks()[reader_->video_tracks()[0]];
    size_ = v0.sample_count;
    const auto& md = reader_->metadata();
    if (auto it = md.find("serdp_calibration"); it != md.end() && !it->second.empty()) {
      // core reads calibrations from files only: go through a temporary file.
      const fs::path tmp = fs::temp_directory_path() / ("serdp_mov_calib_" + std::to_string(::getpid()) + ".yaml");
      {
        std::ofstream f(tmp);
        f << it->second;
      }
      try {
        calib_ = ReadStereoCalibration(tmp);
      } catch (const Error& e) {
        spdlog::warn("{}: embedded calibration unreadable: {}", path.string(), e.what());
      }
      std::error_code ec;
      fs::remove(tmp, ec);
    }
  }
  std::optional<StereoInputFrame> Next() override {
    while (auto s = reader_->Next()) {
      auto* v = std::get_if<videoencoder::VideoSample>(&*s);
      if (!v) continue;
      if (auto pair = pairer_.Push(std::move(*v)))
        return StereoInputFrame{static_cast<double>(pair->left.pts.ns) * 1e-9, pair->left.image, pair->right.image};
    }
    return std::nullopt;
  }
  int64_t size() const override { return size_; }
  int64_t unpaired() const override { return pairer_.unmatched(); }
  std::optional<StereoCalibration> Calibration() const override { return calib_; }
  std::string Describe() const override { return "mov " + path_.string(); }

 private:
  fs::path path_;
  std::unique_ptr<videoencoder::MovReader> reader_;
  videoencoder::StereoPairer pairer_;
  int64_t size_ = -1;
  std::optional<StereoCalibration> calib_;
};

}  // namespace

std::unique_ptr<StereoSource> OpenEurocSource(const fs::path& dir) {
  fs::path mav0 = dir;
  if (!fs::exists(mav0 / "cam0") && fs::exists(dir / "mav0" / "cam0")) mav0 = dir / "mav0";
  const fs::path c0 = mav0 / "cam0" / "data", c1 = mav0 / "cam1" / "data";
  if (!fs::is_directory(c0) || !fs::is_directory(c1))
    throw IoError(dir.string() + ": not an EuRoC mav0 folder (cam0/data and cam1/data expected)");
  std::vector<std::pair<double, std::string>> entries;
  if (std::ifstream csv(mav0 / "cam0" / "data.csv"); csv) {
    std::string line;
    while (std::getline(csv, line)) {
      if (line.empty() || line[0] == '#') continue;
      const auto comma = line.find(',');
      if (comma == std::string::npos) continue;
      std::string name = line.substr(comma + 1);
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      while (!name.empty() && name.front() == ' ') name.erase(name.begin());
      try {
        entries.emplace_back(static_cast<double>(std::stoll(line.substr(0, comma))) * 1e-9, name);
      } catch (const std::exception&) {
        throw FormatError((mav0 / "cam0" / "data.csv").string() + ": bad line '" + line + "'");
      }
    }
  } else {
    for (const auto& n : ImageNames(c0)) {
      const std::string stem = fs::path(n).stem().string();
      if (!AllDigits(stem)) throw FormatError(c0.string() + ": no data.csv and file names are not ns timestamps");
      entries.emplace_back(static_cast<double>(std::stoll(stem)) * 1e-9, n);
    }
  }
  std::vector<FilePair> pairs;
  int64_t unpaired = 0;
  for (const auto& [t, n] : entries) {
    if (fs::exists(c0 / n) && fs::exists(c1 / n))
      pairs.push_back({t, c0 / n, c1 / n});
    else
      ++unpaired;
  }
  std::sort(pairs.begin(), pairs.end(), [](const FilePair& a, const FilePair& b) { return a.t < b.t; });
  if (pairs.empty()) throw IoError(mav0.string() + ": no image pairs found in cam0/data and cam1/data");
  std::optional<StereoCalibration> calib;
  const fs::path sim_calib = mav0.parent_path() / "calibration.yaml";
  if (fs::exists(sim_calib))
    calib = ReadStereoCalibration(sim_calib);
  else if (fs::exists(mav0 / "cam0" / "sensor.yaml"))
    calib = LoadStereoCalibration(mav0.string());
  return std::make_unique<FilePairSource>(std::move(pairs), unpaired, std::move(calib), "euroc " + mav0.string());
}

std::unique_ptr<StereoSource> OpenFolderPairSource(const fs::path& left_dir, const fs::path& right_dir, double fps) {
  SERDP_CHECK_ARG(fps > 0, "frame rate must be > 0");
  for (const auto& d : {left_dir, right_dir})
    if (!fs::is_directory(d)) throw IoError("not a folder: " + d.string());
  const auto ln = ImageNames(left_dir);
  const auto rn = ImageNames(right_dir);
  const std::set<std::string> rs(rn.begin(), rn.end());
  std::vector<FilePair> pairs;
  int64_t unpaired = 0;
  bool ns_names = true;
  for (const auto& n : ln) ns_names = ns_names && AllDigits(fs::path(n).stem().string());
  for (const auto& n : ln) {
    if (!rs.count(n)) {
      ++unpaired;
      continue;
    }
    const double t = ns_names ? static_cast<double>(std::stoll(fs::path(n).stem().string())) * 1e-9
                              : static_cast<double>(pairs.size()) / fps;
    pairs.push_back({t, left_dir / n, right_dir / n});
  }
  unpaired += static_cast<int64_t>(rn.size()) - static_cast<int64_t>(pairs.size());
  if (pairs.empty())
    throw IoError("no image pairs with equal names in " + left_dir.string() + " and " + right_dir.string());
  return std::make_unique<FilePairSource>(std::move(pairs), unpaired, std::nullopt,
                                          "folders " + left_dir.string() + " + " + right_dir.string());
}

std::unique_ptr<StereoSource> OpenMovSource(const fs::path& path) {
  if (!fs::exists(path)) throw IoError("input not found: " + path.string());
  return std::make_unique<MovSource>(path);
}

std::unique_ptr<StereoSource> OpenStereoSource(const fs::path& input) {
  if (!fs::exists(input)) throw IoError("input not found: " + input.string());
  if (fs::is_directory(input)) return OpenEurocSource(input);
  std::string ext = input.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".mov" || ext == ".mp4") return OpenMovSource(input);
  throw InvalidArgument(input.string() + ": INPUT must be a .mov file or an EuRoC mav0 folder (or use --left/--right)");
}

}  // namespace serdp::lsdslam::stereo
