// Data-set writer and the serdp_sim tool: layout, ground truth consistency, determinism.
#include "sim/dataset.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "oculus/ping.h"
#include "sim/sensor_head.h"
#include "test_util.h"

namespace serdp::sim {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

SensorHeadOptions Small() {
  SensorHeadOptions o;
  o.cameras.width = 160;
  o.cameras.height = 120;
  o.scene.tank.texture_resolution = 0.004;
  o.sonar.beams = 256;
  o.sonar.max_range = 1.5;
  o.sonar_rate = 10;
  o.gantry.duration = 0.5;
  return o;
}

TEST(SimDataset, SameSeedSameBytesDifferentSeedDifferentBytes) {
  ManualClock clock(Timestamp(0));
  SensorHeadOptions o = Small();
  o.seed = 5;
  SensorHead a(o, clock, Timestamp(0)), b(o, clock, Timestamp(0));
  o.seed = 6;
  SensorHead c(o, clock, Timestamp(0));
  for (int k = 0; k < 3; ++k) {
    const StereoFrame fa = a.NextStereoFrame(), fb = b.NextStereoFrame(), fc = c.NextStereoFrame();
    EXPECT_EQ(cv::norm(fa.left, fb.left, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(fa.right, fb.right, cv::NORM_INF), 0);
    EXPECT_GT(cv::norm(fa.left, fc.left, cv::NORM_L1), 0);
  }
  const oculus::FireConfig cfg = FireConfigFor(o.sonar);
  const Timestamp t(123'000'000);
  EXPECT_EQ(a.RenderPingMessage(t, cfg), b.RenderPingMessage(t, cfg));
  EXPECT_NE(a.RenderPingMessage(t, cfg), c.RenderPingMessage(t, cfg));
  // Sequential and parallel rendering agree bit for bit.
  SensorHeadOptions seq = Small();
  seq.seed = 5;
  seq.parallel = false;
  SensorHead s(seq, clock, Timestamp(0));
  SensorHead p(Small(), clock, Timestamp(0));
  (void)p;
  EXPECT_EQ(cv::norm(s.RenderStereo(2).left, a.RenderStereo(2).left, cv::NORM_INF), 0);
}

// The PNG writer pool reports a failed write (it used to swallow cv::Exception): a folder sits
// where the first left image goes.
TEST(SimDataset, AFailedImageWriteIsAnIoError) {
  const fs::path dir = test::TempDir();
  DatasetOptions o;
  o.head = Small();
  o.frames = 3;
  o.write_depth = false;
  o.write_ply = false;
  o.quiet = true;
  fs::create_directories(dir / "mav0" / "cam0" / "data" / (std::to_string(o.start.ns) + ".png"));
  EXPECT_THROW(WriteDataset(o, dir), IoError);
}

TEST(SimDataset, NextDeliversFramesAndPingsInTimeOrder) {
  ManualClock clock(Timestamp(0));
  SensorHeadOptions o = Small();
  o.cameras.fps = 20;
  o.sonar_rate = 7;
  SensorHead head(o, clock, Timestamp(1000));
  Timestamp last(0);
  int frames = 0, pings = 0;
  for (int i = 0; i < 30; ++i) {
    const SensorSample s = head.Next();
    const Timestamp t = std::visit([](const auto& v) { return v.t; }, s);
    EXPECT_GE(t, last);
    last = t;
    if (std::holds_alternative<StereoFrame>(s)) {
      ++frames;
    } else {
      const auto& p = std::get<SonarFrame>(s);
      // The ping pose is the camera pose at the ping time composed with the extrinsic.
      const Eigen::Isometry3d cam = head.WorldFromLeft(p.t);
      const Eigen::Vector3d x_s(0.1, 0.2, 0.9);
      const Eigen::Vector3d via_ext = cam * head.extrinsic().ToCamera(x_s);
      EXPECT_LT((p.world_from_sonar * x_s - via_ext).norm(), 1e-12);
      ++pings;
    }
  }
  EXPECT_EQ(frames + pings, 30);
  EXPECT_NEAR(static_cast<double>(frames) / pings, 20.0 / 7.0, 0.6);
}

TEST(SimDataset, ToolWritesEurocLayoutDeterministically) {
  const fs::path tool = test::ToolDir() / "serdp_sim";
  ASSERT_TRUE(fs::exists(tool)) << tool;
  const fs::path d1 = test::TempDir("run1"), d2 = test::TempDir("run2");
  const std::string args =
      " --scene tank --trajectory orbit --frames 4 --fps 10 --size 160x120 --sonar-rate 5 "
      "--turbidity 0.2 --seed 3 -q -o ";
  std::string out;
  ASSERT_EQ(test::RunCommand(tool.string() + args + d1.string(), &out), 0) << out;
  ASSERT_EQ(test::RunCommand(tool.string() + args + d2.string(), &out), 0) << out;
  for (const char* f : {"mav0/cam0/data.csv", "mav0/cam1/data.csv", "mav0/cam0/sensor.yaml", "mav0/cam1/sensor.yaml",
                        "sonar/pings.raw", "sonar/pings.csv", "groundtruth.tum", "calibration.yaml",
                        "sonar_extrinsic.yaml", "scene.ply", "mav0/depth0/data.csv"}) {
    ASSERT_TRUE(fs::exists(d1 / f)) << f;
    EXPECT_EQ(Slurp(d1 / f), Slurp(d2 / f)) << f << " differs between identical runs";
  }
  // Frames: 4 PNG pairs named by timestamp, the same in data.csv and groundtruth.tum.
  const Trajectory gt = ReadTumTrajectory(d1 / "groundtruth.tum");
  ASSERT_EQ(gt.size(), 4u);
  std::ifstream csv(d1 / "mav0/cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(std::getline(csv, line));
    const int64_t ns = std::stoll(line.substr(0, line.find(',')));
    EXPECT_NEAR(gt[k].t, ns * 1e-9, 1e-9);
    const cv::Mat a =
        cv::imread((d1 / "mav0/cam0/data" / (std::to_string(ns) + ".png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat b =
        cv::imread((d2 / "mav0/cam0/data" / (std::to_string(ns) + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(a.cols, 160);
    ASSERT_EQ(a.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
    const cv::Mat depth =
        cv::imread((d1 / "mav0/depth0/data" / (std::to_string(ns) + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_16UC1);
    double mn, mx;
    cv::minMaxLoc(depth, &mn, &mx);
    EXPECT_GT(mn, 0.2 * 10000);  // tank surfaces between 0.2 and 3 m
    EXPECT_LT(mx, 3.0 * 10000);
  }
  // Pings: 2 in 0.4 s at 5 Hz, valid Oculus messages at the offsets listed.
  const std::string raw = Slurp(d1 / "sonar/pings.raw");
  std::ifstream pc(d1 / "sonar/pings.csv");
  std::getline(pc, line);
  int n = 0;
  while (std::getline(pc, line)) {
    std::stringstream ss(line);
    std::string id, ts, off, size;
    std::getline(ss, id, ',');
    std::getline(ss, ts, ',');
    std::getline(ss, off, ',');
    std::getline(ss, size, ',');
    const auto* p = reinterpret_cast<const uint8_t*>(raw.data()) + std::stoull(off);
    oculus::Bytes msg(p, p + std::stoull(size));
    EXPECT_EQ(oculus::ValidatePing(msg), "");
    ++n;
  }
  EXPECT_EQ(n, 2);
  const StereoCalibration calib = ReadStereoCalibration(d1 / "calibration.yaml");
  EXPECT_EQ(calib.left.width, 160);
  EXPECT_NEAR(calib.Baseline(), 0.15, 1e-12);
  const SonarExtrinsic e = ReadSonarExtrinsic(d1 / "sonar_extrinsic.yaml");
  EXPECT_LT((e.R - DefaultSonarExtrinsic().R).norm(), 1e-9);
}

TEST(SimDataset, ToolRejectsBadArguments) {
  const std::string tool = (test::ToolDir() / "serdp_sim").string();
  const std::string dir = test::TempDir("bad").string();
  EXPECT_EQ(test::RunCommand(tool + " --size 640by480 -o " + dir), 2);
  EXPECT_EQ(test::RunCommand(tool + " --frames 0 -o " + dir), 2);
  EXPECT_EQ(test::RunCommand(tool + " --frames 2"), 2);  // no output directory
  EXPECT_EQ(test::RunCommand(tool + " --scene /nonexistent.yaml -o " + dir), 66);
  EXPECT_EQ(test::RunCommand(tool + " --trajectory /nonexistent.tum -o " + dir), 66);
  const fs::path bad = test::TempDir("badscene") / "scene.yaml";
  std::ofstream(bad) << "%YAML:1.0\nobjects:\n  - { type: teapot }\n";
  EXPECT_EQ(test::RunCommand(tool + " --scene " + bad.string() + " -o " + dir), 65);
}

}  // namespace
}  // namespace serdp::sim
