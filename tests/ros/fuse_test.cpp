// serdp_fuse on a ROS recording: a .mov exported to MCAP gives the .mov's fusion exactly (the
// same frames, pings and stamps, the calibration and extrinsic from the file's serdp
// metadata); without that metadata the extrinsic comes from /tf_static and the calibration
// from the camera_info topics; a python3-rosbag bag gives its data set's fusion; the missing
// parts give the .mov's error map; --export-mcap's results read by the independent reader.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "core/ply.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "input/input.h"
#include "input/ros_common.h"
#include "ros/convert.h"
#include "ros/mcap.h"
#include "ros/messages.h"
#include "ros_test_util.h"
#include "sim/dataset.h"
#include "test_util.h"
#include "test_util_sim.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

using test::JsonNumber;
using test::ReadAll;

// The occupied voxels by source: {"sonar": a, "vision": b, "both": c}.
std::vector<double> Occupied(const std::string& json) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex(R"("voxels_occupied": \{"sonar": (\d+), "vision": (\d+), "both": (\d+))")))
    return {};
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3])};
}

// A copy of `in` without some topics and with the serdp metadata reduced to `keep`.
void CopyMcap(const fs::path& in, const fs::path& out, const std::vector<std::string>& drop_topics,
              const std::vector<std::string>& keep_metadata) {
  McapReader r(in);
  McapWriter w(out);
  std::map<std::string, std::string> md;
  for (const auto& k : keep_metadata)
    if (auto it = r.metadata().at("serdp").find(k); it != r.metadata().at("serdp").end()) md[k] = it->second;
  w.AddMetadata("serdp", md);
  std::map<uint16_t, uint16_t> schema, channel;
  for (const auto& [id, s] : r.schemas()) schema[id] = w.AddSchema(s.name, s.encoding, s.data);
  for (const auto& [id, c] : r.channels())
    if (std::find(drop_topics.begin(), drop_topics.end(), c.topic) == drop_topics.end())
      channel[id] = w.AddChannel(schema.at(c.schema_id), c.topic, c.message_encoding);
  while (auto m = r.Next())
    if (channel.count(m->channel_id)) w.Write(channel.at(m->channel_id), m->log_time, m->publish_time, m->data);
  w.Close();
}

// TF -> SonarExtrinsic: directly (stereo_left -> sonar) and through a common parent
// (base_link -> stereo_left, base_link -> sonar), the ROS sonar axes undone; unconnected
// frames give none.
TEST(TfExtrinsic, DirectAndThroughACommonParent) {
  SonarExtrinsic e;  // X_sonar = R X_left + t
  e.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  e.t = {0.05, -0.12, 0.2};
  // The sonar (ROS axes) in the left frame: p_left = (M R)^T p_ros - R^T t.
  const Eigen::Matrix3d L = (SonarAxesToRos() * e.R).transpose();
  const Eigen::Vector3d l = -e.R.transpose() * e.t;
  const Header h{Time::FromNs(1), "stereo_left"};
  auto check = [&](const std::optional<SonarExtrinsic>& got, const char* what) {
    ASSERT_TRUE(got) << what;
    EXPECT_LT((got->R - e.R).norm(), 1e-12) << what;
    EXPECT_LT((got->t - e.t).norm(), 1e-12) << what;
  };
  check(input::detail::ExtrinsicFromTf({MakeTransform(h, "sonar", L, l)}, "stereo_left", "sonar"), "direct");
  // base_link -> stereo_left = B; base_link -> sonar = B * (left -> sonar).
  const Eigen::Matrix3d B = Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d b(1.0, 0.2, -0.5);
  const Header base{Time::FromNs(1), "base_link"};
  const std::vector<TransformStamped> tree = {MakeTransform(base, "sonar_link", B * L, B * l + b),
                                              MakeTransform(base, "cam_left", B, b)};
  check(input::detail::ExtrinsicFromTf(tree, "cam_left", "sonar_link"), "through base_link");
  EXPECT_FALSE(input::detail::ExtrinsicFromTf(tree, "cam_left", "sonar")) << "no such frame";
  EXPECT_FALSE(input::detail::ExtrinsicFromTf(
      {MakeTransform(base, "cam_left", B, b), MakeTransform({Time::FromNs(1), "odom"}, "sonar", L, l)}, "cam_left",
      "sonar"))
      << "two trees";
}

class Fuse : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mov_ = &test::MakeSimMov("fuse_mov", 40);
    dir_ = test::TempDir("ros_fuse");
    // The ground truth beside the .mov, on its clock: the sim's frame 0 (t = 1 s) is its t = 0.
    const fs::path data =
        test::SimDataset("ros_sim_40", [](sim::DatasetOptions& o) { o.frames = 40; });  // MakeSimMov's data set
    Trajectory gt = ReadTumTrajectory(data / "groundtruth.tum");
    for (auto& p : gt) p.t -= 1.0;
    WriteTumTrajectory(mov_->path.parent_path() / "fuse_mov.groundtruth.tum", gt);
    scene_ = test::SimDataset("ros_fuse_scene",
                              [](sim::DatasetOptions& o) {
                                o.frames = 2;
                                o.write_ply = true;
                                o.ply_spacing = 0.004;
                              }) /
             "scene.ply";
    mcap_ = dir_ / "alone" / "rec.mcap";  // no side files: everything from the MCAP itself
    fs::create_directories(mcap_.parent_path());
    std::string log;
    ASSERT_EQ(test::RunCommand(
                  Player() + " '" + mov_->path.string() + "' --export-mcap '" + mcap_.string() + "' -q 2>&1", &log),
              0)
        << log;
    WriteTumTrajectory(dir_ / "alone" / "rec.groundtruth.tum", gt);
  }
  static std::string Tool() { return (test::ToolDir() / "serdp_fuse").string(); }
  static std::string Player() { return (test::ToolDir() / "serdp_player").string(); }
  // serdp_fuse INPUT -o dir_/NAME --scene ...; its exit code, stats.json in *json.
  static int RunFuse(const fs::path& input, const std::string& name, const std::string& extra, std::string* json,
                     std::string* log) {
    const fs::path out = dir_ / name;
    const int rc = test::RunCommand(Tool() + " '" + input.string() + "' -o '" + out.string() + "' --scene '" +
                                        scene_.string() + "' -q --force" + extra + " 2>&1",
                                    log);
    if (json) *json = ReadAll(out / "stats.json");
    return rc;
  }
  static inline const test::SimMov* mov_ = nullptr;
  static inline fs::path dir_, scene_, mcap_;
};

TEST_F(Fuse, McapGivesTheMovsFusion) {
  std::string a, b, log;
  ASSERT_EQ(RunFuse(mov_->path, "mov", "", &a, &log), 0) << log;
  ASSERT_EQ(RunFuse(mcap_, "mcap", "", &b, &log), 0) << log;
  EXPECT_NE(b.find("\"input_kind\": \"mcap\""), std::string::npos) << b;
  EXPECT_NE(b.find("\"aligned_to_groundtruth\": true"), std::string::npos) << b;
  const auto oa = Occupied(a), ob = Occupied(b);
  ASSERT_EQ(oa.size(), 3u) << a;
  std::printf("serdp_fuse .mov: occupied sonar/vision/both %g/%g/%g, IoU %.4f, ATE %.4f m; .mcap: %g/%g/%g, %.4f\n",
              oa[0], oa[1], oa[2], JsonNumber(a, "iou"), JsonNumber(a, "slam_ate_m"), ob[0], ob[1], ob[2],
              JsonNumber(b, "iou"));
  EXPECT_GT(oa[0] + oa[1] + oa[2], 1000) << "something was fused";
  EXPECT_GT(JsonNumber(a, "pings_fused"), 20);
  // Identical: the same pixels (raw images), the same ping bytes (/sonar/raw), the same times
  // (stamps - the recorded epoch), the same calibration and extrinsic (serdp metadata), and the
  // SLAM runs unthreaded.
  for (const char* key : {"frames", "keyframes", "pings", "pings_fused", "depth_maps_fused", "iou", "slam_ate_m"})
    EXPECT_EQ(JsonNumber(a, key), JsonNumber(b, key)) << key;
  EXPECT_EQ(oa, ob);
  EXPECT_EQ(ReadAll(dir_ / "mov" / "occupied.ply"), ReadAll(dir_ / "mcap" / "occupied.ply"));
}

TEST_F(Fuse, ExtrinsicFromTfStaticCalibrationFromCameraInfo) {
  // Only the wall epoch left of the serdp metadata: tf_static and camera_info carry the rest.
  const fs::path dir = dir_ / "tf_in";
  fs::create_directories(dir);
  const fs::path tf = dir / "tf.mcap";
  CopyMcap(mcap_, tf, {}, {"wall_epoch_ns"});
  fs::copy_file(dir_ / "alone" / "rec.groundtruth.tum", dir / "tf.groundtruth.tum",
                fs::copy_options::overwrite_existing);
  const auto in = input::Open(tf);
  const auto e = in->Extrinsic();
  ASSERT_TRUE(e) << "from /tf_static";
  const SonarExtrinsic truth = ReadSonarExtrinsic(mov_->path.parent_path() / "fuse_mov.sonar_extrinsic.yaml");
  EXPECT_LT((e->R - truth.R).norm(), 1e-9);
  EXPECT_LT((e->t - truth.t).norm(), 1e-9);
  ASSERT_TRUE(in->Calibration()) << "from the camera_infos";

  std::string a, b, log;
  ASSERT_EQ(RunFuse(mov_->path, "mov2", "", &a, &log), 0) << log;
  ASSERT_EQ(RunFuse(tf, "tf", "", &b, &log), 0) << log;
  const auto oa = Occupied(a), ob = Occupied(b);
  ASSERT_EQ(ob.size(), 3u) << b;
  const double na = oa[0] + oa[1] + oa[2], nb = ob[0] + ob[1] + ob[2];
  std::printf("serdp_fuse .mov: occupied %g, IoU %.4f; MCAP with tf_static + camera_info only: %g, IoU %.4f\n", na,
              JsonNumber(a, "iou"), nb, JsonNumber(b, "iou"));
  // The calibration through camera_info (K, D, the rectifications and the right projection)
  // is the original to rounding, not bit for bit, so the SLAM may differ in the last digits:
  // within 2 % of the voxels and 0.01 IoU.
  EXPECT_NEAR(nb, na, 0.02 * na);
  EXPECT_NEAR(JsonNumber(b, "iou"), JsonNumber(a, "iou"), 0.01);
  EXPECT_EQ(JsonNumber(a, "pings_fused"), JsonNumber(b, "pings_fused"));
}

TEST_F(Fuse, MissingPartsAndTopics) {
  const fs::path dir = dir_ / "missing_in";
  fs::create_directories(dir);
  std::string log;
  // No extrinsic anywhere: 66 and the message of the .mov's case.
  const fs::path no_tf = dir / "no_tf.mcap";
  CopyMcap(mcap_, no_tf, {"/tf_static"}, {"wall_epoch_ns", "calibration"});
  EXPECT_EQ(RunFuse(no_tf, "no_tf", "", nullptr, &log), 66) << log;
  EXPECT_NE(log.find("no camera-to-sonar extrinsic"), std::string::npos) << log;
  // ... unless given.
  const fs::path extrinsic = mov_->path.parent_path() / "fuse_mov.sonar_extrinsic.yaml";
  EXPECT_EQ(RunFuse(no_tf, "no_tf_given", " --extrinsic '" + extrinsic.string() + "' --no-vision", nullptr, &log), 0)
      << log;
  // No sonar topic: 66, said.
  const fs::path no_sonar = dir / "no_sonar.mcap";
  CopyMcap(mcap_, no_sonar, {"/sonar/raw", "/sonar/image"}, {"wall_epoch_ns", "calibration", "sonar_extrinsic"});
  EXPECT_EQ(RunFuse(no_sonar, "no_sonar", "", nullptr, &log), 66) << log;
  EXPECT_NE(log.find("no sonar pings"), std::string::npos) << log;
  // The topic flags: a missing requested topic is 65 naming it; the other sonar topic works.
  EXPECT_EQ(RunFuse(mcap_, "bad_topic", " --sonar-topic /nope", nullptr, &log), 65) << log;
  EXPECT_NE(log.find("/nope"), std::string::npos) << log;
  std::string js;
  EXPECT_EQ(RunFuse(mcap_, "image_topic", " --sonar-topic /sonar/image --no-vision", &js, &log), 0) << log;
  EXPECT_EQ(JsonNumber(js, "pings_fused"), static_cast<double>(mov_->pings)) << js;
  EXPECT_EQ(RunFuse(mcap_, "left_topic", " --left-topic /stereo/left/camera_info", nullptr, &log), 65) << log;
}

// A ROS 1 bag written by python3-rosbag from the sim data set, with its pings on /sonar/raw
// and the extrinsic on /tf_static (tests/ros/write_bag.py --sonar), nothing beside it but the
// ground truth: serdp_fuse gives the data set's fusion.
TEST_F(Fuse, BagGivesTheDataSetsFusion) {
  const fs::path data = test::SimDataset("ros_sim_40", [](sim::DatasetOptions& o) { o.frames = 40; });
  const fs::path dir = dir_ / "bag_in", bag = dir / "rec.bag";
  fs::create_directories(dir);
  std::string log;
  const std::string cmd = std::string("/usr/bin/python3 '") + SERDP_TEST_SOURCE_DIR + "/write_bag.py' '" +
                          data.string() + "' '" + bag.string() + "' --sonar --compression lz4 2>&1";
  ASSERT_EQ(test::RunCommand(cmd, &log), 0) << cmd << "\n" << log;
  fs::copy_file(data / "groundtruth.tum", dir / "rec.groundtruth.tum", fs::copy_options::overwrite_existing);
  const auto in = input::Open(bag);
  const auto e = in->Extrinsic();
  ASSERT_TRUE(e) << "from /tf_static";
  const SonarExtrinsic truth = ReadSonarExtrinsic(data / "sonar_extrinsic.yaml");
  EXPECT_LT((e->R - truth.R).norm(), 1e-9);
  EXPECT_LT((e->t - truth.t).norm(), 1e-9);

  std::string a, b;
  ASSERT_EQ(RunFuse(data, "sim", "", &a, &log), 0) << log;
  ASSERT_EQ(RunFuse(bag, "bag", "", &b, &log), 0) << log;
  EXPECT_NE(b.find("\"input_kind\": \"bag\""), std::string::npos) << b;
  EXPECT_NE(b.find("\"aligned_to_groundtruth\": true"), std::string::npos) << b;
  const auto oa = Occupied(a), ob = Occupied(b);
  ASSERT_EQ(ob.size(), 3u) << b;
  const double na = oa[0] + oa[1] + oa[2], nb = ob[0] + ob[1] + ob[2];
  std::printf("serdp_fuse sim data set: occupied %g, IoU %.4f, ATE %.4f m; its ROS 1 bag: %g, IoU %.4f, ATE %.4f m\n",
              na, JsonNumber(a, "iou"), JsonNumber(a, "slam_ate_m"), nb, JsonNumber(b, "iou"),
              JsonNumber(b, "slam_ate_m"));
  EXPECT_GT(na, 1000);
  EXPECT_EQ(JsonNumber(a, "pings_fused"), JsonNumber(b, "pings_fused"));
  EXPECT_EQ(JsonNumber(a, "frames"), JsonNumber(b, "frames"));
  // The same pixels, pings and stamps; the calibration through camera_info and the extrinsic
  // through a quaternion are the originals to rounding: 2 % of the voxels, 0.01 IoU.
  EXPECT_NEAR(nb, na, 0.02 * na);
  EXPECT_NEAR(JsonNumber(b, "iou"), JsonNumber(a, "iou"), 0.01);
}

// --export-mcap: /fusion/occupied is occupied.ply's voxels (count, positions, source), the
// poses are the ones fused, on the recording's clock; checked by the independent reader.
TEST_F(Fuse, ExportMcapResults) {
  const fs::path results = dir_ / "results.mcap";
  std::string js, log;
  ASSERT_EQ(RunFuse(mcap_, "export", " --export-mcap '" + results.string() + "'", &js, &log), 0) << log;
  const PlyVertices ply = ReadPlyVertexTable(dir_ / "export" / "occupied.ply");
  const auto occ = Occupied(js);
  ASSERT_EQ(occ.size(), 3u);
  ASSERT_EQ(static_cast<double>(ply.size()), occ[0] + occ[1] + occ[2]);
  ASSERT_GT(ply.size(), 1000u);

  std::string error;
  const auto lines = test::RunMcapCheck(results, dir_, &error);
  ASSERT_TRUE(error.empty()) << error;
  std::map<std::string, std::vector<std::string>> channel;
  std::vector<std::string> cloud;
  for (const auto& l : lines) {
    if (l[0] == "channel") channel[l[1]] = l;
    if (l[0] == "cloud") cloud = l;
    if (l[0] == "first") {
      EXPECT_EQ(l.back(), "0") << l[1] << ": CDR bytes left over";
    }
  }
  ASSERT_EQ(channel.size(), 3u);
  for (const auto& [topic, type] :
       std::map<std::string, std::string>{{"/fusion/occupied", "sensor_msgs/msg/PointCloud2"},
                                          {"/slam/pose", "geometry_msgs/msg/PoseStamped"},
                                          {"/slam/path", "nav_msgs/msg/Path"}}) {
    ASSERT_TRUE(channel.count(topic)) << topic;
    EXPECT_EQ(channel[topic][2], type) << topic;
    EXPECT_EQ(channel[topic][4], "cdr") << topic;
    EXPECT_EQ(channel[topic][8], "1") << topic << ": full schema";
  }
  EXPECT_EQ(channel["/fusion/occupied"][5], "1");
  EXPECT_EQ(channel["/slam/path"][5], "1");
  // cloud TOPIC width height point_step row_step is_bigendian is_dense fields FILE
  ASSERT_EQ(cloud.size(), 10u);
  EXPECT_EQ(cloud[1], "/fusion/occupied");
  EXPECT_EQ(std::stoul(cloud[2]), ply.size()) << "a point per occupied voxel";
  EXPECT_EQ(cloud[3], "1");
  EXPECT_EQ(cloud[4], "16");
  EXPECT_EQ(cloud[8], "x:0:7:1,y:4:7:1,z:8:7:1,source:12:7:1") << "float32 x y z source";
  const std::string data = ReadAll(cloud[9]);
  ASSERT_EQ(data.size(), ply.size() * 16);
  const int cx = ply.Column("x"), cy = ply.Column("y"), cz = ply.Column("z"), cs = ply.Column("source");
  size_t same = 0;
  for (size_t i = 0; i < ply.size(); ++i) {
    float v[4];
    std::memcpy(v, data.data() + 16 * i, 16);
    same += v[0] == ply.At(i, cx) && v[1] == ply.At(i, cy) && v[2] == ply.At(i, cz) && v[3] == ply.At(i, cs);
  }
  EXPECT_EQ(same, ply.size()) << "occupied.ply's points and sources, in its order";

  // The poses: as many as the fused trajectory, on the recording's clock.
  const int64_t poses = std::stoll(channel["/slam/pose"][5]);
  EXPECT_GT(poses, mov_->frames / 2);
  EXPECT_LE(poses, mov_->frames);
  McapReader r(results);
  while (auto m = r.Next()) {
    if (r.channels().at(m->channel_id).topic != "/slam/path") continue;
    const auto path = Deserialize<Path>(m->data);
    ASSERT_EQ(static_cast<int64_t>(path.poses.size()), poses);
    const double t0 = static_cast<double>(path.poses.front().header.stamp.ToNs() - mov_->wall_epoch_ns) * 1e-9;
    EXPECT_NEAR(t0, 0.0, 1e-6) << "the first frame's time on the .mov's clock";
  }
  // Bad output path: 73 before any work.
  EXPECT_EQ(RunFuse(mcap_, "export2", " --export-mcap /nonexistent/dir/x.mcap", nullptr, &log), 73) << log;
}

}  // namespace
}  // namespace serdp::ros
