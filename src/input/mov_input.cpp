// Input kind "mov": serdp / UW-APL QuickTime recordings through videoencoder::MovReader.
// Video tracks 0 and 1 are left and right, paired by the one pairing rule (input.h); the
// sonar track's samples are the pings.
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <climits>
#include <map>

#include "core/calibration_io.h"
#include "core/error.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "input/track_pairer.h"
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
    ro.defer_decode = ro_decode_ && options.defer_decode;  // ProRes: decoded only when taken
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
    if (auto it = md.find("serdp_wall_epoch_ns"); it != md.end()) {
      try {
        wall_epoch_ns_ = std::stoll(it->second);
      } catch (const std::exception&) {
        spdlog::warn("{}: serdp_wall_epoch_ns tag '{}' is not a number", path.string(), it->second);
      }
    }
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
  int64_t unpaired() const override { return pairs_.unpaired(); }
  int64_t corrupt_pings() const override { return reader_->corrupt_samples(); }
  int64_t bad_frames() const override { return bad_frames_.load(); }
  std::optional<int64_t> WallEpochNs() const override { return wall_epoch_ns_; }
  std::optional<StereoCalibration> Calibration() const override {
    if (fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
    return embedded_;
  }

  std::optional<Sample> Next() override {
    while (pairs_.empty()) {
      auto s = reader_->Next();
      if (!s) {
        if (ended_) return std::nullopt;
        ended_ = true;
        pairs_.Finish();
        continue;
      }
      if (auto* v = std::get_if<videoencoder::VideoSample>(&*s)) {
        if (v->packet) {  // deferred: the pair's packets are attached when it comes out
          packets_[{v->track, v->index}] = std::move(v->packet);
        } else if (ro_decode_ && v->image.empty()) {  // did not decode: skipped (the reader warned), counted
          ++bad_frames_;
          continue;
        }
        pairs_.AddFrame(v->track, v->index, v->pts, Convert(std::move(v->image)));
      } else {
        auto& sonar = std::get<videoencoder::SonarSample>(*s);
        pairs_.AddPing(Ping{sonar.index, sonar.pts, std::move(sonar.bytes)});
      }
    }
    Sample s = pairs_.Pop();
    if (auto* f = std::get_if<Frame>(&s); f && !packets_.empty()) Attach(*f);
    return s;
  }

  bool Decode(Frame& frame) override {
    if (!frame.encoded) return true;
    const auto* e = dynamic_cast<const Encoded*>(frame.encoded.get());
    SERDP_CHECK_ARG(e != nullptr, path_.string(), ": Decode of a frame another input read");
    cv::Mat* out[2] = {&frame.left, &frame.right};
    for (int side = 0; side < 2; ++side) {
      if (!e->packet[side]) continue;
      *out[side] = Convert(reader_->Decode(*e->packet[side]));
      if (out[side]->empty()) {  // the reader warned
        ++bad_frames_;
        return false;
      }
    }
    frame.encoded.reset();
    return true;
  }

  void Seek(Timestamp t) override {
    reader_->Seek(t);
    pairs_.Reset();
    packets_.clear();
    ended_ = false;
  }

 private:
  struct Encoded : EncodedFrame {
    std::shared_ptr<const videoencoder::EncodedVideo> packet[2];  // left, right
  };
  // Moves the packets of f's frames (and of older, unpaired ones: dropped) into f.encoded.
  void Attach(Frame& f) {
    auto e = std::make_shared<Encoded>();
    const int64_t index[2] = {f.index, f.stereo ? f.right_index : -1};
    for (int side = 0; side < 2; ++side) {
      if (index[side] < 0) continue;
      auto it = packets_.find({side, index[side]});
      if (it != packets_.end()) e->packet[side] = it->second;
      packets_.erase(packets_.lower_bound({side, INT64_MIN}), packets_.upper_bound({side, index[side]}));
    }
    if (e->packet[0] || e->packet[1]) f.encoded = std::move(e);
  }

  // The reader decodes to 8-bit BGR.
  cv::Mat Convert(cv::Mat bgr) const {
    if (bgr.empty() || options_.image != ImageMode::kGrey) return bgr;
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }

  fs::path path_;
  InputOptions options_;
  std::unique_ptr<videoencoder::MovReader> reader_;
  bool ro_decode_ = false;
  std::atomic<int64_t> bad_frames_{0};  // Decode may run on another thread
  std::map<std::pair<int, int64_t>, std::shared_ptr<const videoencoder::EncodedVideo>> packets_;  // (track, index)
  int cameras_ = 0;
  int64_t frame_count_ = -1;
  std::optional<StereoCalibration> embedded_;
  std::optional<int64_t> wall_epoch_ns_;
  detail::TrackPairer pairs_{options_};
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
