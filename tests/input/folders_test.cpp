// The input layer on folders: an EuRoC / serdp_sim data set (frames and pings merged in time
// order, side files, mono and scan modes, seeking), two image folders, and the opener.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include "core/calibration_io.h"
#include "core/error.h"
#include "input/input.h"
#include "input/stereo_feed.h"
#include "input/stereo_source.h"
#include "test_util.h"

namespace serdp::input {
namespace {
namespace fs = std::filesystem;

cv::Mat Img(int v) { return cv::Mat(6, 8, CV_8UC1, cv::Scalar(v)); }

// A data set in the simulator's layout by hand: frames at 100, 200, 300 ns (frame 2 has no
// right image), pings at 50, 200 (same time as frame 1), 250 ns.
fs::path WriteDataSet(const std::string& name, bool with_sonar = true) {
  const fs::path root = test::TempDir(name);
  fs::remove_all(root);
  for (const char* cam : {"cam0", "cam1"}) fs::create_directories(root / "mav0" / cam / "data");
  std::ofstream csv(root / "mav0" / "cam0" / "data.csv");
  csv << "#timestamp [ns],filename\n";
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string((i + 1) * 100) + ".png";
    csv << (i + 1) * 100 << "," << n << "\r\n";
    cv::imwrite((root / "mav0" / "cam0" / "data" / n).string(), Img(10 + i));
    if (i != 2) cv::imwrite((root / "mav0" / "cam1" / "data" / n).string(), Img(20 + i));
  }
  if (with_sonar) {
    fs::create_directories(root / "sonar");
    std::ofstream idx(root / "sonar" / "pings.csv"), raw(root / "sonar" / "pings.raw", std::ios::binary);
    idx << "#ping_id,timestamp [ns],offset [bytes],size [bytes]\n";
    const int64_t ts[3] = {50, 200, 250};
    for (int k = 0; k < 3; ++k) {
      idx << k << "," << ts[k] << "," << k * 4 << ",4\n";
      const char b[4] = {static_cast<char>(k), 1, 2, 3};
      raw.write(b, 4);
    }
  }
  return root;
}

StereoCalibration Rig() {
  StereoCalibration c;
  c.left.width = c.right.width = 8;
  c.left.height = c.right.height = 6;
  c.left.fx = c.left.fy = c.right.fx = c.right.fy = 10;
  c.left.cx = c.right.cx = 4;
  c.left.cy = c.right.cy = 3;
  c.T = Eigen::Vector3d(-0.1, 0, 0);
  return c;
}

std::string Order(Input& in) {
  std::string s;
  while (auto x = in.Next()) {
    if (const auto* f = std::get_if<Frame>(&*x))
      s += "F" + std::to_string(f->index) + "@" + std::to_string(f->t.ns) + " ";
    else
      s += "P" + std::to_string(std::get<Ping>(*x).index) + "@" + std::to_string(std::get<Ping>(*x).t.ns) + " ";
  }
  return s;
}

TEST(Folders, SimDataSetIsOneTimeOrderedStream) {
  const fs::path root = WriteDataSet("sim_stream");
  auto in = Open(root);
  EXPECT_EQ(in->kind(), "sim");
  EXPECT_EQ(in->cameras(), 2);
  EXPECT_TRUE(in->has_pings());
  EXPECT_EQ(in->frame_count(), 2);  // frame 2 has no partner
  EXPECT_EQ(in->unpaired(), 1);
  // Ties: the frame before the ping.
  EXPECT_EQ(Order(*in), "P0@50 F0@100 F1@200 P1@200 P2@250 ");
  in->Seek(Timestamp(150));
  EXPECT_EQ(Order(*in), "F1@200 P1@200 P2@250 ");
  // Stereo frames carry both images, pings their bytes.
  in->Seek(Timestamp(0));
  std::vector<Sample> all;
  while (auto x = in->Next()) all.push_back(std::move(*x));
  ASSERT_EQ(all.size(), 5u);
  const auto& f0 = std::get<Frame>(all[1]);
  EXPECT_TRUE(f0.stereo);
  EXPECT_EQ(f0.right_index, 0);
  EXPECT_EQ(f0.t_right, f0.t);
  EXPECT_EQ(f0.left.at<uint8_t>(0, 0), 10);
  EXPECT_EQ(f0.right.at<uint8_t>(0, 0), 20);
  const auto& p2 = std::get<Ping>(all[4]);
  ASSERT_EQ(p2.bytes->size(), 4u);
  EXPECT_EQ((*p2.bytes)[0], 2);
  std::string err;
  EXPECT_FALSE(p2.View(&err));  // not an Oculus message: the reader says so
  EXPECT_FALSE(err.empty());
}

TEST(Folders, MonoScanAndImageModes) {
  const fs::path root = WriteDataSet("sim_mono");
  InputOptions o;
  o.stereo = false;
  o.decode = false;
  o.pings = false;
  auto in = Open(root / "mav0", o);                // mav0 itself works too
  EXPECT_EQ(Order(*in), "F0@100 F1@200 F2@300 ");  // mono: frame 2 needs no partner
  in->Seek(Timestamp(0));
  EXPECT_TRUE(std::get<Frame>(*in->Next()).left.empty());
  o.decode = true;
  o.image = ImageMode::kBgr;
  auto bgr = Open(root, o);
  const Frame f = std::get<Frame>(*bgr->Next());
  EXPECT_EQ(f.left.type(), CV_8UC3);
  EXPECT_FALSE(f.stereo);
  EXPECT_TRUE(f.right.empty());
  // Pings only: no camera folder is read.
  InputOptions p;
  p.frames = false;
  EXPECT_EQ(Order(*Open(root, p)), "P0@50 P1@200 P2@250 ");
}

TEST(Folders, SideFilesOfTheDataSet) {
  const fs::path root = WriteDataSet("sim_side");
  auto in = Open(root);
  EXPECT_EQ(in->files().root, root);
  EXPECT_FALSE(in->Calibration());
  EXPECT_FALSE(in->Extrinsic());
  EXPECT_FALSE(in->GroundTruth());
  WriteStereoCalibration(root / "calibration.yaml", Rig());
  SonarExtrinsic e;
  e.t = Eigen::Vector3d(0.1, 0.2, 0.3);
  WriteSonarExtrinsic(root / "sonar_extrinsic.yaml", e);
  WriteTumTrajectory(root / "groundtruth.tum", {StampedPose::From(1e-7, Eigen::Isometry3d::Identity())});
  ASSERT_TRUE(in->Calibration());
  EXPECT_NEAR(in->Calibration()->Baseline(), 0.1, 1e-12);
  ASSERT_TRUE(in->Extrinsic());
  EXPECT_NEAR(in->Extrinsic()->t.z(), 0.3, 1e-12);
  ASSERT_TRUE(in->GroundTruth());
  EXPECT_EQ(in->GroundTruth()->size(), 1u);
  // The stereo source sees the same calibration, pairs in seconds.
  auto src = OpenStereoSource(root);
  ASSERT_TRUE(src->Calibration());
  EXPECT_EQ(src->size(), 2);
  EXPECT_DOUBLE_EQ(src->Next()->timestamp, 100e-9);
  EXPECT_DOUBLE_EQ(src->Next()->timestamp, 200e-9);
  EXPECT_FALSE(src->Next());
  EXPECT_EQ(src->unpaired(), 1);
}

TEST(Folders, EurocWithoutSonarAndErrors) {
  const fs::path root = WriteDataSet("euroc_plain", false);
  EXPECT_EQ(Open(root)->kind(), "euroc");
  EXPECT_FALSE(Open(root)->has_pings());
  EXPECT_THROW(Open(root / "nothing"), IoError);
  EXPECT_THROW(Open(root / "mav0" / "cam0" / "data.csv"), InvalidArgument);  // a file of no known kind
  const fs::path empty = test::TempDir("euroc_empty");
  fs::create_directories(empty);
  EXPECT_THROW(Open(empty), IoError);
  EXPECT_THROW(OpenEurocSource(empty), IoError);
  std::ofstream(root / "mav0" / "cam0" / "data.csv", std::ios::app) << "12x,100.png\n";
  EXPECT_THROW(Open(root), FormatError);
  InputOptions none;
  none.frames = none.pings = false;
  EXPECT_THROW(Open(root, none), InvalidArgument);
}

TEST(Folders, RealEurocClip) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam1/sensor.yaml");
  auto in = Open(test::SharedDataDir() / "euroc-v101-micro");
  EXPECT_EQ(in->kind(), "euroc");
  ASSERT_TRUE(in->Calibration());  // from the two sensor.yaml
  EXPECT_NEAR(in->Calibration()->left.fx, 458.654, 1e-9);
  EXPECT_GT(in->frame_count(), 0);
  int64_t n = 0, last = -1;
  while (auto x = in->Next()) {
    const auto& f = std::get<Frame>(*x);
    EXPECT_GT(f.t.ns, last);
    last = f.t.ns;
    EXPECT_FALSE(f.left.empty());
    EXPECT_FALSE(f.right.empty());
    ++n;
  }
  EXPECT_EQ(n, in->frame_count());
}

TEST(Folders, TwoFoldersPairByName) {
  const fs::path d = test::TempDir("pair_folders");
  fs::remove_all(d);
  fs::create_directories(d / "l");
  fs::create_directories(d / "r");
  for (const char* n : {"a.png", "b.png", "c.png"}) cv::imwrite((d / "l" / n).string(), Img(1));
  for (const char* n : {"a.png", "c.png", "d.png"}) cv::imwrite((d / "r" / n).string(), Img(2));
  auto in = OpenFolderPair(d / "l", d / "r", 10.0);
  EXPECT_EQ(in->kind(), "folders");
  EXPECT_EQ(in->frame_count(), 2);
  EXPECT_EQ(in->unpaired(), 2);  // b (left), d (right)
  EXPECT_EQ(Order(*in), "F0@0 F1@100000000 ");
  auto src = OpenFolderPairSource(d / "l", d / "r", 10.0);
  EXPECT_DOUBLE_EQ(src->Next()->timestamp, 0.0);
  EXPECT_NEAR(src->Next()->timestamp, 0.1, 1e-12);
  EXPECT_THROW(OpenFolderPair(d / "l", d / "missing"), IoError);
  EXPECT_THROW(OpenFolderPair(d / "l", d / "r", 0), InvalidArgument);
}

// Deferred decoding (StereoSource::NextRecord / Decode): records carry no images; only the
// pairs decoded count, so an unreadable pair that is never decoded is not a bad frame, and one
// that is decoded counts as before (Next() keeps skipping it).
TEST(Folders, StereoRecordsDecodeOnlyWhenAsked) {
  const fs::path d = test::TempDir("pair_records");
  fs::remove_all(d);
  fs::create_directories(d / "l");
  fs::create_directories(d / "r");
  for (const char* n : {"a.png", "b.png", "c.png"}) {
    cv::imwrite((d / "l" / n).string(), Img(1));
    cv::imwrite((d / "r" / n).string(), Img(2));
  }
  std::ofstream(d / "l" / "b.png") << "not a png";
  auto src = OpenFolderPairSource(d / "l", d / "r", 10.0);
  std::vector<StereoRecord> recs;
  while (auto r = src->NextRecord()) recs.push_back(*r);
  ASSERT_EQ(recs.size(), 3u);
  for (const auto& r : recs) EXPECT_TRUE(r.frame.left.empty() && r.frame.encoded);
  EXPECT_EQ(src->decoded(), 0);
  EXPECT_EQ(src->bad_frames(), 0);  // b is unreadable, but read as a record only
  auto c = src->Decode(recs[2]);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->timestamp, 0.2, 1e-12);
  EXPECT_EQ(c->left.at<uint8_t>(0, 0), 1);
  EXPECT_EQ(c->right.at<uint8_t>(0, 0), 2);
  EXPECT_TRUE(recs[2].frame.encoded);  // the record is unchanged: it can be decoded again
  EXPECT_EQ(src->decoded(), 1);
  EXPECT_EQ(src->bad_frames(), 0);
  EXPECT_FALSE(src->Decode(recs[1]));  // taken and unreadable: counted as before
  EXPECT_EQ(src->bad_frames(), 1);
  EXPECT_EQ(src->decoded(), 1);
  auto again = OpenFolderPairSource(d / "l", d / "r", 10.0);  // Next(): b skipped and counted
  EXPECT_DOUBLE_EQ(again->Next()->timestamp, 0.0);
  EXPECT_NEAR(again->Next()->timestamp, 0.2, 1e-12);
  EXPECT_FALSE(again->Next());
  EXPECT_EQ(again->bad_frames(), 1);
  EXPECT_EQ(again->decoded(), 2);
}

// Folder pairs named by their nanosecond timestamps (`fps` apart), 8x8 grey.
fs::path WritePairs(const std::string& name, int n, double fps) {
  const fs::path d = test::TempDir(name);
  fs::remove_all(d);
  fs::create_directories(d / "l");
  fs::create_directories(d / "r");
  for (int i = 0; i < n; ++i) {
    const std::string f = std::to_string(static_cast<long long>(i * 1e9 / fps)) + ".png";
    cv::imwrite((d / "l" / f).string(), Img(1));
    cv::imwrite((d / "r" / f).string(), Img(2));
  }
  return d;
}

// Offline the feed hands out every pair in order, stops at max_frames and never reads past it.
TEST(StereoFeed, OfflineEveryPairInOrderUpToMaxFrames) {
  const fs::path d = WritePairs("feed_offline", 6, 10.0);
  auto src = OpenFolderPairSource(d / "l", d / "r", 10.0);
  StereoFeed feed(*src, {false, 4});
  std::vector<double> t;
  while (auto f = feed.Next()) t.push_back(f->timestamp);
  ASSERT_EQ(t.size(), 4u);
  for (size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i], 0.1 * static_cast<double>(i), 1e-9);
  EXPECT_EQ(feed.counts().read, 4);
  EXPECT_EQ(feed.counts().taken, 4);
  EXPECT_EQ(feed.counts().skipped, 0);
  EXPECT_NEAR(feed.counts().duration(), 0.4, 1e-9);
  feed.Stop();
  EXPECT_EQ(src->decoded(), 4);
  EXPECT_THROW(StereoFeed(*src, {false, -1}), InvalidArgument);
}

// Real time: pairs are handed out at their timestamps; a consumer slower than the frame rate
// gets the newest pairs, the stale ones are skipped without being decoded (counted, on_skip per
// pair), and every pair read is taken or skipped.
TEST(StereoFeed, RealtimeSkipsStalePairsUndecoded) {
  const fs::path d = WritePairs("feed_realtime", 20, 50.0);  // 20 ms apart, 0.4 s
  auto src = OpenFolderPairSource(d / "l", d / "r", 50.0);
  StereoFeed feed(*src, {true, 0});
  int on_skip = 0;
  std::vector<double> t;
  const auto wall0 = std::chrono::steady_clock::now();
  while (auto f = feed.Next({}, [&] { ++on_skip; })) {
    t.push_back(f->timestamp);
    std::this_thread::sleep_for(std::chrono::milliseconds(70));  // 3.5 frame periods per frame
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const StereoFeedCounts n = feed.counts();
  feed.Stop();
  EXPECT_EQ(n.read, 20);
  EXPECT_EQ(n.taken + n.skipped, 20);
  EXPECT_EQ(on_skip, n.skipped);
  EXPECT_GE(n.skipped, 10) << "a consumer at a third of the rate took " << n.taken;
  EXPECT_EQ(static_cast<int64_t>(t.size()), n.taken);
  for (size_t i = 1; i < t.size(); ++i) EXPECT_GT(t[i], t[i - 1]);
  EXPECT_NEAR(t.back(), 0.38, 0.021) << "the last pair is always taken";
  // The skipped pairs are not decoded (a prefetch guess the pacing then skipped may be).
  const auto ds = feed.decode_stats();
  EXPECT_EQ(ds.decoded - ds.unused, n.taken);
  EXPECT_LE(ds.unused, n.skipped);
  EXPECT_EQ(src->decoded(), ds.decoded);
  EXPECT_GE(wall, 0.38);  // paced: not faster than the recording

  // A fast consumer takes every pair, at the recording's pace.
  auto src2 = OpenFolderPairSource(d / "l", d / "r", 50.0);
  StereoFeed fast(*src2, {true, 0});
  const auto w0 = std::chrono::steady_clock::now();
  int taken = 0;
  while (fast.Next()) ++taken;
  EXPECT_EQ(taken, 20);
  EXPECT_EQ(fast.counts().skipped, 0);
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count(), 0.38);
}

}  // namespace
}  // namespace serdp::input
