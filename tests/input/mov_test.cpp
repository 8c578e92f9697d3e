// The input layer on .mov recordings: stereo pairs by the one pairing rule (1/120 s), pings
// in time order between them, seeking, mono scans, and the calibration the file carries.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "core/calibration_io.h"
#include "core/error.h"
#include "input/input.h"
#include "input/stereo_source.h"
#include "test_util.h"
#include "videoencoder/ve_test_util.h"
#include "videoencoder/writer.h"

namespace serdp::input {
namespace {
namespace fs = std::filesystem;
using videoencoder::testing::MakeFrame;
using videoencoder::testing::Psnr;

constexpr int kW = 160, kH = 120;
constexpr int64_t kStart = 5'000'000'000;

struct Written {
  std::vector<int64_t> left_t, right_t, sonar_t;  // clock ns
  std::vector<cv::Mat> left;
};

// n stereo frames at ~29.97 fps (jittered +-2 ms); right = left + right_lag(i); a ping
// every third frame, 12.3 ms after it.
template <typename Lag>
Written Write(const fs::path& path, int n, Lag right_lag, const std::string& calibration = "") {
  ManualClock clock{Timestamp(kStart)};
  videoencoder::WriterOptions o;
  o.video = {{"left", kW, kH, 29.97, ""}, {"right", kW, kH, 29.97, ""}};
  o.clock = &clock;
  o.start_time = Timestamp(kStart);
  o.calibration = calibration;
  Written w;
  videoencoder::MovWriter writer(path, o);
  for (int i = 0; i < n; ++i) {
    const int64_t t = kStart + 7'000'000 + i * 33'366'667LL + ((i * 7919) % 5 - 2) * 1'000'000;
    const cv::Mat l = MakeFrame(i, kW, kH, 8, 1), r = MakeFrame(i, kW, kH, 8, 2);
    w.left_t.push_back(t);
    w.right_t.push_back(t + right_lag(i));
    w.left.push_back(l);
    EXPECT_TRUE(writer.AddVideoFrame(0, Timestamp(t), l));
    EXPECT_TRUE(writer.AddVideoFrame(1, Timestamp(w.right_t.back()), r));
    if (i % 3 == 1) {
      w.sonar_t.push_back(t + 12'345'678);
      EXPECT_TRUE(writer.AddSonar(Timestamp(w.sonar_t.back()), videoencoder::testing::Blob(1000, i)));
    }
  }
  writer.Close();
  return w;
}

int64_t TimeOf(const Sample& s) {
  return std::visit([](const auto& x) { return x.t.ns; }, s);
}

// Moved from videoencoder/roundtrip (its StereoPairer is gone): pairing after a seek.
TEST(Mov, SeekAndStereoPairing) {
  const auto path = test::TempDir() / "seek.mov";
  const Written w = Write(path, 60, [](int) { return 300'000; });
  auto in = Open(path);
  const Timestamp target = Timestamp::FromSeconds(1.0);
  in->Seek(target);
  int64_t first_left = -1;
  int pairs = 0;
  while (auto s = in->Next()) {
    if (auto* f = std::get_if<Frame>(&*s)) {
      EXPECT_GE(f->t, target);
      if (first_left < 0) {
        first_left = f->index;
        size_t expect = 0;
        while (w.left_t[expect] - kStart < target.ns) ++expect;
        EXPECT_EQ(f->index, static_cast<int64_t>(expect));
        EXPECT_GE(Psnr(f->left, w.left[expect]), 40.0);
      }
      EXPECT_TRUE(f->stereo);
      EXPECT_EQ(f->index, f->right_index);
      EXPECT_NEAR(static_cast<double>(f->t_right - f->t), 300'000.0, 20'000.0);
      ++pairs;
    } else {
      EXPECT_GE(std::get<Ping>(*s).t, target);
    }
  }
  EXPECT_EQ(pairs, 60 - first_left);
  EXPECT_EQ(in->unpaired(), 0);
}

TEST(Mov, OnePairingRuleAndPingsInTimeOrder) {
  const auto path = test::TempDir() / "rule.mov";
  // Right lags by 8 ms (inside 1/120 s = 8.33 ms) except every 5th frame: 9 ms (outside).
  const Written w = Write(path, 30, [](int i) { return i % 5 == 0 ? 9'000'000 : 8'000'000; });
  auto in = Open(path);
  EXPECT_EQ(in->kind(), "mov");
  EXPECT_EQ(in->cameras(), 2);
  EXPECT_TRUE(in->has_pings());
  int64_t last = INT64_MIN;
  int pairs = 0;
  size_t pings = 0;
  while (auto s = in->Next()) {
    EXPECT_GE(TimeOf(*s), last) << "samples out of time order";
    last = TimeOf(*s);
    if (const auto* f = std::get_if<Frame>(&*s)) {
      EXPECT_NE(f->index % 5, 0) << "a pair 9 ms apart";
      EXPECT_EQ(f->index, f->right_index);
      ++pairs;
    } else {
      ASSERT_LT(pings, w.sonar_t.size());
      // pts in the track's time base (µs scale)
      EXPECT_NEAR(static_cast<double>(std::get<Ping>(*s).t.ns), static_cast<double>(w.sonar_t[pings] - kStart), 1e4);
      ++pings;
    }
  }
  EXPECT_EQ(pairs, 24);
  EXPECT_EQ(pings, w.sonar_t.size());
  EXPECT_EQ(in->unpaired(), 12);  // 6 instants, both frames of each counted
  EXPECT_EQ(in->corrupt_pings(), 0);
}

TEST(Mov, MonoScanAndCalibration) {
  const auto dir = test::TempDir("mov_calib");
  fs::create_directories(dir);
  StereoCalibration c;
  c.left.width = c.right.width = kW;
  c.left.height = c.right.height = kH;
  c.left.fx = c.left.fy = c.right.fx = c.right.fy = 200;
  c.left.cx = c.right.cx = 80;
  c.left.cy = c.right.cy = 60;
  c.T = Eigen::Vector3d(-0.12, 0, 0);
  WriteStereoCalibration(dir / "tag.yaml", c);
  std::stringstream yaml;
  yaml << std::ifstream(dir / "tag.yaml").rdbuf();
  const auto path = dir / "rec.mov";
  Write(
      path, 9, [](int) { return 300'000; }, yaml.str());
  InputOptions o;
  o.stereo = false;
  o.decode = false;
  auto in = Open(path, o);
  int64_t frames = 0;
  while (auto s = in->Next())
    if (const auto* f = std::get_if<Frame>(&*s)) {
      EXPECT_EQ(f->index, frames++);
      EXPECT_TRUE(f->left.empty());
      EXPECT_FALSE(f->stereo);
    }
  EXPECT_EQ(frames, 9);
  // The embedded tag, until a calibration file beside the recording takes precedence.
  ASSERT_TRUE(in->Calibration());
  EXPECT_NEAR(in->Calibration()->Baseline(), 0.12, 1e-12);
  EXPECT_EQ(in->files().calibration, dir / "rec.calibration.yaml");
  c.T = Eigen::Vector3d(-0.2, 0, 0);
  WriteStereoCalibration(dir / "rec.calibration.yaml", c);
  EXPECT_NEAR(OpenMovSource(path)->Calibration()->Baseline(), 0.2, 1e-12);
  EXPECT_EQ(OpenStereoSource(path)->size(), 9);
  EXPECT_THROW(OpenMovSource(dir / "missing.mov"), IoError);
}

// Our recorder writes ProRes, an intra-only codec: each frame decodes alone, so the stereo
// source hands out undecoded records and decodes only those asked for, in any order (pairs
// skipped by lsd_slam_cli --realtime cost no decode). Pairing and counts are those of Next().
TEST(Mov, ProResPairsDecodeOnlyWhenAsked) {
  const auto path = test::TempDir() / "deferred.mov";
  const Written w = Write(path, 12, [](int i) { return i == 4 ? 9'000'000 : 300'000; });
  auto src = OpenMovSource(path);
  std::vector<StereoRecord> recs;
  while (auto r = src->NextRecord()) recs.push_back(*r);
  ASSERT_EQ(recs.size(), 11u);  // frame 4's right is 9 ms late: unpaired, as with Next()
  EXPECT_EQ(src->unpaired(), 2);
  for (const auto& r : recs) EXPECT_TRUE(r.frame.left.empty() && r.frame.encoded);
  EXPECT_EQ(src->decoded(), 0);
  for (size_t k : {9u, 2u}) {  // out of order, most never decoded
    auto f = src->Decode(recs[k]);
    ASSERT_TRUE(f);
    const auto i = static_cast<size_t>(recs[k].frame.index);
    EXPECT_NEAR(f->timestamp, static_cast<double>(w.left_t[i] - kStart) * 1e-9, 1e-4);
    EXPECT_GE(Psnr(f->left, w.left[i]), 40.0);
    EXPECT_EQ(f->right.size(), f->left.size());
  }
  EXPECT_EQ(src->decoded(), 2);
  EXPECT_EQ(src->bad_frames(), 0);
  auto all = OpenMovSource(path);  // Next() decodes every pair, as before
  int pairs = 0;
  while (auto f = all->Next()) pairs += f->left.empty() ? 0 : 1;
  EXPECT_EQ(pairs, 11);
  EXPECT_EQ(all->decoded(), 11);
}

}  // namespace
}  // namespace serdp::input
