// Input kind "mov": serdp / UW-APL QuickTime recordings through videoencoder::MovReader.
// Video tracks 0 and 1 are left and right, paired by the one pairing rule (input.h); the
// sonar track's samples are the pings.
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <deque>

#include "blackmagic/stereo_pairer.h"
#include "core/calibration_io.h"
#include "core/error.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "videoencoder/reader.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

fs::path Beside(const fs::path& mov, const std::string& suffix) {
  return mov.parent_path() / (mov.stem().string() + suffix);
}

class MovInput : public Input {
 public:
  MovInput(const fs::path& path, const InputOptions& options) : path_(path), options_(options) {
    videoencoder::ReaderOptions ro;
    ro.video = options.frames;
    ro.decode_video = ro_decode_ = options.frames && options.decode;
    ro.sonar = options.pings;
    reader_ = std::make_unique<videoencoder::MovReader>(path, ro);
    const size_t videos = reader_->video_tracks().size();
    cameras_ = static_cast<int>(std::min<size_t>(videos, 2));
    if (options.frames && options.stereo && videos < 2)
      throw FormatError(path.string() + ": needs two video tracks (left, right), found " + std::to_string(videos));
    if (videos > 0) frame_count_ = reader_->tracks()[reader_->video_tracks()[0]].sample_count;
    files_.root = path;
    files_.calibration = Beside(path, ".calibration.yaml");
    files_.extrinsic = Beside(path, ".sonar_extrinsic.yaml");
    files_.groundtruth = Beside(path, ".groundtruth.tum");
    const auto& md = reader_->metadata();
    if (auto it = md.find("serdp_calibration"); it != md.end() && !it->second.empty()) {
      try {
        embedded_ = ParseStereoCalibration(it->second, path.string() + " (serdp_calibration tag)");
      } catch (const Error& e) {
        spdlog::warn("{}: embedded calibration unreadable: {}", path.string(), e.what());
      }
    }
  }

  std::string kind() const override { return "mov"; }
  std::string Describe() const override { return "mov " + path_.string(); }
  int64_t frame_count() const override { return options_.frames ? frame_count_ : 0; }
  int cameras() const override { return cameras_; }
  bool has_pings() const override { return reader_->sonar_track() >= 0; }
  int64_t unpaired() const override { return pairer_.stats().dropped(); }
  int64_t corrupt_pings() const override { return reader_->corrupt_samples(); }
  int64_t bad_frames() const override { return bad_frames_; }
  std::optional<StereoCalibration> Calibration() const override {
    if (fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
    return embedded_;
  }

  std::optional<Sample> Next() override {
    while (out_.empty()) {
      auto s = reader_->Next();
      if (!s) {
        if (ended_) return std::nullopt;
        ended_ = true;
        pairer_.Flush();
        ReleasePings(std::nullopt);
        continue;
      }
      if (auto* v = std::get_if<videoencoder::VideoSample>(&*s)) {
        if (v->track > 1 || (!options_.stereo && v->track != 0)) continue;
        if (ro_decode_ && v->image.empty()) {  // did not decode: skipped (the reader warned), counted
          ++bad_frames_;
          continue;
        }
        if (!options_.stereo) {
          out_.push_back(MonoFrame(std::move(*v)));
          continue;
        }
        blackmagic::VideoFrame f;
        f.t = v->pts;
        f.camera = v->track;
        f.sequence = v->index;
        f.image = std::move(v->image);
        for (auto& pair : pairer_.Add(std::move(f))) {
          // Pings held while a frame waited for its partner come out in time order.
          ReleasePings(pair.frames[0].t);
          out_.push_back(StereoFrame(std::move(pair)));
        }
        if (pairer_.pending(0) == 0 && pairer_.pending(1) == 0) ReleasePings(std::nullopt);
      } else {
        auto& sonar = std::get<videoencoder::SonarSample>(*s);
        Ping p{sonar.index, sonar.pts, std::move(sonar.bytes)};
        if (options_.stereo && options_.frames && (pairer_.pending(0) > 0 || pairer_.pending(1) > 0))
          held_.push_back(std::move(p));
        else
          out_.push_back(std::move(p));
      }
    }
    Sample s = std::move(out_.front());
    out_.pop_front();
    return s;
  }

  void Seek(Timestamp t) override {
    reader_->Seek(t);
    out_.clear();
    held_.clear();
    pairer_ = blackmagic::StereoPairer();
    ended_ = false;
  }

 private:
  Sample MonoFrame(videoencoder::VideoSample v) {
    Frame f;
    f.index = v.index;
    f.t = v.pts;
    f.left = Convert(std::move(v.image));
    return f;
  }
  Sample StereoFrame(blackmagic::CaptureSample pair) {
    Frame f;
    f.stereo = true;
    f.index = pair.frames[0].sequence;
    f.t = pair.frames[0].t;
    f.right_index = pair.frames[1].sequence;
    f.t_right = pair.frames[1].t;
    f.left = Convert(std::move(pair.frames[0].image));
    f.right = Convert(std::move(pair.frames[1].image));
    return f;
  }
  // The reader decodes to 8-bit BGR.
  cv::Mat Convert(cv::Mat bgr) const {
    if (bgr.empty() || options_.image != ImageMode::kGrey) return bgr;
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }
  // Moves held pings older than `before` (all when unset) to the output.
  void ReleasePings(std::optional<Timestamp> before) {
    while (!held_.empty() && (!before || held_.front().t < *before)) {
      out_.push_back(std::move(held_.front()));
      held_.pop_front();
    }
  }

  fs::path path_;
  InputOptions options_;
  std::unique_ptr<videoencoder::MovReader> reader_;
  bool ro_decode_ = false;
  int64_t bad_frames_ = 0;
  int cameras_ = 0;
  int64_t frame_count_ = -1;
  std::optional<StereoCalibration> embedded_;
  blackmagic::StereoPairer pairer_;
  std::deque<Sample> out_;
  std::deque<Ping> held_;
  bool ended_ = false;
};

}  // namespace

bool AcceptsMov(const fs::path& input) {
  const std::string ext = detail::LowerExtension(input);
  return fs::is_regular_file(input) && (ext == ".mov" || ext == ".mp4");
}

std::unique_ptr<Input> OpenMov(const fs::path& input, const InputOptions& options) {
  return std::make_unique<MovInput>(input, options);
}

}  // namespace serdp::input::kinds
