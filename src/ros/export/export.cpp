#include "ros/export/export.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "core/yaml.h"
#include "ros/convert.h"
#include "ros/messages.h"

namespace serdp::ros {
namespace fs = std::filesystem;
namespace {

// The YAML text a core writer produces, through a temporary file.
template <class Write>
std::string YamlText(const fs::path& out, Write write) {
  const fs::path tmp = out.parent_path() / (".serdp_export_" + std::to_string(getpid()) + ".yaml");
  write(tmp);
  std::ifstream in(tmp);
  std::stringstream ss;
  ss << in.rdbuf();
  std::error_code ec;
  fs::remove(tmp, ec);
  return ss.str();
}

struct Channels {
  uint16_t left = 0, right = 0, left_info = 0, right_info = 0, sonar = 0, raw = 0, tf = 0;
};

class Exporter {
 public:
  Exporter(input::Input& in, const fs::path& out, const ExportOptions& o)
      : in_(in), o_(o), w_(out, o.mcap), epoch_(in.WallEpochNs().value_or(0)) {
    calib_ = in.Calibration();
    extrinsic_ = in.Extrinsic();
    std::map<std::string, std::string> meta{{"wall_epoch_ns", std::to_string(epoch_)}, {"source", in.Describe()}};
    if (calib_) {
      meta["calibration"] = YamlText(out, [&](const fs::path& p) { WriteStereoCalibration(p, *calib_); });
      Rectify();
    }
    if (extrinsic_)
      meta["sonar_extrinsic"] = YamlText(out, [&](const fs::path& p) { WriteSonarExtrinsic(p, *extrinsic_); });
    w_.AddMetadata("serdp", meta);
    const bool compressed = o.images != ImageEncoding::kRaw;
    auto channel = [&](const char* type, const char* topic) {
      auto it = schema_ids_.find(type);
      if (it == schema_ids_.end())
        it = schema_ids_.emplace(type, w_.AddSchema(type, "ros2msg", SchemaText(type))).first;
      return w_.AddChannel(it->second, topic, "cdr");
    };
    if (in.cameras() > 0) {
      const char* image_type = compressed ? MessageType<CompressedImage>::kName : MessageType<Image>::kName;
      ch_.left = channel(image_type, kLeftImageTopic);
      if (in.cameras() > 1) ch_.right = channel(image_type, kRightImageTopic);
      if (calib_) {
        ch_.left_info = channel(MessageType<CameraInfo>::kName, kLeftInfoTopic);
        if (in.cameras() > 1) ch_.right_info = channel(MessageType<CameraInfo>::kName, kRightInfoTopic);
      }
    }
    if (in.has_pings()) {
      ch_.sonar = channel(MessageType<ProjectedSonarImage>::kName, kSonarImageTopic);
      ch_.raw = channel(MessageType<OculusPing>::kName, kSonarRawTopic);
    }
    if (calib_ || extrinsic_) ch_.tf = channel(MessageType<TFMessage>::kName, kTfStaticTopic);
  }

  ExportResult Run(const std::function<void(int64_t)>& progress) {
    const Timestamp from = Timestamp::FromSeconds(o_.from_s);
    const Timestamp to = o_.to_s ? Timestamp::FromSeconds(*o_.to_s) : Timestamp(INT64_MAX);
    if (o_.from_s > 0) in_.Seek(from);
    bool tf_written = false;
    while (auto s = in_.Next()) {
      const Timestamp t = std::visit([](const auto& x) { return x.t; }, *s);
      if (t < from) continue;
      if (t > to) break;
      const uint64_t stamp = static_cast<uint64_t>(epoch_ + t.ns);
      if (!tf_written && ch_.tf != 0) {  // latched: once, at the first instant
        WriteTf(stamp);
        tf_written = true;
      }
      if (auto* f = std::get_if<input::Frame>(&*s)) {
        WriteFrame(*f, stamp);
        ++res_.frames;
      } else {
        WritePing(std::get<input::Ping>(*s), stamp);
        ++res_.pings;
      }
      if (progress) progress(res_.frames);
    }
    w_.Close();
    res_.messages = static_cast<int64_t>(w_.message_count());
    res_.chunks = static_cast<int64_t>(w_.chunk_count());
    return res_;
  }

 private:
  void Rectify() {
    cv::Mat K1, K2, D1(1, 5, CV_64F), D2(1, 5, CV_64F), R, T, R1, R2, P1, P2, Q;
    cv::eigen2cv(calib_->left.K(), K1);
    cv::eigen2cv(calib_->right.K(), K2);
    for (int i = 0; i < 5; ++i) {
      D1.at<double>(i) = calib_->left.dist[static_cast<size_t>(i)];
      D2.at<double>(i) = calib_->right.dist[static_cast<size_t>(i)];
    }
    cv::eigen2cv(calib_->R, R);
    cv::eigen2cv(calib_->T, T);
    cv::stereoRectify(K1, D1, K2, D2, cv::Size(calib_->left.width, calib_->left.height), R, T, R1, R2, P1, P2, Q,
                      cv::CALIB_ZERO_DISPARITY, 0);
    cv::cv2eigen(R1, rect_[0]);
    cv::cv2eigen(R2, rect_[1]);
    cv::cv2eigen(P1, proj_[0]);
    cv::cv2eigen(P2, proj_[1]);
  }

  void Put(uint16_t channel, uint64_t stamp, const std::vector<uint8_t>& bytes) {
    w_.Write(channel, stamp, stamp, bytes);
  }

  void WriteTf(uint64_t stamp) {
    TFMessage tf;
    const Header h{Time::FromNs(static_cast<int64_t>(stamp)), kLeftFrame};
    if (calib_) {  // X_right = R X_left + T: the right camera in the left frame is (R^T, -R^T T)
      const Eigen::Matrix3d Rt = calib_->R.transpose();
      tf.transforms.push_back(MakeTransform(h, kRightFrame, Rt, -Rt * calib_->T));
    }
    if (extrinsic_) {  // X_sonar = R X_left + t, with the ROS sonar axes M: (M R)^T, -R^T t
      const Eigen::Matrix3d Rs = SonarAxesToRos() * extrinsic_->R;
      tf.transforms.push_back(
          MakeTransform(h, kSonarFrame, Rs.transpose(), -extrinsic_->R.transpose() * extrinsic_->t));
    }
    Put(ch_.tf, stamp, Serialize(tf));
  }

  std::vector<uint8_t> ImageMessage(const cv::Mat& img, const Header& h) {
    if (o_.images == ImageEncoding::kRaw) {
      Image m;
      m.header = h;
      m.height = static_cast<uint32_t>(img.rows);
      m.width = static_cast<uint32_t>(img.cols);
      const int ch = img.channels();
      const bool wide = img.depth() == CV_16U;
      if (ch == 1)
        m.encoding = wide ? "mono16" : "mono8";
      else if (ch == 3)
        m.encoding = wide ? "bgr16" : "bgr8";
      else
        throw InvalidData("image with " + std::to_string(ch) + " channels: not mono or BGR");
      m.step = static_cast<uint32_t>(img.cols * img.elemSize());
      m.data.resize(static_cast<size_t>(m.step) * m.height);
      for (int r = 0; r < img.rows; ++r)
        std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step, img.ptr(r), m.step);
      return Serialize(m);
    }
    CompressedImage m;
    m.header = h;
    const bool png = o_.images == ImageEncoding::kPng;
    m.format = png ? "png" : "jpeg";
    std::vector<int> params = png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, o_.png_level}
                                  : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, o_.jpeg_quality};
    if (!cv::imencode(png ? ".png" : ".jpg", img, m.data, params)) throw Error("image encoding failed");
    return Serialize(m);
  }

  void WriteFrame(const input::Frame& f, uint64_t stamp) {
    const Time t = Time::FromNs(static_cast<int64_t>(stamp));
    Put(ch_.left, stamp, ImageMessage(f.left, {t, kLeftFrame}));
    if (f.stereo && ch_.right) Put(ch_.right, stamp, ImageMessage(f.right, {t, kRightFrame}));
    if (calib_ && ch_.left_info) {
      Put(ch_.left_info, stamp, Serialize(ToCameraInfo(calib_->left, {t, kLeftFrame}, rect_[0], &proj_[0])));
      if (f.stereo && ch_.right_info)
        Put(ch_.right_info, stamp, Serialize(ToCameraInfo(calib_->right, {t, kRightFrame}, rect_[1], &proj_[1])));
    }
  }

  void WritePing(const input::Ping& p, uint64_t stamp) {
    const Header h{Time::FromNs(static_cast<int64_t>(stamp)), kSonarFrame};
    std::string why;
    if (auto view = p.View(&why)) {
      Put(ch_.sonar, stamp, Serialize(ToProjectedSonarImage(*view, h)));
    } else {
      ++res_.unparsed_pings;
      spdlog::debug("ping {}: {} (only on {})", p.index, why, kSonarRawTopic);
    }
    OculusPing raw;
    raw.header = h;
    raw.data = *p.bytes;
    Put(ch_.raw, stamp, Serialize(raw));
  }

  input::Input& in_;
  const ExportOptions& o_;
  McapWriter w_;
  int64_t epoch_;
  std::optional<StereoCalibration> calib_;
  std::optional<SonarExtrinsic> extrinsic_;
  Eigen::Matrix3d rect_[2] = {Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()};
  Eigen::Matrix<double, 3, 4> proj_[2];
  std::map<std::string, uint16_t> schema_ids_;
  Channels ch_;
  ExportResult res_;
};

}  // namespace

ImageEncoding ParseImageEncoding(const std::string& s) {
  if (s == "raw") return ImageEncoding::kRaw;
  if (s == "png") return ImageEncoding::kPng;
  if (s == "jpeg" || s == "jpg") return ImageEncoding::kJpeg;
  throw InvalidArgument("image encoding '" + s + "': use raw, png or jpeg");
}

void ExportOptions::Validate() const {
  SERDP_CHECK_ARG(from_s >= 0, "ExportOptions: from_s must be >= 0");
  SERDP_CHECK_ARG(!to_s || *to_s >= from_s, "ExportOptions: to_s must not be before from_s");
  SERDP_CHECK_ARG(jpeg_quality >= 1 && jpeg_quality <= 100, "ExportOptions: jpeg_quality must be in 1..100");
  SERDP_CHECK_ARG(png_level >= 0 && png_level <= 9, "ExportOptions: png_level must be in 0..9");
  mcap.Validate();
}

void ExportOptions::Describe(YamlWriter& y) const {
  y.Field("from_s", from_s);
  y.Field("to_s", to_s);
  y.Field("images", images == ImageEncoding::kRaw ? "raw" : images == ImageEncoding::kPng ? "png" : "jpeg");
  y.Field("jpeg_quality", jpeg_quality);
  y.Field("png_level", png_level);
  y.Section("mcap", mcap);
}

std::string ExportResult::ToString() const {
  std::ostringstream s;
  s << frames << " frames, " << pings << " pings, " << messages << " messages in " << chunks << " chunks";
  if (unparsed_pings) s << " (" << unparsed_pings << " pings not simple ping results: /sonar/raw only)";
  return s.str();
}

ExportResult ExportMcap(input::Input& in, const fs::path& out, const ExportOptions& options,
                        const std::function<void(int64_t)>& progress) {
  options.Validate();
  Exporter e(in, out, options);
  return e.Run(progress);
}

}  // namespace serdp::ros
