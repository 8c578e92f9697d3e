#pragma once
// Reconstruction results as MCAP with ROS 2 messages (docs/ros.md): /slam/pose
// (geometry_msgs/PoseStamped per frame), /slam/path (nav_msgs/Path, once at the end), and a
// point cloud (sensor_msgs/PointCloud2: float32 x y z + one float32 value per point) on a
// named topic (/slam/cloud: intensity; /fusion/occupied: source). Stamps: the trajectory's
// times (seconds, the input's clock) + the input's wall epoch.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "ros/mcap.h"

namespace serdp::ros {

struct ResultPoint {
  float x = 0, y = 0, z = 0, value = 0;
};

struct ResultsMcap {
  Trajectory trajectory;  // camera poses in `frame`
  std::vector<ResultPoint> cloud;
  std::string cloud_topic = "/slam/cloud";
  std::string value_field = "intensity";
  std::string frame = "map";
  int64_t wall_epoch_ns = 0;
};

// Throws CantCreateError / WriteError.
void WriteResultsMcap(const std::filesystem::path& out, const ResultsMcap& results,
                      const McapWriterOptions& options = {});

}  // namespace serdp::ros
