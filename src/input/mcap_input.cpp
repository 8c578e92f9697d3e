// Input kind "mcap": MCAP files with ROS 2 messages (CDR): images as sensor_msgs/Image
// (mono8, mono16, bgr8, rgb8) or CompressedImage (png, jpeg), the sonar as the raw Oculus
// bytes (serdp_msgs/OculusPing) or marine_acoustic_msgs/ProjectedSonarImage, the calibration
// from serdp's metadata record, else from the camera_info topics. Times are the header
// stamps minus the wall epoch serdp's metadata records (0 for other writers), paired by the
// one pairing rule. Messages are taken in file order (log time order for rosbag2 and serdp).
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <set>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "input/file_input.h"
#include "input/kinds.h"
#include "input/track_pairer.h"
#include "ros/convert.h"
#include "ros/mcap.h"
#include "ros/messages.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;
namespace {

using ros::MessageType;

bool EndsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

bool IsImageType(const std::string& t) {
  return t == MessageType<ros::Image>::kName || t == MessageType<ros::CompressedImage>::kName;
}
bool IsSonarType(const std::string& t) {
  return t == MessageType<ros::OculusPing>::kName || t == MessageType<ros::ProjectedSonarImage>::kName;
}

// 8-bit (or as recorded) image in the requested mode; 16-bit scaled to 8-bit.
cv::Mat ToMode(cv::Mat img, ImageMode mode) {
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256.0);
  if (mode == ImageMode::kGrey && img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  if (mode == ImageMode::kBgr && img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  return img;
}

cv::Mat DecodeImage(const std::string& type, std::span<const uint8_t> cdr, const std::string& topic) {
  if (type == MessageType<ros::CompressedImage>::kName) {
    const auto m = ros::Deserialize<ros::CompressedImage>(cdr);
    cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(m.data.size()), CV_8U, const_cast<uint8_t*>(m.data.data())),
                               cv::IMREAD_UNCHANGED);
    if (img.empty()) throw FormatError(topic + ": CompressedImage '" + m.format + "' does not decode");
    if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
    return img;
  }
  const auto m = ros::Deserialize<ros::Image>(cdr);
  int cv_type = -1;
  if (m.encoding == "mono8" || m.encoding == "8UC1") cv_type = CV_8UC1;
  if (m.encoding == "mono16" || m.encoding == "16UC1") cv_type = CV_16UC1;
  if (m.encoding == "bgr8" || m.encoding == "rgb8" || m.encoding == "8UC3") cv_type = CV_8UC3;
  if (m.encoding == "bgr16" || m.encoding == "rgb16") cv_type = CV_16UC3;
  if (cv_type < 0)
    throw InvalidData(topic + ": image encoding '" + m.encoding + "' (mono8, mono16, bgr8, rgb8 are read)");
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), cv_type);
  const size_t row = view.cols * view.elemSize();
  if (m.step < row || m.data.size() < static_cast<size_t>(m.step) * m.height)
    throw FormatError(topic + ": Image of " + std::to_string(m.width) + "x" + std::to_string(m.height) + " " +
                      m.encoding + " with step " + std::to_string(m.step) + " and " + std::to_string(m.data.size()) +
                      " data bytes");
  cv::Mat img(view.rows, view.cols, cv_type);
  for (int r = 0; r < img.rows; ++r) std::memcpy(img.ptr(r), m.data.data() + static_cast<size_t>(r) * m.step, row);
  if (img.depth() == CV_16U && m.is_bigendian)
    for (int r = 0; r < img.rows; ++r) {
      auto* p = img.ptr<uint16_t>(r);
      for (int i = 0; i < img.cols * img.channels(); ++i) p[i] = static_cast<uint16_t>((p[i] >> 8) | (p[i] << 8));
    }
  if (m.encoding.rfind("rgb", 0) == 0) cv::cvtColor(img, img, cv::COLOR_RGB2BGR);
  return img;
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
    if (fs::exists(files_.extrinsic) || extrinsic_text_.empty()) return Input::Extrinsic();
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
  std::optional<uint16_t> Find(const std::string& topic) const {
    for (const auto& [id, c] : scan_.channels)
      if (c.topic == topic) return id;
    return std::nullopt;
  }
  std::string TypeOf(uint16_t id) const {
    const auto& c = scan_.channels.at(id);
    auto s = scan_.schemas.find(c.schema_id);
    return s == scan_.schemas.end() ? std::string() : s->second.name;
  }
  // A requested topic must exist and be of a type serdp reads, in CDR.
  uint16_t Require(const std::string& topic, bool (*accepts)(const std::string&), const char* what) const {
    auto id = Find(topic);
    if (!id) throw InvalidData(path_.string() + ": no topic " + topic + " (" + what + ")");
    const std::string type = TypeOf(*id);
    const auto& c = scan_.channels.at(*id);
    if (!accepts(type) || c.message_encoding != "cdr")
      throw InvalidData(path_.string() + ": topic " + topic + " has schema '" + type + "' in encoding '" +
                        c.message_encoding + "': not a " + what + " serdp reads (see docs/ros.md)");
    return *id;
  }
  // The default topic of a camera: serdp's name, else one with `side` in it ending in an
  // image topic name, of an image type.
  std::optional<uint16_t> DefaultCamera(const std::string& serdp_name, const std::string& side) const {
    if (auto id = Find(serdp_name); id && IsImageType(TypeOf(*id))) return id;
    for (const char* suffix :
         {"image_raw", "image_rect", "image_raw/compressed", "image_rect/compressed", "compressed"})
      for (const auto& [id, c] : scan_.channels)
        if (c.topic.find(side) != std::string::npos && EndsWith(c.topic, suffix) && IsImageType(TypeOf(id)) &&
            c.message_encoding == "cdr")
          return id;
    return std::nullopt;
  }
  void ResolveTopics() {
    const auto& t = options_.topics;
    if (!t.left.empty())
      image_[0] = Require(t.left, IsImageType, "camera image");
    else
      image_[0] = DefaultCamera("/stereo/left/image_raw", "left");
    if (!t.right.empty())
      image_[1] = Require(t.right, IsImageType, "camera image");
    else
      image_[1] = DefaultCamera("/stereo/right/image_raw", "right");
    if (!image_[0] && image_[1] && t.right.empty()) image_[1].reset();
    if (!t.sonar.empty()) {
      sonar_ = Require(t.sonar, IsSonarType, "sonar ping");
    } else {
      for (const char* name : {"/sonar/raw", "/sonar/image"})
        if (auto id = Find(name); id && !sonar_ && IsSonarType(TypeOf(*id))) sonar_ = id;
      for (const auto& [id, c] : scan_.channels)
        if (!sonar_ && IsSonarType(TypeOf(id)) && c.message_encoding == "cdr") sonar_ = id;
    }
    if (options_.frames && !image_[0])
      throw InvalidData(path_.string() + ": no camera image topic (give --left-topic; see docs/ros.md)");
    if (options_.frames && options_.stereo && !image_[1])
      throw InvalidData(path_.string() +
                        ": needs left and right image topics, found no right one (give --right-topic)");
    auto info_of = [&](uint16_t image) {
      std::string topic = scan_.channels.at(image).topic;
      if (EndsWith(topic, "/compressed")) topic = topic.substr(0, topic.size() - 11);
      return topic.substr(0, topic.rfind('/') + 1) + "camera_info";
    };
    for (int cam = 0; cam < 2; ++cam) {
      if (!image_[cam]) continue;
      std::string topic = info_of(*image_[cam]);
      if (!t.camera_info.empty()) {
        topic = t.camera_info;
        if (cam == 1) {
          const auto p = topic.find("left");
          if (p == std::string::npos) continue;
          topic.replace(p, 4, "right");
        }
        Require(
            topic, [](const std::string& s) { return s == MessageType<ros::CameraInfo>::kName; }, "camera_info");
      }
      if (auto id = Find(topic); id && TypeOf(*id) == MessageType<ros::CameraInfo>::kName) info_[cam] = id;
    }
  }

  // X_right = R X_left + T from the two camera_infos' rectifications and the right
  // projection (P2 = [f 0 cx Tx; ...], Tx = -f B).
  std::optional<StereoCalibration> CalibrationFromCameraInfo() const {
    std::optional<ros::CameraInfo> info[2];
    ros::McapReader r(path_);
    while (auto m = r.Next()) {
      for (int cam = 0; cam < 2; ++cam)
        if (m->channel_id == *info_[cam] && !info[cam]) info[cam] = ros::Deserialize<ros::CameraInfo>(m->data);
      if (info[0] && info[1]) break;
    }
    if (!info[0] || !info[1]) return std::nullopt;
    StereoCalibration c;
    c.left = ros::FromCameraInfo(*info[0]);
    c.right = ros::FromCameraInfo(*info[1]);
    Eigen::Matrix3d R1, R2;
    for (int i = 0; i < 9; ++i) {
      R1(i / 3, i % 3) = info[0]->r[static_cast<size_t>(i)];
      R2(i / 3, i % 3) = info[1]->r[static_cast<size_t>(i)];
    }
    const double f = info[1]->p[0];
    if (f <= 0) return std::nullopt;
    const Eigen::Vector3d t_rect(info[1]->p[3] / f, info[1]->p[7] / f, 0.0);
    c.R = R2.transpose() * R1;
    c.T = R2.transpose() * t_rect;
    return c;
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
    if (seek_ && t < *seek_) return;
    if (sonar_ && m.channel_id == *sonar_) {
      const int64_t index = pings_seen_++;
      if (!options_.pings) return;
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
    if (!options_.frames) return;
    cv::Mat img;
    if (options_.decode) img = ToMode(DecodeImage(type, m.data, topic), options_.image);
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
