// A .mov exported to MCAP and read back by lsd_slam_cli gives the .mov's trajectory: in
// sequential mode the same frames, the same stamps (to 1 us) and the same poses. And
// lsd_slam_cli --export-mcap's results topics.
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include "core/trajectory.h"
#include "ros/mcap.h"
#include "ros/messages.h"
#include "ros_test_util.h"
#include "test_util.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

TEST(RoundTrip, LsdSlamOnTheMcapGivesTheMovTrajectory) {
  const auto& mov = test::MakeSimMov("roundtrip_mov", 40);
  const fs::path dir = test::TempDir("roundtrip");
  const fs::path mcap = dir / "rec.mcap";
  const std::string bin = test::ToolDir().string();
  std::string log;
  ASSERT_EQ(test::RunCommand(
                bin + "/serdp_player '" + mov.path.string() + "' --export-mcap '" + mcap.string() + "' -q 2>&1", &log),
            0)
      << log;
  const fs::path results = dir / "results.mcap";
  for (const auto& [in, out] : {std::pair{mov.path, dir / "mov"}, std::pair{mcap, dir / "mcap"}}) {
    const std::string extra = in == mcap ? " --export-mcap '" + results.string() + "'" : "";
    ASSERT_EQ(test::RunCommand(bin + "/lsd_slam_cli '" + in.string() + "' --sequential -q -o '" + out.string() + "'" +
                                   extra + " 2>&1",
                               &log),
              0)
        << in << ": " << log;
  }
  const Trajectory a = ReadTumTrajectory(dir / "mov" / "trajectory.tum");
  const Trajectory b = ReadTumTrajectory(dir / "mcap" / "trajectory.tum");
  ASSERT_GT(a.size(), static_cast<size_t>(mov.frames / 2)) << "the SLAM tracked the sequence";
  ASSERT_EQ(a.size(), b.size()) << "same frames";
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_NEAR(a[i].t, b[i].t, 1e-6) << "pose " << i;
    ASSERT_EQ(a[i].p, b[i].p) << "pose " << i << ": sequential mode is deterministic, the frames identical";
    ASSERT_EQ(a[i].q.coeffs(), b[i].q.coeffs()) << "pose " << i;
  }

  // lsd_slam_cli --export-mcap: a pose per trajectory entry on the recording's clock, the
  // path, the cloud of cloud.ply; checked by the independent reader and decoded by ours.
  std::string error;
  const auto lines = test::RunMcapCheck(results, dir, &error);
  ASSERT_TRUE(error.empty()) << error;
  const std::map<std::string, std::pair<std::string, size_t>> expect = {
      {"/slam/pose", {"geometry_msgs/msg/PoseStamped", b.size()}},
      {"/slam/path", {"nav_msgs/msg/Path", 1}},
      {"/slam/cloud", {"sensor_msgs/msg/PointCloud2", 1}}};
  for (const auto& [topic, e] : expect) {
    bool found = false;
    for (const auto& l : lines)
      if (l[0] == "channel" && l[1] == topic) {
        found = true;
        EXPECT_EQ(l[2], e.first);
        EXPECT_EQ(std::stoul(l[5]), e.second) << topic;
        EXPECT_EQ(std::stoul(l[7]), e.second) << topic << " (statistics)";
        EXPECT_EQ(l[8], "1") << topic << ": full schema";
      }
    EXPECT_TRUE(found) << topic;
  }
  McapReader r(results);
  size_t poses = 0;
  uint32_t cloud_points = 0;
  while (auto m = r.Next()) {
    const std::string& topic = r.channels().at(m->channel_id).topic;
    if (topic == "/slam/pose") {
      const auto p = Deserialize<PoseStamped>(m->data);
      ASSERT_LT(poses, b.size());
      EXPECT_NEAR(static_cast<double>(p.header.stamp.ToNs() - mov.wall_epoch_ns) * 1e-9, b[poses].t, 1e-6);
      EXPECT_NEAR(p.pose.position.x, b[poses].p.x(), 1e-6) << "trajectory.tum is rounded text";
      EXPECT_EQ(p.header.frame_id, "map");
      ++poses;
    } else if (topic == "/slam/path") {
      EXPECT_EQ(Deserialize<Path>(m->data).poses.size(), b.size());
    } else if (topic == "/slam/cloud") {
      const auto pc = Deserialize<PointCloud2>(m->data);
      cloud_points = pc.width;
      ASSERT_EQ(pc.fields.size(), 4u);
      EXPECT_EQ(pc.fields[3].name, "intensity");
      EXPECT_EQ(pc.data.size(), static_cast<size_t>(pc.width) * 16);
    }
  }
  EXPECT_EQ(poses, b.size());
  // cloud.ply's header says how many vertices it has.
  std::ifstream ply(dir / "mcap" / "cloud.ply");
  uint32_t vertices = 0;
  for (std::string line; std::getline(ply, line) && line != "end_header";)
    if (line.rfind("element vertex ", 0) == 0) vertices = static_cast<uint32_t>(std::stoul(line.substr(15)));
  EXPECT_GT(vertices, 100u);
  EXPECT_EQ(cloud_points, vertices);
}

}  // namespace
}  // namespace serdp::ros
