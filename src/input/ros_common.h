#pragma once
// What the ROS recording kinds (mcap, bag) share: choosing the topics (the requested ones,
// else the defaults of docs/ros.md), decoding sensor_msgs images, the stereo calibration
// from two camera_infos. Types are named in the ROS 2 form ("sensor_msgs/msg/Image").
#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

#include "core/calibration_io.h"
#include "input/input.h"
#include "ros/messages.h"

namespace serdp::input::detail {

struct RosChannel {
  uint32_t id = 0;
  std::string topic, type;
  bool readable = true;  // in an encoding serdp reads (MCAP: cdr)
  std::string encoding;  // the message encoding, for the error when not readable
};

struct RosTopicChoice {
  std::optional<uint32_t> image[2], info[2], sonar;
};

bool IsRosImageType(const std::string& type);
bool IsRosSonarType(const std::string& type);

// The requested topics (InvalidData when missing or of a type serdp does not read), else
// the defaults; InvalidData when the options need cameras the recording does not have.
RosTopicChoice ChooseRosTopics(const std::vector<RosChannel>& channels, const InputOptions& options,
                               const std::string& path);

// 16-bit scaled to 8-bit, then grey / BGR as the mode asks.
cv::Mat ToImageMode(cv::Mat img, ImageMode mode);
cv::Mat DecodeRosImage(const ros::Image& m, const std::string& topic);
cv::Mat DecodeRosImage(const ros::CompressedImage& m, const std::string& topic);

// X_right = R X_left + T from the two camera_infos' rectifications and the right
// projection (P2 = [f 0 cx Tx; ...], Tx = -f B).
std::optional<StereoCalibration> CalibrationFromCameraInfos(const ros::CameraInfo& left, const ros::CameraInfo& right);

// The camera -> sonar extrinsic from TF transforms (tf_static): the sonar frame (ROS sonar
// axes, ros/convert.h) in the left camera's frame, directly or through a common parent
// (base_link -> camera, base_link -> sonar); nullopt when the frames are not connected.
std::optional<SonarExtrinsic> ExtrinsicFromTf(const std::vector<ros::TransformStamped>& transforms,
                                              const std::string& left_frame, const std::string& sonar_frame);

// What a recording's first messages say about its frames: the TF transforms of its
// tf_static topic and the frame_ids of the first left image and sonar message.
struct RosFrames {
  std::vector<ros::TransformStamped> tf;
  std::string left = "stereo_left", sonar = "sonar";  // serdp's names until a message says otherwise
  bool have_left = false, have_sonar = false, have_tf = false;
  bool Done() const { return have_left && have_sonar && have_tf; }
};

}  // namespace serdp::input::detail
