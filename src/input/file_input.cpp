#include "input/file_input.h"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>

#include "core/calibration_io.h"
#include "core/error.h"

namespace serdp::input::detail {
namespace fs = std::filesystem;

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::string LowerExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::vector<std::string> ImageNames(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = LowerExtension(e.path());
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" || ext == ".tif" ||
        ext == ".tiff" || ext == ".bmp")
      names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

cv::Mat ReadImage(const fs::path& p, ImageMode mode) {
  const int flags = mode == ImageMode::kGrey  ? cv::IMREAD_GRAYSCALE
                    : mode == ImageMode::kBgr ? cv::IMREAD_COLOR
                                              : cv::IMREAD_UNCHANGED;
  cv::Mat img = cv::imread(p.string(), flags);
  if (img.empty()) throw IoError("cannot read image " + p.string());
  if (img.depth() != CV_8U) {
    cv::Mat e;
    img.convertTo(e, CV_8U, img.depth() == CV_16U ? 1.0 / 256 : 1.0);
    img = e;
  }
  return img;
}

FileInput::FileInput(std::string kind, std::string what, std::vector<FileFrame> frames, int cameras, int64_t unpaired,
                     std::optional<Pings> pings, InputFiles files, fs::path euroc_mav0, const InputOptions& options)
    : kind_(std::move(kind)),
      what_(std::move(what)),
      frames_(std::move(frames)),
      cameras_(cameras),
      unpaired_(unpaired),
      pings_(std::move(pings)),
      mav0_(std::move(euroc_mav0)),
      options_(options) {
  files_ = std::move(files);
  if (!options_.frames) frames_.clear();
  std::stable_sort(frames_.begin(), frames_.end(),
                   [](const FileFrame& a, const FileFrame& b) { return a.t_ns < b.t_ns; });
  if (pings_) {
    std::stable_sort(pings_->rows.begin(), pings_->rows.end(),
                     [](const euroc::PingRow& a, const euroc::PingRow& b) { return a.t_ns < b.t_ns; });
    if (options_.pings) {
      raw_.open(pings_->raw, std::ios::binary);
      if (!raw_) throw IoError("cannot open " + pings_->raw.string());
    }
  }
}

std::optional<StereoCalibration> FileInput::Calibration() const {
  if (!files_.calibration.empty() && fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
  if (!mav0_.empty() && fs::exists(mav0_ / "cam0" / "sensor.yaml")) return LoadStereoCalibration(mav0_.string());
  return std::nullopt;
}

namespace {
struct Encoded : EncodedFrame {
  explicit Encoded(FileFrame f) : frame(std::move(f)) {}
  FileFrame frame;
};
}  // namespace

bool FileInput::ReadImages(const FileFrame& f, Frame& out) {
  try {
    out.left = ReadImage(f.left, options_.image);
    if (options_.stereo) out.right = ReadImage(f.right, options_.image);
  } catch (const IoError& e) {
    ++bad_frames_;  // one unreadable image costs its frame, not the job
    spdlog::warn("{}: frame {} skipped: {}", what_, f.index, e.what());
    return false;
  }
  return true;
}

bool FileInput::Decode(Frame& frame) {
  if (!frame.encoded) return true;
  const auto* e = dynamic_cast<const Encoded*>(frame.encoded.get());
  SERDP_CHECK_ARG(e != nullptr, what_, ": Decode of a frame another input read");
  if (!ReadImages(e->frame, frame)) return false;
  frame.encoded.reset();
  return true;
}

Ping FileInput::ReadPing(size_t i) {
  const euroc::PingRow& r = pings_->rows[i];
  oculus::Bytes b(static_cast<size_t>(r.size));
  raw_.clear();
  raw_.seekg(static_cast<std::streamoff>(r.offset));
  if (!raw_.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size())))
    throw FormatError(pings_->raw.string() + ": cannot read " + std::to_string(r.size) + " bytes at offset " +
                      std::to_string(r.offset));
  Ping p;
  p.index = r.id;
  p.t = Timestamp(r.t_ns);
  p.bytes = oculus::MakeShared(std::move(b));
  return p;
}

std::optional<Sample> FileInput::Next() {
  const bool have_frame = next_frame_ < frames_.size();
  const bool have_ping = options_.pings && pings_ && next_ping_ < pings_->rows.size();
  if (!have_frame && !have_ping) return std::nullopt;
  // Ties: the frame first (as the .mov reader orders video before sonar).
  if (have_frame && (!have_ping || frames_[next_frame_].t_ns <= pings_->rows[next_ping_].t_ns)) {
    const FileFrame& f = frames_[next_frame_++];
    Frame out;
    if (options_.decode && options_.defer_decode) {
      out.encoded = std::make_shared<const Encoded>(f);  // read when taken (Decode)
    } else if (options_.decode && !ReadImages(f, out)) {
      return Next();
    }
    out.index = f.index;
    out.t = Timestamp(f.t_ns);
    out.stereo = options_.stereo;
    if (options_.stereo) {
      out.right_index = f.index;
      out.t_right = out.t;
    }
    return out;
  }
  return ReadPing(next_ping_++);
}

void FileInput::Seek(Timestamp t) {
  next_frame_ = static_cast<size_t>(
      std::lower_bound(frames_.begin(), frames_.end(), t.ns, [](const FileFrame& f, int64_t v) { return f.t_ns < v; }) -
      frames_.begin());
  if (pings_)
    next_ping_ = static_cast<size_t>(std::lower_bound(pings_->rows.begin(), pings_->rows.end(), t.ns,
                                                      [](const euroc::PingRow& p, int64_t v) { return p.t_ns < v; }) -
                                     pings_->rows.begin());
}

}  // namespace serdp::input::detail
