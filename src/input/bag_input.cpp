// Input kind "bag": ROS 1 bags (format 2.0, rosbag's) through ros::BagReader: images as
// sensor_msgs/Image (mono8, mono16, bgr8, rgb8) or CompressedImage (png, jpeg), the sonar as
// serdp_msgs/OculusPing (the raw Oculus bytes) or marine_acoustic_msgs/ProjectedSonarImage,
// the calibration beside the bag, else from the camera_info topics. Topics as for MCAP
// (input/ros_common.h). Times are the header stamps (ROS 1 has no recording epoch), paired by
// the one pairing rule; messages in file order. A bag without its index (cut short, never
// closed) is read up to its last complete chunk, with a warning that says so.
#include <spdlog/spdlog.h>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "input/ros_common.h"
#include "input/track_pairer.h"
#include "ros/bag.h"
#include "ros/convert.h"
#include "ros/messages.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

using ros::MessageType;

// "sensor_msgs/Image" -> "sensor_msgs/msg/Image", the names ros_common.h compares.
std::string LongTypeName(const std::string& t) {
  const auto p = t.find('/');
  if (p == std::string::npos || t.find("/msg/") != std::string::npos) return t;
  return t.substr(0, p) + "/msg/" + t.substr(p + 1);
}

class BagInput : public Input {
 public:
  BagInput(const fs::path& path, const InputOptions& options) : path_(path), options_(options) {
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
    for (const auto& [id, c] : connections_) channels.push_back({id, c.topic, LongTypeName(c.type), true, "ros1"});
    const auto choice = detail::ChooseRosTopics(channels, options_, path.string());
    for (int cam = 0; cam < 2; ++cam) {
      image_[cam] = choice.image[cam];
      info_[cam] = choice.info[cam];
    }
    sonar_ = choice.sonar;
    files_.root = path;
    const fs::path stem = path.parent_path() / path.stem();
    files_.calibration = stem.string() + ".calibration.yaml";
    files_.extrinsic = stem.string() + ".sonar_extrinsic.yaml";
    files_.groundtruth = stem.string() + ".groundtruth.tum";
    if (info_[0] && info_[1] && !fs::exists(files_.calibration)) embedded_ = CalibrationFromCameraInfo();
    if (!fs::exists(files_.extrinsic)) tf_extrinsic_ = ExtrinsicFromTf();
  }

  std::string kind() const override { return "bag"; }
  std::string Describe() const override { return "bag " + path_.string(); }
  int64_t frame_count() const override {
    if (!options_.frames || !image_[0]) return 0;
    auto it = counts_.find(*image_[0]);
    return it == counts_.end() ? 0 : static_cast<int64_t>(it->second);
  }
  int cameras() const override { return image_[0] ? (image_[1] ? 2 : 1) : 0; }
  bool has_pings() const override { return sonar_.has_value(); }
  int64_t unpaired() const override { return pairs_.unpaired(); }
  int64_t corrupt_pings() const override { return corrupt_; }
  int64_t skipped() const override { return skipped_total_; }
  std::optional<StereoCalibration> Calibration() const override {
    if (fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
    return embedded_;
  }
  std::optional<SonarExtrinsic> Extrinsic() const override {
    if (fs::exists(files_.extrinsic)) return Input::Extrinsic();
    return tf_extrinsic_;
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
    reader_ = std::make_unique<ros::BagReader>(path_);
    pairs_.Reset();
    ended_ = false;
    seek_ = t;
    frames_seen_[0] = frames_seen_[1] = pings_seen_ = 0;
    skipped_.clear();
  }

 private:
  std::string TypeOf(uint32_t conn) const {
    auto it = connections_.find(conn);
    return it == connections_.end() ? std::string() : LongTypeName(it->second.type);
  }
  std::string TopicOf(uint32_t conn) const {
    auto it = connections_.find(conn);
    return it == connections_.end() ? std::string("(connection ") + std::to_string(conn) + ")" : it->second.topic;
  }

  std::optional<StereoCalibration> CalibrationFromCameraInfo() const {
    std::optional<ros::CameraInfo> info[2];
    ros::BagReader r(path_);
    while (auto m = r.Next()) {
      for (int cam = 0; cam < 2; ++cam)
        if (m->conn == *info_[cam] && !info[cam]) info[cam] = ros::DeserializeRos1<ros::CameraInfo>(m->data);
      if (info[0] && info[1]) break;
    }
    if (!info[0] || !info[1]) return std::nullopt;
    return detail::CalibrationFromCameraInfos(*info[0], *info[1]);
  }

  // The extrinsic of the tf_static topic (as in mcap_input.cpp).
  std::optional<SonarExtrinsic> ExtrinsicFromTf() const {
    std::optional<uint32_t> tf;
    for (const auto& [id, c] : connections_)
      if (TypeOf(id) == MessageType<ros::TFMessage>::kName && c.topic.ends_with("tf_static")) tf = id;
    if (!tf) return std::nullopt;
    detail::RosFrames f;
    f.have_left = !image_[0];
    f.have_sonar = !sonar_;
    ros::BagReader r(path_);
    while (!f.Done()) {
      const auto m = r.Next();
      if (!m) break;
      try {
        if (m->conn == *tf) {
          for (auto& t : ros::DeserializeRos1<ros::TFMessage>(m->data).transforms) f.tf.push_back(std::move(t));
          f.have_tf = true;
        } else if (!f.have_left && m->conn == *image_[0]) {
          f.have_left = true;
          if (auto id = ros::Ros1HeaderOf(m->data).frame_id; !id.empty()) f.left = id;
        } else if (!f.have_sonar && m->conn == *sonar_) {
          f.have_sonar = true;
          if (auto id = ros::Ros1HeaderOf(m->data).frame_id; !id.empty()) f.sonar = id;
        }
      } catch (const Error& e) {
        spdlog::warn("{}: {}: {} (no extrinsic from TF)", path_.string(), TopicOf(m->conn), e.what());
        return std::nullopt;
      }
    }
    return detail::ExtrinsicFromTf(f.tf, f.left, f.sonar);
  }

  void Take(const ros::BagMessage& m) {
    const bool mine =
        (image_[0] && m.conn == *image_[0]) || (image_[1] && m.conn == *image_[1]) || (sonar_ && m.conn == *sonar_);
    if (!mine) {
      ++skipped_[m.conn];
      return;
    }
    const std::string type = TypeOf(m.conn);
    const std::string topic = TopicOf(m.conn);
    const Timestamp t(ros::Ros1StampOf(m.data).ToNs());
    const bool before_seek = seek_ && t < *seek_;  // counted, so indexes stay the file's
    if (sonar_ && m.conn == *sonar_) {
      const int64_t index = pings_seen_++;
      if (!options_.pings || before_seek) return;
      oculus::SharedBytes bytes;
      try {
        if (type == MessageType<ros::OculusPing>::kName)
          bytes = oculus::MakeShared(ros::DeserializeRos1<ros::OculusPing>(m.data).data);
        else
          bytes = oculus::MakeShared(
              ros::ToOculusPing(ros::DeserializeRos1<ros::ProjectedSonarImage>(m.data), static_cast<uint32_t>(index)));
      } catch (const Error& e) {
        ++corrupt_;
        spdlog::warn("{}: {} message {}: {} (skipped)", path_.string(), topic, index, e.what());
        return;
      }
      pairs_.AddPing(Ping{index, t, std::move(bytes)});
      return;
    }
    const int cam = m.conn == *image_[0] ? 0 : 1;
    const int64_t index = frames_seen_[cam]++;
    if (!options_.frames || before_seek) return;
    cv::Mat img;
    if (options_.decode) {
      img = type == MessageType<ros::CompressedImage>::kName
                ? detail::DecodeRosImage(ros::DeserializeRos1<ros::CompressedImage>(m.data), topic)
                : detail::DecodeRosImage(ros::DeserializeRos1<ros::Image>(m.data), topic);
      img = detail::ToImageMode(img, options_.image);
    }
    pairs_.AddFrame(cam, index, t, std::move(img));
  }

  void ReportSkipped() {
    int64_t n = 0;
    std::string topics;
    for (const auto& [id, count] : skipped_) {
      if ((info_[0] && id == *info_[0]) || (info_[1] && id == *info_[1])) continue;
      n += count;
      topics += (topics.empty() ? "" : ", ") + TopicOf(id) + " (" + TypeOf(id) + ")";
    }
    if (n > 0) spdlog::info("{}: {} messages on other topics skipped: {}", path_.string(), n, topics);
    skipped_total_ = n;
  }

  fs::path path_;
  InputOptions options_;
  std::unique_ptr<ros::BagReader> reader_;
  std::map<uint32_t, ros::BagConnection> connections_;
  std::map<uint32_t, uint64_t> counts_;
  std::optional<uint32_t> image_[2], info_[2], sonar_;
  std::optional<StereoCalibration> embedded_;
  std::optional<SonarExtrinsic> tf_extrinsic_;
  detail::TrackPairer pairs_{options_};
  std::map<uint32_t, int64_t> skipped_;
  int64_t skipped_total_ = 0, corrupt_ = 0, pings_seen_ = 0;
  int64_t frames_seen_[2] = {0, 0};
  std::optional<Timestamp> seek_;
  bool ended_ = false;
};

}  // namespace

bool AcceptsBag(const fs::path& input) { return fs::is_regular_file(input) && detail::LowerExtension(input) == ".bag"; }

std::unique_ptr<Input> OpenBag(const fs::path& input, const InputOptions& options) {
  return std::make_unique<BagInput>(input, options);
}

}  // namespace serdp::input::kinds
