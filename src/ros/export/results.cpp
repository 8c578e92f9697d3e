#include "ros/export/results.h"

#include <cmath>
#include <cstring>

#include "ros/messages.h"

namespace serdp::ros {

void WriteResultsMcap(const std::filesystem::path& out, const ResultsMcap& r, const McapWriterOptions& options) {
  McapWriter w(out, options);
  auto channel = [&](const char* type, const std::string& topic) {
    return w.AddChannel(w.AddSchema(type, "ros2msg", SchemaText(type)), topic, "cdr");
  };
  const uint16_t pose_ch = channel(MessageType<PoseStamped>::kName, "/slam/pose");
  const uint16_t path_ch = channel(MessageType<Path>::kName, "/slam/path");
  const uint16_t cloud_ch = channel(MessageType<PointCloud2>::kName, r.cloud_topic);
  w.AddMetadata("serdp", {{"wall_epoch_ns", std::to_string(r.wall_epoch_ns)}});
  auto stamp_of = [&](double t) { return r.wall_epoch_ns + static_cast<int64_t>(std::llround(t * 1e9)); };
  Path path;
  path.header.frame_id = r.frame;
  int64_t last = r.wall_epoch_ns;
  for (const auto& p : r.trajectory) {
    PoseStamped m;
    last = stamp_of(p.t);
    m.header = {Time::FromNs(last), r.frame};
    m.pose.position = {p.p.x(), p.p.y(), p.p.z()};
    m.pose.orientation = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
    w.Write(pose_ch, static_cast<uint64_t>(last), static_cast<uint64_t>(last), Serialize(m));
    path.poses.push_back(m);
  }
  path.header.stamp = Time::FromNs(last);
  w.Write(path_ch, static_cast<uint64_t>(last), static_cast<uint64_t>(last), Serialize(path));
  PointCloud2 pc;
  pc.header = {Time::FromNs(last), r.frame};
  pc.width = static_cast<uint32_t>(r.cloud.size());
  pc.fields = {{"x", 0, PointField::kFloat32, 1},
               {"y", 4, PointField::kFloat32, 1},
               {"z", 8, PointField::kFloat32, 1},
               {r.value_field, 12, PointField::kFloat32, 1}};
  pc.point_step = 16;
  pc.row_step = pc.point_step * pc.width;
  pc.data.resize(static_cast<size_t>(pc.row_step));
  for (size_t i = 0; i < r.cloud.size(); ++i) {
    const float v[4] = {r.cloud[i].x, r.cloud[i].y, r.cloud[i].z, r.cloud[i].value};
    std::memcpy(pc.data.data() + 16 * i, v, 16);  // little-endian hosts (ros/cdr.cpp)
  }
  w.Write(cloud_ch, static_cast<uint64_t>(last), static_cast<uint64_t>(last), Serialize(pc));
  w.Close();
}

}  // namespace serdp::ros
