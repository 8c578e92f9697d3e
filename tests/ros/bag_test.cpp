// ROS 1 bags written by Debian's python3-rosbag (tests/ros/write_bag.py) from a sim data set:
// read back pixel for pixel (mono8, bgr8; none, lz4, bz2 chunks), the calibration from the
// camera_info topics, reconstructed by lsd_slam_cli as well as the data set itself, and a
// bag cut short read up to its last complete chunk.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/euroc.h"
#include "eval/metrics.h"
#include "eval/pose_track.h"
#include "input/input.h"
#include "ros/bag.h"
#include "sim/dataset.h"
#include "test_util.h"
#include "test_util_sim.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

constexpr int kFrames = 40;

const fs::path& Dataset() { return test::SimDataset("bag_sim", [](sim::DatasetOptions& o) { o.frames = kFrames; }); }

fs::path WriteBag(const std::string& name, const std::string& args) {
  const fs::path out = test::TempDir("bag") / (name + ".bag");
  if (fs::exists(out)) return out;
  std::string log;
  const std::string cmd = std::string("/usr/bin/python3 '") + SERDP_TEST_SOURCE_DIR + "/write_bag.py' '" +
                          Dataset().string() + "' '" + out.string() + "' " + args + " 2>&1";
  EXPECT_EQ(test::RunCommand(cmd, &log), 0) << cmd << "\n" << log;
  return out;
}

struct Expected {
  std::vector<std::pair<int64_t, std::string>> rows[2];  // stamp ns, file
};
Expected ReadRows() {
  Expected e;
  for (int cam = 0; cam < 2; ++cam) {
    std::ifstream f(Dataset() / "mav0" / ("cam" + std::to_string(cam)) / "data.csv");
    for (std::string line; std::getline(f, line);) {
      if (line.empty() || line[0] == '#') continue;
      const auto comma = line.find(',');
      e.rows[cam].emplace_back(std::stoll(line.substr(0, comma)), line.substr(comma + 1));
    }
  }
  return e;
}

// Every image of the bag equals its PNG, on its topic, with its stamp.
void CheckImages(const fs::path& bag, const std::string& encoding) {
  const Expected e = ReadRows();
  BagReader r(bag);
  ASSERT_TRUE(r.indexed());
  EXPECT_FALSE(r.truncated());
  size_t n[2] = {0, 0}, infos = 0;
  while (auto m = r.Next()) {
    const BagConnection& c = r.connections().at(m->conn);
    if (c.type == "sensor_msgs/CameraInfo") {
      const auto info = DeserializeRos1<CameraInfo>(m->data);
      EXPECT_EQ(info.distortion_model, "plumb_bob");
      EXPECT_EQ(info.d.size(), 5u);
      ++infos;
      continue;
    }
    ASSERT_EQ(c.type, "sensor_msgs/Image") << c.topic;
    const int cam = c.topic == "/stereo/left/image_raw" ? 0 : 1;
    ASSERT_LT(n[cam], e.rows[cam].size());
    const auto img = DeserializeRos1<Image>(m->data);
    EXPECT_EQ(img.encoding, encoding);
    EXPECT_EQ(img.header.stamp.ToNs(), e.rows[cam][n[cam]].first);
    EXPECT_EQ(Ros1StampOf(m->data).ToNs(), e.rows[cam][n[cam]].first);
    EXPECT_EQ(m->time.ToNs(), e.rows[cam][n[cam]].first) << "the record time is the stamp here";
    const fs::path png =
        Dataset() / "mav0" / ("cam" + std::to_string(cam)) / "data" / e.rows[cam][n[cam]].second;
    cv::Mat want = cv::imread(png.string(), encoding == "mono8" ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    ASSERT_FALSE(want.empty()) << png;
    ASSERT_EQ(img.width, static_cast<uint32_t>(want.cols));
    ASSERT_EQ(img.height, static_cast<uint32_t>(want.rows));
    ASSERT_EQ(img.data.size(), want.total() * want.elemSize());
    if (encoding == "rgb8") cv::cvtColor(want, want, cv::COLOR_BGR2RGB);
    EXPECT_EQ(0, std::memcmp(img.data.data(), want.data, img.data.size())) << png;
    ++n[cam];
  }
  EXPECT_EQ(n[0], e.rows[0].size());
  EXPECT_EQ(n[1], e.rows[1].size());
  EXPECT_EQ(infos, 2 * e.rows[0].size());
  uint64_t counted = 0;
  for (const auto& [conn, count] : r.counts()) counted += count;
  EXPECT_EQ(counted, 4 * e.rows[0].size()) << "chunk infos count every message";
}

TEST(Bag, ReadsRosbagsImagesPixelForPixel) {
  CheckImages(WriteBag("mono8", "--encoding mono8"), "mono8");
  CheckImages(WriteBag("bgr8_lz4", "--encoding bgr8 --compression lz4 --chunk-threshold 100000"), "bgr8");
  CheckImages(WriteBag("mono8_bz2", "--encoding mono8 --compression bz2 --chunk-threshold 100000"), "mono8");
}

TEST(Bag, InputYieldsTheDataSetsPairsAndCalibration) {
  const fs::path bag = WriteBag("bgr8_lz4", "--encoding bgr8 --compression lz4 --chunk-threshold 100000");
  input::InputOptions o;
  o.image = input::ImageMode::kGrey;
  auto in = input::Open(bag, o);
  EXPECT_EQ(in->kind(), "bag");
  EXPECT_EQ(in->frame_count(), kFrames);
  EXPECT_EQ(in->cameras(), 2);
  const auto got = in->Calibration();
  ASSERT_TRUE(got.has_value()) << "from the camera_info topics";
  const StereoCalibration want = ReadStereoCalibration(Dataset() / "calibration.yaml");
  EXPECT_NEAR(got->left.fx, want.left.fx, 1e-9);
  EXPECT_NEAR(got->right.cy, want.right.cy, 1e-9);
  EXPECT_NEAR((got->T - want.T).norm(), 0, 1e-9);
  EXPECT_NEAR((got->R - want.R).norm(), 0, 1e-9);
  const Expected e = ReadRows();
  size_t frames = 0;
  while (auto s = in->Next()) {
    auto* f = std::get_if<input::Frame>(&*s);
    if (!f) continue;
    ASSERT_LT(frames, e.rows[0].size());
    EXPECT_EQ(f->t.ns, e.rows[0][frames].first);
    const cv::Mat want_left = cv::imread(
        (Dataset() / "mav0" / "cam0" / "data" / e.rows[0][frames].second).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_EQ(f->left.type(), CV_8UC1);
    EXPECT_LE(cv::norm(f->left, want_left, cv::NORM_INF), 1.0) << "bgr8 -> grey";
    ++frames;
  }
  EXPECT_EQ(frames, e.rows[0].size());
  EXPECT_EQ(in->unpaired(), 0);
}

double Ate(const fs::path& trajectory, eval::ApeResult* out = nullptr) {
  eval::ApeOptions o;
  o.align = eval::AlignMode::kSim3;
  auto r = eval::ComputeApe(eval::ReadPoseTrack(Dataset() / "groundtruth.tum"), eval::ReadPoseTrack(trajectory), o);
  if (out) *out = r;
  return r.stats.rmse;
}

TEST(Bag, LsdSlamReconstructsTheBagAsTheDataSet) {
  const fs::path bag = WriteBag("mono8", "--encoding mono8");
  const fs::path dir = test::TempDir("bag_slam");
  const std::string bin = test::ToolDir().string();
  std::string log;
  for (const auto& [in, out] : {std::pair{Dataset() / "mav0", dir / "set"}, std::pair{bag, dir / "bag"}})
    ASSERT_EQ(test::RunCommand(bin + "/lsd_slam_cli '" + in.string() + "' --sequential -q -o '" + out.string() +
                                   "' 2>&1",
                               &log),
              0)
        << in << ": " << log;
  eval::ApeResult a, b;
  const double ate_set = Ate(dir / "set" / "trajectory.tum", &a);
  const double ate_bag = Ate(dir / "bag" / "trajectory.tum", &b);
  std::printf("ATE (sim3) data set %.5f m, bag %.5f m; scale %.5f / %.5f; %zu / %zu poses\n", ate_set, ate_bag,
              a.alignment.s, b.alignment.s, a.stats.count, b.stats.count);
  EXPECT_EQ(a.stats.count, b.stats.count) << "same frames";
  EXPECT_GT(a.stats.count, static_cast<size_t>(kFrames / 2)) << "the SLAM tracked the sequence";
  EXPECT_NEAR(ate_bag, ate_set, 0.002 + 0.05 * ate_set);
  EXPECT_NEAR(b.alignment.s, a.alignment.s, 0.01);
}

TEST(Bag, CutShortIsReadUpToTheLastCompleteChunk) {
  const fs::path full = WriteBag("mono8_chunks", "--encoding mono8 --compression lz4 --chunk-threshold 60000");
  const fs::path cut = full.parent_path() / "cut.bag";  // TempDir would empty the folder
  const auto size = fs::file_size(full);
  fs::copy_file(full, cut, fs::copy_options::overwrite_existing);
  fs::resize_file(cut, size * 6 / 10);
  BagReader a(full), b(cut);
  EXPECT_FALSE(b.indexed());
  size_t same = 0;
  while (auto mb = b.Next()) {
    auto ma = a.Next();
    ASSERT_TRUE(ma.has_value());
    EXPECT_EQ(ma->data, mb->data) << "message " << same;
    ++same;
  }
  EXPECT_TRUE(b.truncated());
  EXPECT_NE(b.note().find("cut short"), std::string::npos) << b.note();
  EXPECT_GT(same, 20u);
  size_t total = same;
  while (a.Next()) ++total;
  EXPECT_LT(same, total) << "the cut lost the messages after the last complete chunk";

  // lsd_slam_cli runs on what is there and says so; a file that is no bag exits 65.
  const std::string bin = test::ToolDir().string();
  std::string log;
  ASSERT_EQ(test::RunCommand(bin + "/lsd_slam_cli '" + cut.string() + "' --sequential -o '" +
                                 (test::TempDir("bag_cut_slam")).string() + "' 2>&1",
                             &log),
            0)
      << log;
  EXPECT_NE(log.find("cut short: read"), std::string::npos) << log;
  const fs::path junk = full.parent_path() / "junk.bag";
  std::ofstream(junk) << "#ROSBAG V1.2\nnot a 2.0 bag";
  EXPECT_EQ(test::RunCommand(bin + "/lsd_slam_cli '" + junk.string() + "' -q -o '" +
                                 test::TempDir("bag_junk").string() + "' 2>&1",
                             &log),
            65)
      << log;
  EXPECT_NE(log.find("ROS bag version '1.2'"), std::string::npos) << log;
}

}  // namespace
}  // namespace serdp::ros
