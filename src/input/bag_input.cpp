// Input kind "bag": ROS 1 bags (format 2.0, rosbag's) through ros::BagReader: images as
// sensor_msgs/Image (mono8, mono16, bgr8, rgb8) or CompressedImage (png, jpeg), the sonar as
// serdp_msgs/OculusPing (the raw Oculus bytes) or marine_acoustic_msgs/ProjectedSonarImage,
// the calibration beside the bag, else from the camera_info topics. Topics as for MCAP
// (input/ros_common.h). Times are the header stamps (ROS 1 has no recording epoch), paired by
// the one pairing rule; messages in file order. A bag without its index (cut short, never
// closed) is read up to its last complete chunk, with a warning that says so.
#include <spdlog/spdlog.h>

#include "input/file_input.h"
#include "input/kinds.h"
#include "input/ros_input.h"
#include "ros/bag.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

// "sensor_msgs/Image" -> "sensor_msgs/msg/Image", the names ros_common.h compares.
std::string LongTypeName(const std::string& t) {
  const auto p = t.find('/');
  if (p == std::string::npos || t.find("/msg/") != std::string::npos) return t;
  return t.substr(0, p) + "/msg/" + t.substr(p + 1);
}

class BagInput : public detail::RosInput<detail::Ros1Codec> {
 public:
  BagInput(const fs::path& path, const InputOptions& options) : RosInput(path, options) {
    reader_ = std::make_unique<ros::BagReader>(path);
    if (reader_->indexed()) {
      connections_ = reader_->connections();
      counts_ = reader_->counts();
    } else {
      // No index: one pass for the connections and counts, up to the last complete chunk.
      ros::BagReader scan(path);
      while (auto m = scan.Next()) ++counts_[m->conn];
      connections_ = scan.connections();
      spdlog::warn("{}", scan.note());
    }
    std::vector<detail::RosChannel> channels;
    for (const auto& [id, c] : connections_) {
      channels.push_back({id, c.topic, LongTypeName(c.type), true, "ros1"});
      channels_.push_back(id);
    }
    ChooseTopics(channels);
    if (!fs::exists(files_.calibration)) embedded_ = CalibrationFromCameraInfo();
    if (!fs::exists(files_.extrinsic)) tf_extrinsic_ = ExtrinsicFromTf();
  }

  std::string kind() const override { return "bag"; }
  std::string Describe() const override { return "bag " + path_.string(); }
  int64_t frame_count() const override {
    if (!options_.frames || !image_[0]) return 0;
    auto it = counts_.find(*image_[0]);
    return it == counts_.end() ? 0 : static_cast<int64_t>(it->second);
  }

 private:
  std::optional<detail::RosMessageView> NextMessage() override {
    current_ = reader_->Next();
    if (!current_) return std::nullopt;
    return detail::RosMessageView{current_->conn, current_->data};
  }
  void Rewind() override { reader_ = std::make_unique<ros::BagReader>(path_); }
  void ReadFromStart(const std::function<bool(const detail::RosMessageView&)>& f) const override {
    ros::BagReader r(path_);
    while (auto m = r.Next())
      if (!f({m->conn, m->data})) break;
  }
  std::string TypeOf(uint32_t conn) const override {
    auto it = connections_.find(conn);
    return it == connections_.end() ? std::string() : LongTypeName(it->second.type);
  }
  std::string TopicOf(uint32_t conn) const override {
    auto it = connections_.find(conn);
    return it == connections_.end() ? std::string("(connection ") + std::to_string(conn) + ")" : it->second.topic;
  }

  std::unique_ptr<ros::BagReader> reader_;
  std::optional<ros::BagMessage> current_;
  std::map<uint32_t, ros::BagConnection> connections_;
  std::map<uint32_t, uint64_t> counts_;
};

}  // namespace

bool AcceptsBag(const fs::path& input) { return fs::is_regular_file(input) && detail::LowerExtension(input) == ".bag"; }

std::unique_ptr<Input> OpenBag(const fs::path& input, const InputOptions& options) {
  return std::make_unique<BagInput>(input, options);
}

}  // namespace serdp::input::kinds
