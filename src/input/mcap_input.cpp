// Input kind "mcap": MCAP files with ROS 2 messages (CDR): images as sensor_msgs/Image
// (mono8, mono16, bgr8, rgb8) or CompressedImage (png, jpeg), the sonar as the raw Oculus
// bytes (serdp_msgs/OculusPing) or marine_acoustic_msgs/ProjectedSonarImage, the calibration
// from serdp's metadata record, else from the camera_info topics. Times are the header
// stamps minus the wall epoch serdp's metadata records (0 for other writers), paired by the
// one pairing rule. Messages are taken in file order (log time order for rosbag2 and serdp).
#include <spdlog/spdlog.h>

#include <set>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "input/ros_common.h"
#include "input/track_pairer.h"
#include "ros/convert.h"
#include "ros/mcap.h"
#include "ros/messages.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

using ros::MessageType;

// The image message of a channel of `type`, decoded.
cv::Mat DecodeImage(const std::string& type, std::span<const uint8_t> cdr, const std::string& topic) {
  if (type == MessageType<ros::CompressedImage>::kName)
    return detail::DecodeRosImage(ros::Deserialize<ros::CompressedImage>(cdr), topic);
  return detail::DecodeRosImage(ros::Deserialize<ros::Image>(cdr), topic);
}

// Everything a file without a summary does not say up front: one pass over it.
struct Scan {
  std::map<uint16_t, ros::McapChannel> channels;
  std::map<uint16_t, ros::McapSchema> schemas;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  std::map<uint16_t, uint64_t> counts;
};

class McapInput : public Input {
 public:
  McapInput(const fs::path& path, const InputOptions& options) : path_(path), options_(options) {
    reader_ = std::make_unique<ros::McapReader>(path);
    if (!reader_->has_summary()) {
      if (reader_->truncated())
        spdlog::warn("{}: no summary (the file is cut short): scanning its records up to the last complete chunk",
                     path.string());
      ros::McapReader scan(path);
      while (auto m = scan.Next()) ++scan_.counts[m->channel_id];
      scan_.channels = scan.channels();
      scan_.schemas = scan.schemas();
      scan_.metadata = scan.metadata();
      if (scan.truncated()) spdlog::warn("{}", scan.note());
    } else {
      scan_.channels = reader_->channels();
      scan_.schemas = reader_->schemas();
      scan_.metadata = reader_->metadata();
      if (auto st = reader_->statistics()) scan_.counts = st->channel_message_counts;
    }
    ResolveTopics();
    files_.root = path;
    const fs::path stem = path.parent_path() / path.stem();
    files_.calibration = stem.string() + ".calibration.yaml";
    files_.extrinsic = stem.string() + ".sonar_extrinsic.yaml";
    files_.groundtruth = stem.string() + ".groundtruth.tum";
    if (auto it = scan_.metadata.find("serdp"); it != scan_.metadata.end()) {
      const auto& md = it->second;
      try {
        if (auto e = md.find("wall_epoch_ns"); e != md.end()) epoch_ = std::stoll(e->second);
      } catch (const std::exception&) {
        spdlog::warn("{}: serdp metadata wall_epoch_ns '{}' is not a number", path.string(), md.at("wall_epoch_ns"));
      }
      if (auto c = md.find("calibration"); c != md.end())
        embedded_ = ParseStereoCalibration(c->second, path.string() + " (serdp metadata)");
      if (auto x = md.find("sonar_extrinsic"); x != md.end()) extrinsic_text_ = x->second;
    }
    if (!embedded_ && info_[0] && info_[1]) embedded_ = CalibrationFromCameraInfo();
    if (extrinsic_text_.empty() && !fs::exists(files_.extrinsic)) tf_extrinsic_ = ExtrinsicFromTf();
  }

  std::string kind() const override { return "mcap"; }
  std::string Describe() const override { return "mcap " + path_.string(); }
  int64_t frame_count() const override {
    if (!options_.frames || !image_[0]) return 0;
    auto it = scan_.counts.find(*image_[0]);
    return it == scan_.counts.end() ? -1 : static_cast<int64_t>(it->second);
  }
  int cameras() const override { return image_[0] ? (image_[1] ? 2 : 1) : 0; }
  bool has_pings() const override { return sonar_.has_value(); }
  int64_t unpaired() const override { return pairs_.unpaired(); }
  int64_t corrupt_pings() const override { return corrupt_; }
  int64_t skipped() const override { return skipped_total_; }
  std::optional<int64_t> WallEpochNs() const override {
    return scan_.metadata.count("serdp") ? std::optional(epoch_) : std::nullopt;
  }
  std::optional<StereoCalibration> Calibration() const override {
    if (fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
    return embedded_;
  }
  std::optional<SonarExtrinsic> Extrinsic() const override {
    if (fs::exists(files_.extrinsic)) return Input::Extrinsic();
    if (extrinsic_text_.empty()) return tf_extrinsic_;
    const fs::path tmp = fs::temp_directory_path() /
                         ("serdp_mcap_extrinsic_" + std::to_string(reinterpret_cast<uintptr_t>(this)) + ".yaml");
    { std::ofstream(tmp) << extrinsic_text_; }
    auto e = ReadSonarExtrinsic(tmp);
    std::error_code ec;
    fs::remove(tmp, ec);
    return e;
  }

  std::optional<Sample> Next() override {
    while (pairs_.empty()) {
      auto m = reader_->Next();
      if (!m) {
        if (ended_) return std::nullopt;
        ended_ = true;
        pairs_.Finish();
        ReportSkipped();
        continue;
      }
      Take(*m);
    }
    return pairs_.Pop();
  }

  void Seek(Timestamp t) override {
    reader_ = std::make_unique<ros::McapReader>(path_);
    pairs_.Reset();
    ended_ = false;
    seek_ = t;
    frames_seen_[0] = frames_seen_[1] = pings_seen_ = 0;
  }

 private:
  std::string TypeOf(uint16_t id) const {
    const auto& c = scan_.channels.at(id);
    auto s = scan_.schemas.find(c.schema_id);
    return s == scan_.schemas.end() ? std::string() : s->second.name;
  }
  void ResolveTopics() {
    std::vector<detail::RosChannel> channels;
    for (const auto& [id, c] : scan_.channels)
      channels.push_back({id, c.topic, TypeOf(id), c.message_encoding == "cdr", c.message_encoding});
    const auto choice = detail::ChooseRosTopics(channels, options_, path_.string());
    auto id16 = [](const std::optional<uint32_t>& id) {
      return id ? std::optional<uint16_t>(static_cast<uint16_t>(*id)) : std::nullopt;
    };
    for (int cam = 0; cam < 2; ++cam) {
      image_[cam] = id16(choice.image[cam]);
      info_[cam] = id16(choice.info[cam]);
    }
    sonar_ = id16(choice.sonar);
  }

  // The calibration of the first camera_info of each camera.
  std::optional<StereoCalibration> CalibrationFromCameraInfo() const {
    std::optional<ros::CameraInfo> info[2];
    ros::McapReader r(path_);
    while (auto m = r.Next()) {
      for (int cam = 0; cam < 2; ++cam)
        if (m->channel_id == *info_[cam] && !info[cam]) info[cam] = ros::Deserialize<ros::CameraInfo>(m->data);
      if (info[0] && info[1]) break;
    }
    if (!info[0] || !info[1]) return std::nullopt;
    return detail::CalibrationFromCameraInfos(*info[0], *info[1]);
  }

  // The extrinsic of the tf_static topic: its transforms, the frame_ids of the first left
  // image and sonar message (a pass over the start of the file).
  std::optional<SonarExtrinsic> ExtrinsicFromTf() const {
    std::optional<uint16_t> tf;
    for (const auto& [id, c] : scan_.channels)
      if (TypeOf(id) == MessageType<ros::TFMessage>::kName && c.topic.ends_with("tf_static")) tf = id;
    if (!tf) return std::nullopt;
    detail::RosFrames f;
    f.have_left = !image_[0];
    f.have_sonar = !sonar_;
    ros::McapReader r(path_);
    while (!f.Done()) {
      const auto m = r.Next();
      if (!m) break;
      try {
        if (m->channel_id == *tf) {
          for (auto& t : ros::Deserialize<ros::TFMessage>(m->data).transforms) f.tf.push_back(std::move(t));
          f.have_tf = true;
        } else if (!f.have_left && m->channel_id == *image_[0]) {
          f.have_left = true;
          if (auto id = ros::HeaderOf(m->data).frame_id; !id.empty()) f.left = id;
        } else if (!f.have_sonar && m->channel_id == *sonar_) {
          f.have_sonar = true;
          if (auto id = ros::HeaderOf(m->data).frame_id; !id.empty()) f.sonar = id;
        }
      } catch (const Error& e) {
        spdlog::warn("{}: {}: {} (no extrinsic from TF)", path_.string(), scan_.channels.at(m->channel_id).topic,
                     e.what());
        return std::nullopt;
      }
    }
    return detail::ExtrinsicFromTf(f.tf, f.left, f.sonar);
  }

  void Take(const ros::McapMessage& m) {
    const bool mine = (image_[0] && m.channel_id == *image_[0]) || (image_[1] && m.channel_id == *image_[1]) ||
                      (sonar_ && m.channel_id == *sonar_);
    if (!mine) {
      ++skipped_[m.channel_id];
      return;
    }
    if (!reader_->channels().count(m.channel_id) && !scan_.channels.count(m.channel_id)) return;
    const std::string type = TypeOf(m.channel_id);
    const std::string& topic = scan_.channels.at(m.channel_id).topic;
    const Timestamp t(ros::StampOf(m.data).ToNs() - epoch_);
    const bool before_seek = seek_ && t < *seek_;  // counted, so indexes stay the file's
    if (sonar_ && m.channel_id == *sonar_) {
      const int64_t index = pings_seen_++;
      if (!options_.pings || before_seek) return;
      oculus::SharedBytes bytes;
      try {
        if (type == MessageType<ros::OculusPing>::kName)
          bytes = oculus::MakeShared(ros::Deserialize<ros::OculusPing>(m.data).data);
        else
          bytes = oculus::MakeShared(
              ros::ToOculusPing(ros::Deserialize<ros::ProjectedSonarImage>(m.data), static_cast<uint32_t>(index)));
      } catch (const Error& e) {
        ++corrupt_;
        spdlog::warn("{}: {} message {}: {} (skipped)", path_.string(), topic, index, e.what());
        return;
      }
      pairs_.AddPing(Ping{index, t, std::move(bytes)});
      return;
    }
    const int cam = m.channel_id == *image_[0] ? 0 : 1;
    const int64_t index = frames_seen_[cam]++;
    if (!options_.frames || before_seek) return;
    cv::Mat img;
    if (options_.decode) img = detail::ToImageMode(DecodeImage(type, m.data, topic), options_.image);
    pairs_.AddFrame(cam, index, t, std::move(img));
  }

  void ReportSkipped() {
    int64_t n = 0;
    std::string topics;
    for (const auto& [id, count] : skipped_) {
      const bool info = (info_[0] && id == *info_[0]) || (info_[1] && id == *info_[1]);
      if (info) continue;
      n += count;
      auto c = scan_.channels.find(id);
      if (c != scan_.channels.end()) topics += (topics.empty() ? "" : ", ") + c->second.topic + " (" + TypeOf(id) + ")";
    }
    if (n > 0) spdlog::info("{}: {} messages on other topics skipped: {}", path_.string(), n, topics);
    skipped_total_ = n;
  }

  fs::path path_;
  InputOptions options_;
  std::unique_ptr<ros::McapReader> reader_;
  Scan scan_;
  std::optional<uint16_t> image_[2], info_[2], sonar_;
  int64_t epoch_ = 0;
  std::optional<StereoCalibration> embedded_;
  std::string extrinsic_text_;
  std::optional<SonarExtrinsic> tf_extrinsic_;
  detail::TrackPairer pairs_{options_};
  std::map<uint16_t, int64_t> skipped_;
  int64_t skipped_total_ = 0, corrupt_ = 0, pings_seen_ = 0;
  int64_t frames_seen_[2] = {0, 0};
  std::optional<Timestamp> seek_;
  bool ended_ = false;
};

}  // namespace

bool AcceptsMcap(const fs::path& input) {
  return fs::is_regular_file(input) && detail::LowerExtension(input) == ".mcap";
}

std::unique_ptr<Input> OpenMcap(const fs::path& input, const InputOptions& options) {
  return std::make_unique<McapInput>(input, options);
}

}  // namespace serdp::input::kinds
