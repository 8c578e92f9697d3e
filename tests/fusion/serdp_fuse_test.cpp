// serdp_fuse on a tiny serdp_sim data set: with ground-truth poses (sonar only) and with the
// stereo SLAM's poses and the visual update; outputs, stats.json and error exit codes.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "sim/dataset.h"
#include "test_util_sim.h"

namespace serdp::fusion {
namespace {

namespace fs = std::filesystem;

const fs::path& TinyDataset() {
  return test::SimDataset("serdp_fuse_tiny_data", [](sim::DatasetOptions& o) {
    o.write_ply = true;
    o.ply_spacing = 0.004;
  });
}

using test::JsonNumber;
using test::ReadAll;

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
  for (const char* f : {"occupied.ply", "mesh.ply", "stats.json", "options.yaml"})
    ASSERT_TRUE(fs::exists(out / f)) << f;
  const std::string yaml = ReadAll(out / "options.yaml");  // the options it ran with
  EXPECT_NE(yaml.find("\nvision: false\nsonar: true\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\ngrid:\n  voxel_size: "), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\nacoustic:\n  min_range: 0.15\n"), std::string::npos) << yaml;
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
  // Measured 0.142 (0.148 before the sonar's own shadow): 3 s of the orbit, every surface in the volume (floor,
  // fiducial, wall).
  EXPECT_GT(iou, 0.12);
}

// Optics lost for good half-way (the pose track stops): by default the later pings have no pose
// and are counted; with --max-pose-gap the sonar keeps mapping from the last good pose.
TEST(SerdpFuse, LastGoodPoseKeepsTheSonarMapping) {
  const fs::path dir = test::TempDir("serdp_fuse_lost");
  std::ifstream in(TinyDataset() / "groundtruth.tum");
  std::ofstream half(dir / "half.tum");
  std::string line;
  for (int n = 0; std::getline(in, line);)
    if (line.empty() || line[0] == '#' || n++ < 30) half << line << "\n";
  half.close();
  auto run = [&](const std::string& extra) {
    const fs::path out = dir / "out";
    // Both runs write into the same folder: --force (the second would be refused otherwise).
    const std::string cmd = Tool() + " " + TinyDataset().string() + " -o " + out.string() +
                            " --force --no-vision --poses " + (dir / "half.tum").string() + extra;
    std::string o;
    EXPECT_EQ(test::RunCommand(cmd, &o), 0) << cmd << "\n" << o;
    return ReadAll(out / "stats.json");
  };
  const std::string strict = run(""), held = run(" --max-pose-gap 1e9");
  const double pings = JsonNumber(strict, "pings");
  EXPECT_GT(JsonNumber(strict, "pings_without_pose"), pings / 3);  // the last ~half, past 0.2 s
  EXPECT_EQ(JsonNumber(strict, "pings_fused") + JsonNumber(strict, "pings_without_pose"), pings);
  EXPECT_EQ(JsonNumber(held, "pings_without_pose"), 0);
  EXPECT_EQ(JsonNumber(held, "pings_fused"), pings);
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
  // Measured: ATE 0.8 mm, scene IoU 0.639 with the sonar's own shadow (0.515 before it: sonar +
  // the SLAM's keyframe depth maps + the acoustic shadow; 0.361 without the shadow, 0.253 with the stereo measurement
  // at the keyframes, 0.186 before the isolation and camera-water rules of docs/fusion.md).
  EXPECT_LT(ate, 0.02);
  EXPECT_GT(iou, 0.45);
}

// The recorder's own output with its default flags: serdp_recorder --sim (simulated tank, sonar
// rendered from the same tank by the Oculus simulator over loopback at the default ping rate)
// records 6 s into a .mov with its side files; serdp_fuse reads it with no --bounds (the working
// volume comes from the poses and the sonar's reach) and is scored against the tank (--scene).
// The recording is real-time: under load it holds fewer frames and pings, so the checks are on
// what it holds (its summary), not on a wall-clock rate.
TEST(SerdpFuse, RecorderMovStereoSlamAndSonar) {
  const fs::path dir = test::TempDir("serdp_fuse_mov");
  const fs::path mov = dir / "rec.mov", scene = TinyDataset() / "scene.ply";
  std::string so;
  const std::string rec = (test::ToolDir() / "serdp_recorder").string() +
                          " --sim --stereo --sonar auto --sim-trajectory orbit --duration 6 --size 320x240 --fps 10 -q"
                          " -o " +
                          mov.string();
  ASSERT_EQ(test::RunCommand(rec, &so), 0) << rec << "\n" << so;
  const double recorded = JsonNumber(so, "pings");
  std::printf("recorder --sim: %g pings in 6 s (%g received)\n", recorded, JsonNumber(so, "pings_received"));
  // Some pings at all (the default rate is 10 Hz; even a loaded machine renders a few per second).
  ASSERT_GE(recorded, 6) << so;
  std::string fused_log;
  auto fuse = [&](const std::string& name, const std::string& extra, std::string* log = nullptr) {
    const fs::path out = dir / name;
    const std::string cmd = Tool() + " " + mov.string() + " -o " + out.string() + " --scene " + scene.string() + extra;
    std::string o;
    EXPECT_EQ(test::RunCommand(cmd, &o), 0) << cmd << "\n" << o;
    if (log) *log = o;
    return ReadAll(out / "stats.json");
  };
  const std::string fused = fuse("fused", "", &fused_log), vision = fuse("vision", " --no-sonar"),
                    sonar = fuse("sonar", " --no-vision");
  EXPECT_NE(fused.find("\"input_kind\": \"mov\""), std::string::npos) << fused;
  EXPECT_NE(fused.find("\"pose_source\": \"stereo_slam\""), std::string::npos);
  EXPECT_NE(fused.find("\"aligned_to_groundtruth\": true"), std::string::npos);  // rec.groundtruth.tum
  // The working volume was chosen automatically, said in stats.json and on stderr.
  EXPECT_NE(fused.find("\"bounds_source\": \"auto\""), std::string::npos) << fused;
  EXPECT_GT(JsonNumber(fused, "bounds_reach_m"), 0.5);
  EXPECT_NE(fused_log.find("working volume (auto)"), std::string::npos) << fused_log;
  EXPECT_NE(fused_log.find("\nbounds ["), std::string::npos) << fused_log;
  // Every recorded ping is fused.
  EXPECT_EQ(JsonNumber(fused, "pings"), recorded);
  EXPECT_EQ(JsonNumber(fused, "pings_fused"), recorded);
  EXPECT_EQ(JsonNumber(fused, "pings_without_pose"), 0);
  EXPECT_GT(JsonNumber(fused, "depth_maps_fused"), 3);
  EXPECT_EQ(JsonNumber(vision, "pings_fused"), 0);
  EXPECT_EQ(JsonNumber(sonar, "depth_maps_fused"), 0);
  const double ate = JsonNumber(fused, "slam_ate_m");
  std::printf(
      "serdp_fuse on a recorder .mov: ATE %.4f m; scene IoU / precision / recall: fused %.3f / %.3f / %.3f, "
      "vision %.3f / %.3f / %.3f, sonar %.3f / %.3f / %.3f\n",
      ate, JsonNumber(fused, "iou"), JsonNumber(fused, "precision"), JsonNumber(fused, "recall"),
      JsonNumber(vision, "iou"), JsonNumber(vision, "precision"), JsonNumber(vision, "recall"),
      JsonNumber(sonar, "iou"), JsonNumber(sonar, "precision"), JsonNumber(sonar, "recall"));
  // Measured (default flags, load ~10 on 2 cores): 60 pings in 6 s (the configured 10 Hz), ATE
  // 4.9 mm; fused 0.622 / 0.839 / 0.653, vision 0.629 / 0.887 / 0.634, sonar 0.187 / 0.261 /
  // 0.299 (before the sonar's own shadow: fused 0.596 / 0.782 / 0.662). Before the renderer's speed-up, under the same
  // load, 13-29 pings were recorded and the recall gain shrank to +0.001. Sixth pass, with the
  // echo plane (AcousticOptions::echo_plane): ATE 3.1 mm, fused 0.658 / 0.851 / 0.696, vision
  // 0.640 / 0.856 / 0.674, sonar 0.427 / 0.705 / 0.371 (another recording: fused 0.658 / 0.852 /
  // 0.696, vision 0.637 / 0.856 / 0.671, sonar 0.429 / 0.708 / 0.373): fused above vision scene-wide (the #20
  // recorder row; the 8 s recording of docs/fusion.md: 0.726 vs 0.706).
  EXPECT_LT(ate, 0.02);
  EXPECT_GT(JsonNumber(fused, "recall"), JsonNumber(vision, "recall") + 0.01);
  EXPECT_GE(JsonNumber(fused, "iou"), JsonNumber(vision, "iou"));
  EXPECT_GT(JsonNumber(fused, "iou"), JsonNumber(sonar, "iou") + 0.2);
  EXPECT_GT(JsonNumber(fused, "precision"), JsonNumber(sonar, "precision") + 0.1);
}

// Issue 20's half-orbit row, as docs/fusion.md measures it: serdp_sim renders half an orbit of
// the tank (the cameras see one side of each object), serdp_fuse fuses it with the stereo SLAM's
// poses and keyframe maps, and the whole scene (automatic working volume) is scored against
// scene.ply, fused against vision alone (--no-sonar) on the same input.
TEST(SerdpFuse, HalfOrbitFusedAboveVisionByTheIssuesMargin) {
  const fs::path dir = test::TempDir("serdp_fuse_half_orbit");
  const fs::path data = dir / "half";
  std::string so;
  const std::string sim = (test::ToolDir() / "serdp_sim").string() +
                          " --scene tank --trajectory orbit --orbit-deg 180 --frames 96 --fps 8 --size 320x240"
                          " --sonar-rate 8 --beams 256 --turbidity 0 --seed 1 -q -o " +
                          data.string();
  ASSERT_EQ(test::RunCommand(sim, &so), 0) << sim << "\n" << so;
  auto fuse = [&](const std::string& name, const std::string& extra) {
    const fs::path out = dir / name;
    const std::string cmd = Tool() + " " + data.string() + " -q -o " + out.string() + extra;
    std::string o;
    EXPECT_EQ(test::RunCommand(cmd, &o), 0) << cmd << "\n" << o;
    return ReadAll(out / "stats.json");
  };
  const std::string fused = fuse("fused", ""), vision = fuse("vision", " --no-sonar");
  const double f = JsonNumber(fused, "iou"), v = JsonNumber(vision, "iou");
  std::printf(
      "half orbit, whole scene: fused %.4f (P %.3f R %.3f), vision %.4f (P %.3f R %.3f), fused - vision %+.4f\n", f,
      JsonNumber(fused, "precision"), JsonNumber(fused, "recall"), v, JsonNumber(vision, "precision"),
      JsonNumber(vision, "recall"), f - v);
  // Measured (eighth pass): fused 0.7762, vision 0.7226 (+0.054; noise seeds 2 and 3: +0.055,
  // +0.056). Seventh pass 0.7521 (+0.029): the lone camera hits under the floor were kept.
  EXPECT_GE(f, v + 0.05);
  EXPECT_EQ(JsonNumber(fused, "pings_fused"), 96);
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
  EXPECT_EQ(test::RunCommand(Tool() + " " + TinyDataset().string() + " -o " + out + " --scene /nonexistent.ply", &o),
            66);
  EXPECT_EQ(test::RunCommand(Tool() + " " + TinyDataset().string() + " -o " + out + " --no-vision --no-sonar", &o), 2);
  EXPECT_EQ(test::RunCommand(Tool() + " " + TinyDataset().string() + " -o " + out + " --max-pose-gap -1", &o), 2);
  // A folder that is not a data set.
  EXPECT_EQ(test::RunCommand(Tool() + " " + test::TempDir("serdp_fuse_empty").string() + " -o " + out, &o), 66);
}

}  // namespace
}  // namespace serdp::fusion
