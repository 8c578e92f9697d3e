// Input kind "mcap": MCAP files with ROS 2 messages (CDR): images as sensor_msgs/Image
// (mono8, mono16, bgr8, rgb8) or CompressedImage (png, jpeg), the sonar as the raw Oculus
// bytes (serdp_msgs/OculusPing) or marine_acoustic_msgs/ProjectedSonarImage, the calibration
// from serdp's metadata record, else from the camera_info topics. Times are the header
// stamps minus the wall epoch serdp's metadata records (0 for other writers), paired by the
// one pairing rule. Messages are taken in file order (log time order for rosbag2 and serdp).
#include <spdlog/spdlog.h>

#include <fstream>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "input/ros_input.h"
#include "ros/mcap.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

// Everything a file without a summary does not say up front: one pass over it.
struct Scan {
  std::map<uint16_t, ros::McapChannel> channels;
  std::map<uint16_t, ros::McapSchema> schemas;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  std::map<uint16_t, uint64_t> counts;
};

class McapInput : public detail::RosInput<detail::CdrCodec> {
 public:
  McapInput(const fs::path& path, const InputOptions& options) : RosInput(path, options) {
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
    std::vector<detail::RosChannel> channels;
    for (const auto& [id, c] : scan_.channels) {
      channels.push_back({id, c.topic, TypeOf(id), c.message_encoding == "cdr", c.message_encoding});
      channels_.push_back(id);
    }
    ChooseTopics(channels);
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
    if (!embedded_) embedded_ = CalibrationFromCameraInfo();
    if (extrinsic_text_.empty() && !fs::exists(files_.extrinsic)) tf_extrinsic_ = ExtrinsicFromTf();
  }

  std::string kind() const override { return "mcap"; }
  std::string Describe() const override { return "mcap " + path_.string(); }
  int64_t frame_count() const override {
    if (!options_.frames || !image_[0]) return 0;
    auto it = scan_.counts.find(static_cast<uint16_t>(*image_[0]));
    return it == scan_.counts.end() ? -1 : static_cast<int64_t>(it->second);
  }
  std::optional<int64_t> WallEpochNs() const override {
    return scan_.metadata.count("serdp") ? std::optional(epoch_) : std::nullopt;
  }
  std::optional<SonarExtrinsic> Extrinsic() const override {
    if (fs::exists(files_.extrinsic) || extrinsic_text_.empty()) return RosInput::Extrinsic();
    const fs::path tmp = fs::temp_directory_path() /
                         ("serdp_mcap_extrinsic_" + std::to_string(reinterpret_cast<uintptr_t>(this)) + ".yaml");
    { std::ofstream(tmp) << extrinsic_text_; }
    auto e = ReadSonarExtrinsic(tmp);
    std::error_code ec;
    fs::remove(tmp, ec);
    return e;
  }

 private:
  std::optional<detail::RosMessageView> NextMessage() override {
    current_ = reader_->Next();
    if (!current_) return std::nullopt;
    return detail::RosMessageView{current_->channel_id, current_->data};
  }
  void Rewind() override { reader_ = std::make_unique<ros::McapReader>(path_); }
  void ReadFromStart(const std::function<bool(const detail::RosMessageView&)>& f) const override {
    ros::McapReader r(path_);
    while (auto m = r.Next())
      if (!f({m->channel_id, m->data})) break;
  }
  std::string TypeOf(uint32_t id) const override {
    auto c = scan_.channels.find(static_cast<uint16_t>(id));
    if (c == scan_.channels.end()) return std::string();
    auto s = scan_.schemas.find(c->second.schema_id);
    return s == scan_.schemas.end() ? std::string() : s->second.name;
  }
  std::string TopicOf(uint32_t id) const override {
    auto c = scan_.channels.find(static_cast<uint16_t>(id));
    return c == scan_.channels.end() ? std::string("(channel ") + std::to_string(id) + ")" : c->second.topic;
  }
  int64_t StampOffsetNs() const override { return epoch_; }

  std::unique_ptr<ros::McapReader> reader_;
  std::optional<ros::McapMessage> current_;
  Scan scan_;
  int64_t epoch_ = 0;
  std::string extrinsic_text_;
};

}  // namespace

bool AcceptsMcap(const fs::path& input) {
  return fs::is_regular_file(input) && detail::LowerExtension(input) == ".mcap";
}

std::unique_ptr<Input> OpenMcap(const fs::path& input, const InputOptions& options) {
  return std::make_unique<McapInput>(input, options);
}

}  // namespace serdp::input::kinds
