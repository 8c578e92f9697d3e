#pragma once
// The ROS 2 messages serdp writes and reads, their CDR serialization (ros/cdr.h) and their
// full `ros2msg` schema texts (the definition, then each dependency after a line of 80 '='
// and "MSG: pkg/Type", as rosbag2 stores them). Field layouts follow the published message
// definitions: builtin_interfaces, std_msgs, sensor_msgs, geometry_msgs, nav_msgs, tf2_msgs
// (ros2/common_interfaces, ros2/geometry2) and marine_acoustic_msgs (apl-ocean-engineering/
// marine_msgs); serdp_msgs/msg/OculusPing is ours (header + the unmodified Oculus message).
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace serdp::ros {

struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  static Time FromNs(int64_t ns);
  int64_t ToNs() const { return int64_t{sec} * 1'000'000'000 + nanosec; }
};

struct Header {
  Time stamp;
  std::string frame_id;
};

struct Image {  // sensor_msgs/msg/Image
  Header header;
  uint32_t height = 0, width = 0;
  std::string encoding;  // mono8, mono16, bgr8, rgb8, ...
  uint8_t is_bigendian = 0;
  uint32_t step = 0;
  std::vector<uint8_t> data;
};

struct CompressedImage {  // sensor_msgs/msg/CompressedImage
  Header header;
  std::string format;  // "png", "jpeg" (or image_transport's "bgr8; png compressed bgr8")
  std::vector<uint8_t> data;
};

struct RegionOfInterest {
  uint32_t x_offset = 0, y_offset = 0, height = 0, width = 0;
  bool do_rectify = false;
};

struct CameraInfo {  // sensor_msgs/msg/CameraInfo
  Header header;
  uint32_t height = 0, width = 0;
  std::string distortion_model;  // "plumb_bob": d = k1 k2 t1 t2 k3
  std::vector<double> d;
  std::array<double, 9> k{}, r{};
  std::array<double, 12> p{};
  uint32_t binning_x = 0, binning_y = 0;
  RegionOfInterest roi;
};

struct Vector3 {
  double x = 0, y = 0, z = 0;
};
struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};

struct TransformStamped {  // geometry_msgs/msg/TransformStamped
  Header header;
  std::string child_frame_id;
  Vector3 translation;
  Quaternion rotation;
};

struct TFMessage {  // tf2_msgs/msg/TFMessage
  std::vector<TransformStamped> transforms;
};

struct PingInfo {                        // marine_acoustic_msgs/msg/PingInfo
  float frequency = 0, sound_speed = 0;  // Hz, m/s
  std::vector<float> tx_beamwidths, rx_beamwidths;
};

struct SonarImageData {  // marine_acoustic_msgs/msg/SonarImageData
  enum Dtype : uint32_t { kUint8 = 0, kInt8, kUint16, kInt16, kUint32, kInt32, kUint64, kInt64, kFloat32, kFloat64 };
  bool is_bigendian = false;
  uint32_t dtype = kUint8;
  uint32_t beam_count = 0;
  std::vector<uint8_t> data;  // range-major: all beams of range 0, then range 1, ...
};

struct ProjectedSonarImage {  // marine_acoustic_msgs/msg/ProjectedSonarImage
  Header header;
  PingInfo ping_info;
  std::vector<Vector3> beam_directions;  // unit vectors, x forward, y starboard, z down
  std::vector<float> ranges;             // centre of each range bin, metres
  SonarImageData image;
};

struct OculusPing {  // serdp_msgs/msg/OculusPing
  Header header;
  std::vector<uint8_t> data;  // the Oculus message as received (header + payload)
};

struct Pose {
  Vector3 position;
  Quaternion orientation;
};

struct PoseStamped {  // geometry_msgs/msg/PoseStamped
  Header header;
  Pose pose;
};

struct Path {  // nav_msgs/msg/Path
  Header header;
  std::vector<PoseStamped> poses;
};

struct PointField {
  enum : uint8_t { kInt8 = 1, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;
  uint32_t count = 1;
};

struct PointCloud2 {  // sensor_msgs/msg/PointCloud2
  Header header;
  uint32_t height = 1, width = 0;
  std::vector<PointField> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0, row_step = 0;
  std::vector<uint8_t> data;
  bool is_dense = true;
};

// The schema name ("sensor_msgs/msg/Image") and its full ros2msg text.
template <class T>
struct MessageType;
#define SERDP_ROS_MESSAGE(T, NAME)             \
  template <>                                  \
  struct MessageType<T> {                      \
    static constexpr const char* kName = NAME; \
  };                                           \
  std::vector<uint8_t> Serialize(const T& m);  \
  void Deserialize(std::span<const uint8_t> b, T& m);
SERDP_ROS_MESSAGE(Image, "sensor_msgs/msg/Image")
SERDP_ROS_MESSAGE(CompressedImage, "sensor_msgs/msg/CompressedImage")
SERDP_ROS_MESSAGE(CameraInfo, "sensor_msgs/msg/CameraInfo")
SERDP_ROS_MESSAGE(TFMessage, "tf2_msgs/msg/TFMessage")
SERDP_ROS_MESSAGE(ProjectedSonarImage, "marine_acoustic_msgs/msg/ProjectedSonarImage")
SERDP_ROS_MESSAGE(OculusPing, "serdp_msgs/msg/OculusPing")
SERDP_ROS_MESSAGE(PoseStamped, "geometry_msgs/msg/PoseStamped")
SERDP_ROS_MESSAGE(Path, "nav_msgs/msg/Path")
SERDP_ROS_MESSAGE(PointCloud2, "sensor_msgs/msg/PointCloud2")
#undef SERDP_ROS_MESSAGE

template <class T>
T Deserialize(std::span<const uint8_t> b) {
  T m;
  Deserialize(b, m);
  return m;
}

// Full ros2msg text for a schema name ("sensor_msgs/msg/Image" or "sensor_msgs/Image");
// empty when serdp does not know the type.
std::string SchemaText(const std::string& name);
// "sensor_msgs/msg/Image" -> "sensor_msgs/Image" (the ROS 1 / short form), unchanged otherwise.
std::string ShortTypeName(const std::string& name);
// The header stamp of a CDR message that starts with std_msgs/Header (all above but
// TFMessage). Throws FormatError when too short.
Time StampOf(std::span<const uint8_t> cdr);
// The whole std_msgs/Header of such a message (stamp and frame_id).
Header HeaderOf(std::span<const uint8_t> cdr);

}  // namespace serdp::ros
