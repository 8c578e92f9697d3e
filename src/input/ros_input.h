#pragma once
// What the bag and mcap input kinds share beyond ros_common.h: the chosen topics, pairing,
// seeking, the skipped-topic count, the calibration from camera_info and the extrinsic from
// tf_static. A kind supplies its reader (NextMessage, ReadFromStart), its channel names and
// the message codec (Ros1Codec: ROS 1 serialization; CdrCodec: ROS 2 CDR).
#include <spdlog/spdlog.h>

#include <functional>
#include <map>
#include <span>

#include "core/error.h"
#include "input/ros_common.h"
#include "input/track_pairer.h"
#include "ros/bag.h"
#include "ros/convert.h"
#include "ros/messages.h"

namespace serdp::input::detail {
namespace fs = std::filesystem;

struct Ros1Codec {
  template <class M>
  static M Decode(std::span<const uint8_t> d) {
    return ros::DeserializeRos1<M>(d);
  }
  static ros::Header HeaderOf(std::span<const uint8_t> d) { return ros::Ros1HeaderOf(d); }
  static ros::Time StampOf(std::span<const uint8_t> d) { return ros::Ros1StampOf(d); }
};

struct CdrCodec {
  template <class M>
  static M Decode(std::span<const uint8_t> d) {
    return ros::Deserialize<M>(d);
  }
  static ros::Header HeaderOf(std::span<const uint8_t> d) { return ros::HeaderOf(d); }
  static ros::Time StampOf(std::span<const uint8_t> d) { return ros::StampOf(d); }
};

// A message of the file: its channel (bag connection, MCAP channel) and its bytes, valid
// until the reader's next message.
struct RosMessageView {
  uint32_t channel = 0;
  std::span<const uint8_t> data;
};

template <class Codec>
class RosInput : public Input {
 public:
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
      const auto m = NextMessage();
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
    Rewind();
    pairs_.Reset();
    ended_ = false;
    seek_ = t;
    frames_seen_[0] = frames_seen_[1] = pings_seen_ = 0;
    skipped_.clear();
  }

 protected:
  RosInput(const fs::path& path, const InputOptions& options) : path_(path), options_(options) {
    files_.root = path;
    const fs::path stem = path.parent_path() / path.stem();
    files_.calibration = stem.string() + ".calibration.yaml";
    files_.extrinsic = stem.string() + ".sonar_extrinsic.yaml";
    files_.groundtruth = stem.string() + ".groundtruth.tum";
  }

  // The next message of the current reader (nullopt at its end); a new reader at the start.
  virtual std::optional<RosMessageView> NextMessage() = 0;
  virtual void Rewind() = 0;
  // A pass from the file's start with a reader of its own, while `f` returns true.
  virtual void ReadFromStart(const std::function<bool(const RosMessageView&)>& f) const = 0;
  // The channel's type in the ROS 2 form ("sensor_msgs/msg/Image"; empty when unknown) and topic.
  virtual std::string TypeOf(uint32_t channel) const = 0;
  virtual std::string TopicOf(uint32_t channel) const = 0;
  virtual int64_t StampOffsetNs() const { return 0; }  // subtracted from header stamps

  void ChooseTopics(const std::vector<RosChannel>& channels) {
    const auto choice = ChooseRosTopics(channels, options_, path_.string());
    for (int cam = 0; cam < 2; ++cam) {
      image_[cam] = choice.image[cam];
      info_[cam] = choice.info[cam];
    }
    sonar_ = choice.sonar;
  }

  // The calibration of the first camera_info of each camera.
  std::optional<StereoCalibration> CalibrationFromCameraInfo() const {
    if (!info_[0] || !info_[1]) return std::nullopt;
    std::optional<ros::CameraInfo> info[2];
    ReadFromStart([&](const RosMessageView& m) {
      for (int cam = 0; cam < 2; ++cam)
        if (m.channel == *info_[cam] && !info[cam]) info[cam] = Codec::template Decode<ros::CameraInfo>(m.data);
      return !(info[0] && info[1]);
    });
    if (!info[0] || !info[1]) return std::nullopt;
    return CalibrationFromCameraInfos(*info[0], *info[1]);
  }

  // The extrinsic of the tf_static topic: its transforms, the frame_ids of the first left
  // image and sonar message (a pass over the start of the file).
  std::optional<SonarExtrinsic> ExtrinsicFromTf() const {
    std::optional<uint32_t> tf;
    for (const uint32_t id : channels_)
      if (TypeOf(id) == ros::MessageType<ros::TFMessage>::kName && TopicOf(id).ends_with("tf_static")) tf = id;
    if (!tf) return std::nullopt;
    RosFrames f;
    f.have_left = !image_[0];
    f.have_sonar = !sonar_;
    bool failed = false;
    ReadFromStart([&](const RosMessageView& m) {
      try {
        if (m.channel == *tf) {
          for (auto& t : Codec::template Decode<ros::TFMessage>(m.data).transforms) f.tf.push_back(std::move(t));
          f.have_tf = true;
        } else if (!f.have_left && m.channel == *image_[0]) {
          f.have_left = true;
          if (auto id = Codec::HeaderOf(m.data).frame_id; !id.empty()) f.left = id;
        } else if (!f.have_sonar && m.channel == *sonar_) {
          f.have_sonar = true;
          if (auto id = Codec::HeaderOf(m.data).frame_id; !id.empty()) f.sonar = id;
        }
      } catch (const Error& e) {
        spdlog::warn("{}: {}: {} (no extrinsic from TF)", path_.string(), TopicOf(m.channel), e.what());
        failed = true;
      }
      return !failed && !f.Done();
    });
    if (failed) return std::nullopt;
    return input::detail::ExtrinsicFromTf(f.tf, f.left, f.sonar);
  }

  fs::path path_;
  InputOptions options_;
  std::vector<uint32_t> channels_;  // every channel of the file, for ExtrinsicFromTf
  std::optional<uint32_t> image_[2], info_[2], sonar_;
  std::optional<StereoCalibration> embedded_;
  std::optional<SonarExtrinsic> tf_extrinsic_;

 private:
  void Take(const RosMessageView& m) {
    const uint32_t id = m.channel;
    const bool mine = (image_[0] && id == *image_[0]) || (image_[1] && id == *image_[1]) || (sonar_ && id == *sonar_);
    if (!mine) {
      ++skipped_[id];
      return;
    }
    const std::string type = TypeOf(id);
    const std::string topic = TopicOf(id);
    const Timestamp t(Codec::StampOf(m.data).ToNs() - StampOffsetNs());
    const bool before_seek = seek_ && t < *seek_;  // counted, so indexes stay the file's
    if (sonar_ && id == *sonar_) {
      const int64_t index = pings_seen_++;
      if (!options_.pings || before_seek) return;
      oculus::SharedBytes bytes;
      try {
        if (type == ros::MessageType<ros::OculusPing>::kName)
          bytes = oculus::MakeShared(Codec::template Decode<ros::OculusPing>(m.data).data);
        else
          bytes = oculus::MakeShared(ros::ToOculusPing(Codec::template Decode<ros::ProjectedSonarImage>(m.data),
                                                       static_cast<uint32_t>(index)));
      } catch (const Error& e) {
        ++corrupt_;
        spdlog::warn("{}: {} message {}: {} (skipped)", path_.string(), topic, index, e.what());
        return;
      }
      pairs_.AddPing(Ping{index, t, std::move(bytes)});
      return;
    }
    const int cam = id == *image_[0] ? 0 : 1;
    const int64_t index = frames_seen_[cam]++;
    if (!options_.frames || before_seek) return;
    cv::Mat img;
    if (options_.decode) {
      img = type == ros::MessageType<ros::CompressedImage>::kName
                ? DecodeRosImage(Codec::template Decode<ros::CompressedImage>(m.data), topic)
                : DecodeRosImage(Codec::template Decode<ros::Image>(m.data), topic);
      img = ToImageMode(img, options_.image);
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

  TrackPairer pairs_{options_};
  std::map<uint32_t, int64_t> skipped_;
  int64_t skipped_total_ = 0, corrupt_ = 0, pings_seen_ = 0;
  int64_t frames_seen_[2] = {0, 0};
  std::optional<Timestamp> seek_;
  bool ended_ = false;
};

}  // namespace serdp::input::detail
