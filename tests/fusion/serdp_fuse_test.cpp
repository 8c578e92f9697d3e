// serdp_fuse on a tiny serdp_sim data set: with ground-truth poses (sonar only) and with the
// stereo SLAM's poses and the visual update; outputs, stats.json and error exit codes.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "sim/dataset.h"
#include "test_util.h"

namespace serdp::fusion {
namespace {

namespace fs = std::filesystem;

const fs::path& TinyDataset() {
  static const fs::path dir = [] {
    const fs::path d = test::TempDir("serdp_fuse_tiny_data");
    sim::DatasetOptions o;
    o.head.cameras.width = 320;
    o.head.cameras.height = 240;
    o.head.cameras.fps = 20;
    o.head.sonar.beams = 256;
    o.head.sonar_rate = 20;
    o.frames = 60;
    o.write_depth = false;
    o.ply_spacing = 0.004;
    o.quiet = true;
    sim::WriteDataset(o, d);
    return d;
  }();
  return dir;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

double JsonNumber(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": ([-0-9.eE+]+)"))) return NAN;
  return std::stod(m[1]);
}

std::string Tool() { return (test::ToolDir() / "serdp_fuse").string(); }

size_t PlyVertexCount(const fs::path& p) {
  std::smatch m;
  const std::string head = ReadAll(p).substr(0, 400);
  if (!std::regex_search(head, m, std::regex("element vertex ([0-9]+)"))) return 0;
  return std::stoul(m[1]);
}

TEST(SerdpFuse, GroundTruthPosesSonarOnly) {
  const fs::path out = test::TempDir("serdp_fuse_gt");
  const std::string cmd = Tool() + " " + TinyDataset().string() + " -o " + out.string() + " --poses " +
                          (TinyDataset() / "groundtruth.tum").string() + " --no-vision";
  std::string so;
  ASSERT_EQ(test::RunCommand(cmd, &so), 0) << cmd << "\n" << so;
  for (const char* f : {"occupied.ply", "mesh.ply", "stats.json"}) ASSERT_TRUE(fs::exists(out / f)) << f;
  const std::string js = ReadAll(out / "stats.json");
  const double pings = JsonNumber(js, "pings");
  EXPECT_GE(pings, 55);  // 20 Hz over the 3 s of frames
  EXPECT_EQ(JsonNumber(js, "pings_fused"), pings);
  EXPECT_EQ(JsonNumber(js, "depth_maps_fused"), 0);
  EXPECT_GT(JsonNumber(js, "memory_bytes"), 0);
  EXPECT_GT(PlyVertexCount(out / "occupied.ply"), 1000u);
  EXPECT_GT(PlyVertexCount(out / "mesh.ply"), 1000u);
  const double iou = JsonNumber(js, "iou");
  std::printf("serdp_fuse GT poses, sonar only: scene IoU %.3f\n", iou);
  // Measured 0.148: 3 s of the orbit, every surface in the volume (floor, fiducial, wall).
  EXPECT_GT(iou, 0.12);
}

TEST(SerdpFuse, StereoSlamPosesWithVision) {
  const fs::path out = test::TempDir("serdp_fuse_slam");
  const std::string cmd = Tool() + " " + TinyDataset().string() + " -o " + out.string();
  std::string so;
  ASSERT_EQ(test::RunCommand(cmd, &so), 0) << cmd << "\n" << so;
  const std::string js = ReadAll(out / "stats.json");
  EXPECT_NE(js.find("\"pose_source\": \"stereo_slam\""), std::string::npos) << js;
  EXPECT_GT(JsonNumber(js, "depth_maps_fused"), 0);
  EXPECT_GT(JsonNumber(js, "pings_fused"), 50);
  const double ate = JsonNumber(js, "slam_ate_m"), iou = JsonNumber(js, "iou");
  std::printf("serdp_fuse SLAM poses + vision: ATE %.4f m, scene IoU %.3f\n", ate, iou);
  // Measured: ATE 0.9 mm, scene IoU 0.253 (sonar + keyframe stereo depth; 0.186 before the isolation and
  // camera-water rules of docs/fusion.md).
  EXPECT_LT(ate, 0.02);
  EXPECT_GT(iou, 0.22);
}

TEST(SerdpFuse, Errors) {
  std::string o;
  const std::string out = (test::TempDir("serdp_fuse_err") / "x").string();
  EXPECT_EQ(test::RunCommand(Tool() + " /nonexistent/data -o " + out, &o), 66);
  EXPECT_EQ(test::RunCommand(Tool() + " --bogus", &o), 2);
  EXPECT_EQ(test::RunCommand(Tool() + " " + TinyDataset().string(), &o), 2);  // no -o
  EXPECT_EQ(test::RunCommand(Tool() + " " + TinyDataset().string() + " -o " + out + " --bounds 1,2,3", &o), 2);
  EXPECT_EQ(
      test::RunCommand(Tool() + " " + TinyDataset().string() + " -o " + out + " --extrinsic /nonexistent.yaml", &o),
      66);
  // A folder that is not a data set.
  EXPECT_EQ(test::RunCommand(Tool() + " " + test::TempDir("serdp_fuse_empty").string() + " -o " + out, &o), 66);
}

}  // namespace
}  // namespace serdp::fusion
