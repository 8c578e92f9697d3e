#pragma once
// A recording (anything input::Open reads) as MCAP with ROS 2 messages: the stereo images
// (sensor_msgs/Image, or CompressedImage png/jpeg), camera_info from the calibration the
// input carries, the sonar as marine_acoustic_msgs/ProjectedSonarImage plus the unmodified
// Oculus bytes (serdp_msgs/OculusPing), /tf_static from the stereo and sonar extrinsics.
// Stamps: the input's time + its wall epoch (Input::WallEpochNs), one instant per capture on
// every topic (both images and camera_infos of a pair carry the left frame's time). The MCAP
// also carries a "serdp" metadata record (wall epoch, calibration and extrinsic YAML) so serdp
// reads it back exactly. Topics and types: docs/ros.md.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "input/input.h"
#include "ros/mcap.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::ros {

enum class ImageEncoding { kRaw, kPng, kJpeg };
ImageEncoding ParseImageEncoding(const std::string& s);  // raw | png | jpeg; InvalidArgument

struct ExportOptions {
  double from_s = 0;           // input time, seconds
  std::optional<double> to_s;  // inclusive; unset = to the end
  ImageEncoding images = ImageEncoding::kRaw;
  int jpeg_quality = 95;  // 1..100
  int png_level = 1;      // 0..9
  McapWriterOptions mcap;
  void Validate() const;
  void Describe(YamlWriter& y) const;
};

struct ExportResult {
  int64_t frames = 0, pings = 0, messages = 0, chunks = 0;
  int64_t unparsed_pings = 0;  // raw only: not a simple ping result, no /sonar/image message
  std::string ToString() const;
};

// Topic names (the contract of docs/ros.md).
inline constexpr const char* kLeftImageTopic = "/stereo/left/image_raw";
inline constexpr const char* kRightImageTopic = "/stereo/right/image_raw";
inline constexpr const char* kLeftInfoTopic = "/stereo/left/camera_info";
inline constexpr const char* kRightInfoTopic = "/stereo/right/camera_info";
inline constexpr const char* kSonarImageTopic = "/sonar/image";
inline constexpr const char* kSonarRawTopic = "/sonar/raw";
inline constexpr const char* kTfStaticTopic = "/tf_static";
inline constexpr const char* kLeftFrame = "stereo_left";
inline constexpr const char* kRightFrame = "stereo_right";
inline constexpr const char* kSonarFrame = "sonar";

// Reads `in` from its start (after seeking to from_s) and writes `out`. Throws what the
// input throws, CantCreateError / WriteError for the output. `progress` (may be empty) gets
// samples done so far.
ExportResult ExportMcap(input::Input& in, const std::filesystem::path& out, const ExportOptions& options,
                        const std::function<void(int64_t)>& progress = {});

}  // namespace serdp::ros
