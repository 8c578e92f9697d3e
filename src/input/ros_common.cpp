#include "input/ros_common.h"

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>
#include <map>

#include "core/error.h"
#include "core/error_kinds.h"
#include "ros/convert.h"

namespace serdp::input::detail {
namespace {

using ros::MessageType;

bool EndsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

const RosChannel* Find(const std::vector<RosChannel>& channels, const std::string& topic) {
  for (const auto& c : channels)
    if (c.topic == topic) return &c;
  return nullptr;
}

// A requested topic must exist and be of a type serdp reads.
uint32_t Require(const std::vector<RosChannel>& channels, const std::string& topic, bool (*accepts)(const std::string&),
                 const char* what, const std::string& path) {
  const RosChannel* c = Find(channels, topic);
  if (!c) throw InvalidData(path + ": no topic " + topic + " (" + what + ")");
  if (!accepts(c->type) || !c->readable)
    throw InvalidData(path + ": topic " + topic + " has type '" + c->type + "'" +
                      (c->readable ? "" : " in encoding '" + c->encoding + "', which serdp does not read") +
                      ": not a " + what + " serdp reads (see docs/ros.md)");
  return c->id;
}

// The default topic of a camera: serdp's name, else one with `side` in it ending in an
// image topic name, of an image type.
std::optional<uint32_t> DefaultCamera(const std::vector<RosChannel>& channels, const std::string& serdp_name,
                                      const std::string& side) {
  if (const RosChannel* c = Find(channels, serdp_name); c && IsRosImageType(c->type) && c->readable) return c->id;
  for (const char* suffix : {"image_raw", "image_rect", "image_raw/compressed", "image_rect/compressed", "compressed"})
    for (const auto& c : channels)
      if (c.topic.find(side) != std::string::npos && EndsWith(c.topic, suffix) && IsRosImageType(c.type) && c.readable)
        return c.id;
  return std::nullopt;
}

bool IsCameraInfo(const std::string& s) { return s == MessageType<ros::CameraInfo>::kName; }

}  // namespace

bool IsRosImageType(const std::string& t) {
  return t == MessageType<ros::Image>::kName || t == MessageType<ros::CompressedImage>::kName;
}
bool IsRosSonarType(const std::string& t) {
  return t == MessageType<ros::OculusPing>::kName || t == MessageType<ros::ProjectedSonarImage>::kName;
}

RosTopicChoice ChooseRosTopics(const std::vector<RosChannel>& channels, const InputOptions& options,
                               const std::string& path) {
  RosTopicChoice r;
  const auto& t = options.topics;
  r.image[0] = !t.left.empty() ? Require(channels, t.left, IsRosImageType, "camera image", path)
                               : DefaultCamera(channels, "/stereo/left/image_raw", "left");
  r.image[1] = !t.right.empty() ? Require(channels, t.right, IsRosImageType, "camera image", path)
                                : DefaultCamera(channels, "/stereo/right/image_raw", "right");
  if (!r.image[0] && r.image[1] && t.right.empty()) r.image[1].reset();
  if (!t.sonar.empty()) {
    r.sonar = Require(channels, t.sonar, IsRosSonarType, "sonar ping", path);
  } else {
    for (const char* name : {"/sonar/raw", "/sonar/image"})
      if (const RosChannel* c = Find(channels, name); c && !r.sonar && IsRosSonarType(c->type)) r.sonar = c->id;
    for (const auto& c : channels)
      if (!r.sonar && IsRosSonarType(c.type) && c.readable) r.sonar = c.id;
  }
  if (options.frames && !r.image[0])
    throw InvalidData(path + ": no camera image topic (give --left-topic; see docs/ros.md)");
  if (options.frames && options.stereo && !r.image[1])
    throw InvalidData(path + ": needs left and right image topics, found no right one (give --right-topic)");
  auto topic_of = [&](uint32_t id) {
    for (const auto& c : channels)
      if (c.id == id) return c.topic;
    return std::string();
  };
  for (int cam = 0; cam < 2; ++cam) {
    if (!r.image[cam]) continue;
    std::string topic = topic_of(*r.image[cam]);
    if (EndsWith(topic, "/compressed")) topic = topic.substr(0, topic.size() - 11);
    topic = topic.substr(0, topic.rfind('/') + 1) + "camera_info";
    if (!t.camera_info.empty()) {
      topic = t.camera_info;
      if (cam == 1) {
        const auto p = topic.find("left");
        if (p == std::string::npos) continue;
        topic.replace(p, 4, "right");
      }
      Require(channels, topic, IsCameraInfo, "camera_info", path);
    }
    if (const RosChannel* c = Find(channels, topic); c && IsCameraInfo(c->type)) r.info[cam] = c->id;
  }
  return r;
}

cv::Mat ToImageMode(cv::Mat img, ImageMode mode) {
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256.0);
  if (mode == ImageMode::kGrey && img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  if (mode == ImageMode::kBgr && img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  return img;
}

cv::Mat DecodeRosImage(const ros::CompressedImage& m, const std::string& topic) {
  cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(m.data.size()), CV_8U, const_cast<uint8_t*>(m.data.data())),
                             cv::IMREAD_UNCHANGED);
  if (img.empty()) throw FormatError(topic + ": CompressedImage '" + m.format + "' does not decode");
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  return img;
}

cv::Mat DecodeRosImage(const ros::Image& m, const std::string& topic) {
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

std::optional<StereoCalibration> CalibrationFromCameraInfos(const ros::CameraInfo& left, const ros::CameraInfo& right) {
  StereoCalibration c;
  c.left = ros::FromCameraInfo(left);
  c.right = ros::FromCameraInfo(right);
  Eigen::Matrix3d R1, R2;
  for (int i = 0; i < 9; ++i) {
    R1(i / 3, i % 3) = left.r[static_cast<size_t>(i)];
    R2(i / 3, i % 3) = right.r[static_cast<size_t>(i)];
  }
  const double f = right.p[0];
  if (f <= 0) return std::nullopt;
  const Eigen::Vector3d t_rect(right.p[3] / f, right.p[7] / f, 0.0);
  c.R = R2.transpose() * R1;
  c.T = R2.transpose() * t_rect;
  return c;
}

std::optional<SonarExtrinsic> ExtrinsicFromTf(const std::vector<ros::TransformStamped>& transforms,
                                              const std::string& left_frame, const std::string& sonar_frame) {
  // parent_from_child of every child frame; a frame's pose in its root by walking up.
  std::map<std::string, std::pair<std::string, Eigen::Isometry3d>> up;
  for (const auto& t : transforms) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized().matrix();
    T.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
    up[t.child_frame_id] = {t.header.frame_id, T};
  }
  auto root_from = [&](std::string f, std::string* root) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (size_t hops = 0; hops <= up.size(); ++hops) {  // bounded: a cycle ends here
      auto it = up.find(f);
      if (it == up.end()) break;
      T = it->second.second * T;
      f = it->second.first;
    }
    *root = f;
    return T;
  };
  std::string root_left, root_sonar;
  const Eigen::Isometry3d w_left = root_from(left_frame, &root_left);
  const Eigen::Isometry3d w_sonar = root_from(sonar_frame, &root_sonar);
  if (root_left != root_sonar || left_frame == sonar_frame) return std::nullopt;
  // p_left = L * p_ros_sonar, p_ros_sonar = M * p_serdp_sonar; X_sonar = R X_left + t.
  const Eigen::Isometry3d left_from_sonar = w_left.inverse() * w_sonar;
  SonarExtrinsic e;
  e.R = (left_from_sonar.linear() * ros::SonarAxesToRos()).transpose();
  e.t = -e.R * left_from_sonar.translation();
  return e;
}

}  // namespace serdp::input::detail
