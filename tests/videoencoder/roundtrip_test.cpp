// Frames + pings -> .mov -> frames + pings, checked by our reader and by ffprobe.
#include <gtest/gtest.h>

#include <iostream>
#include <map>

#include "core/error.h"
#include "ve_test_util.h"
#include "videoencoder/gpmf.h"
#include "videoencoder/reader.h"
#include "videoencoder/writer.h"

namespace serdp::videoencoder {
namespace {
using testing::MakeFrame;
using testing::Psnr;

constexpr int kW = 160, kH = 120;
constexpr int64_t kStart = 5'000'000'000;  // clock time of the recording start

struct Written {
  std::vector<std::vector<int64_t>> video_t;  // per track, clock ns
  std::vector<std::vector<cv::Mat>> frames;
  std::vector<int64_t> sonar_t;
  std::vector<std::shared_ptr<const std::vector<uint8_t>>> pings;
};

Written WriteRecording(const std::filesystem::path& path, WriterOptions o, int n, int depth = 8) {
  ManualClock clock{Timestamp(kStart)};
  o.clock = &clock;
  o.start_time = Timestamp(kStart);
  Written w;
  w.video_t.resize(o.video.size());
  w.frames.resize(o.video.size());
  std::shared_ptr<const std::vector<uint8_t>> real;
  if (const auto f = test::OptionalSharedFile("oculus/one_ping_8bit.raw"); !f.empty()) real = testing::ReadFileBytes(f);
  MovWriter writer(path, o);
  for (int i = 0; i < n; ++i) {
    // Jittered capture times (not a frame counter): ~29.97 fps +- 2 ms, right 0.3 ms after left.
    const int64_t t = kStart + 7'000'000 + i * 33'366'667LL + ((i * 7919) % 5 - 2) * 1'000'000;
    for (size_t k = 0; k < o.video.size(); ++k) {
      cv::Mat f = MakeFrame(i, kW, kH, depth, k + 1);
      w.video_t[k].push_back(t + static_cast<int64_t>(k) * 300'000);
      w.frames[k].push_back(f);
      EXPECT_TRUE(writer.AddVideoFrame(static_cast<int>(k), Timestamp(w.video_t[k].back()), f));
    }
    if (o.sonar && i % 3 == 1) {
      auto ping = (real && i % 2) ? real : testing::Blob(1000 + static_cast<size_t>(i) * 37 + (i % 4), i);
      w.sonar_t.push_back(t + 12'345'678);
      w.pings.push_back(ping);
      EXPECT_TRUE(writer.AddSonar(Timestamp(w.sonar_t.back()), ping));
    }
  }
  const WriterStats s = writer.Close();
  EXPECT_EQ(s.video.size(), o.video.size());
  for (const auto& v : s.video) EXPECT_EQ(v.total_dropped(), 0u);
  EXPECT_EQ(s.sonar.total_dropped(), 0u);
  return w;
}

WriterOptions Stereo() {
  WriterOptions o;
  o.video = {{"left", kW, kH, 29.97, "DeckLink Duo 2 (1)"}, {"right", kW, kH, 29.97, "DeckLink Duo 2 (2)"}};
  o.calibration = "%YAML:1.0\nK1: [500, 0, 80, 0, 500, 60, 0, 0, 1]\n";
  return o;
}

void CheckRoundTrip(const std::filesystem::path& path, const Written& w, double min_psnr, int depth = 8) {
  ReaderOptions ro;
  ro.depth = depth;
  MovReader r(path, ro);
  ASSERT_EQ(r.video_tracks().size(), w.frames.size());
  std::vector<size_t> seen(w.frames.size(), 0);
  size_t pings = 0;
  int64_t last = INT64_MIN;
  double worst_psnr = 1e9, worst_dt = 0;
  while (auto s = r.Next()) {
    const int64_t pts = std::visit([](const auto& x) { return x.pts.ns; }, *s);
    EXPECT_GE(pts, last) << "samples out of time order";
    last = pts;
    if (auto* v = std::get_if<VideoSample>(&*s)) {
      const auto k = static_cast<size_t>(v->track);
      ASSERT_LT(seen[k], w.frames[k].size());
      const int64_t expect = w.video_t[k][seen[k]] - kStart;
      worst_dt = std::max(worst_dt, std::abs(static_cast<double>(v->pts.ns - expect)));
      EXPECT_EQ(v->index, static_cast<int64_t>(seen[k]));
      ASSERT_EQ(v->image.type(), depth == 16 ? CV_16UC3 : CV_8UC3);
      worst_psnr = std::min(worst_psnr, Psnr(v->image, w.frames[k][seen[k]]));
      ++seen[k];
    } else {
      const auto& p = std::get<SonarSample>(*s);
      ASSERT_LT(pings, w.pings.size());
      EXPECT_TRUE(*p.bytes == *w.pings[pings]) << "ping " << pings << " differs";
      worst_dt = std::max(worst_dt, std::abs(static_cast<double>(p.pts.ns - (w.sonar_t[pings] - kStart))));
      ++pings;
    }
  }
  for (size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k], w.frames[k].size());
  EXPECT_EQ(pings, w.pings.size());
  EXPECT_LE(worst_dt, 1e6) << "pts error " << worst_dt << " ns";
  EXPECT_LE(worst_dt, 20e3) << "pts error larger than the 90 kHz / 1 MHz time bases allow";
  EXPECT_GE(worst_psnr, min_psnr);
  std::cout << path.filename() << ": worst PSNR " << worst_psnr << " dB, worst pts error " << worst_dt / 1e3 << " us\n";
}

TEST(RoundTrip, StereoWithSonarIndexed) {
  const auto path = test::TempDir() / "stereo.mov";
  const Written w = WriteRecording(path, Stereo(), 45);
  CheckRoundTrip(path, w, 40.0);

  MovReader r(path);
  EXPECT_FALSE(r.recovery().fragmented);  // finalized into a normal indexed file
  EXPECT_FALSE(r.recovery().truncated);
  EXPECT_EQ(r.tracks()[static_cast<size_t>(r.video_tracks()[0])].role, "left");
  EXPECT_EQ(r.tracks()[static_cast<size_t>(r.video_tracks()[1])].role, "right");
  ASSERT_GE(r.sonar_track(), 0);
  const auto& st = r.tracks()[static_cast<size_t>(r.sonar_track())];
  EXPECT_EQ(st.codec_tag, "gpmd");
  EXPECT_EQ(st.sample_count, static_cast<int64_t>(w.pings.size()));
  EXPECT_NEAR(st.first_pts_s, (w.sonar_t.front() - kStart) * 1e-9, 1e-5);
  EXPECT_EQ(r.metadata().at("serdp_device_left"), "DeckLink Duo 2 (1)");
  EXPECT_EQ(r.metadata().at("serdp_device_sonar"), "Oculus M1200d");
  EXPECT_EQ(r.metadata().at("serdp_calibration"), Stereo().calibration);
  EXPECT_EQ(r.metadata().at("serdp_clock_t0_ns"), std::to_string(kStart));

  // ffprobe, an independent parser: streams, tags, counts, handlers.
  int rc = 0;
  const std::string out = testing::Ffprobe(
      "-count_packets -show_entries stream=index,codec_type,codec_tag_string,width,height,nb_read_packets:stream_tags="
      "handler_name -of compact=p=0 " +
          path.string(),
      &rc);
  ASSERT_EQ(rc, 0) << out;
  std::cout << out;
  EXPECT_NE(out.find("index=0|codec_type=video|codec_tag_string=apcn|width=160|height=120|nb_read_packets=45|tag:"
                     "handler_name=left"),
            std::string::npos);
  EXPECT_NE(out.find("index=1|codec_type=video|codec_tag_string=apcn|width=160|height=120|nb_read_packets=45|tag:"
                     "handler_name=right"),
            std::string::npos);
  EXPECT_NE(out.find("index=2|codec_type=data|codec_tag_string=gpmd|nb_read_packets=" + std::to_string(w.pings.size()) +
                     "|tag:handler_name=GoPro MET"),
            std::string::npos);
  EXPECT_NE(out.find("codec_tag_string=tmcd"), std::string::npos);
}

TEST(RoundTrip, FragmentedFileReadsTheSame) {
  const auto path = test::TempDir() / "frag.mov";
  WriterOptions o = Stereo();
  o.finalize_indexed = false;
  const Written w = WriteRecording(path, o, 45);
  CheckRoundTrip(path, w, 40.0);
  MovReader r(path);
  EXPECT_TRUE(r.recovery().fragmented);
  EXPECT_GE(r.recovery().fragments, 2);
}

TEST(RoundTrip, MonoHq16BitWithProresKs) {
  const auto path = test::TempDir() / "mono16.mov";
  WriterOptions o;
  o.video = {{"cam0", kW, kH, 30, ""}};
  o.sonar = false;
  o.profile = ProresProfile::kHq;
  o.encoder = ProresEncoder::kKs;
  const Written w = WriteRecording(path, o, 12, 16);
  CheckRoundTrip(path, w, 40.0, 16);
  MovReader r(path);
  ASSERT_EQ(r.video_tracks().size(), 1u);
  EXPECT_EQ(r.tracks()[0].role, "cam0");
  EXPECT_EQ(r.tracks()[0].codec_tag, "apch");
  EXPECT_EQ(r.sonar_track(), -1);
}

TEST(RoundTrip, GreyInputAndOtherProfiles) {
  for (auto [profile, tag] : {std::pair{ProresProfile::kProxy, "apco"}, std::pair{ProresProfile::kLt, "apcs"}}) {
    const auto path = test::TempDir(std::string("grey_") + tag) / "grey.mov";
    WriterOptions o;
    o.video = {{"cam0", kW, kH, 30, ""}};
    o.sonar = false;
    o.profile = profile;
    {
      MovWriter w(path, o);
      for (int i = 0; i < 5; ++i) {
        cv::Mat grey;
        cv::cvtColor(MakeFrame(i, kW, kH), grey, cv::COLOR_BGR2GRAY);
        ASSERT_TRUE(w.AddVideoFrame(0, Timestamp(1'000'000'000LL + i * 40'000'000LL), grey));
      }
    }
    MovReader r(path);
    EXPECT_EQ(r.tracks()[0].codec_tag, tag);
    EXPECT_EQ(r.tracks()[0].sample_count, 5);
    EXPECT_NEAR(r.tracks()[0].frame_rate, 25.0, 1e-6);  // measured from the timestamps
    int n = 0;
    while (auto s = r.Next()) ++n;
    EXPECT_EQ(n, 5);
  }
}

// Stereo pairing after a seek is the input layer's (tests/input/mov_test.cpp).
TEST(RoundTrip, Seek) {
  const auto path = test::TempDir() / "seek.mov";
  const Written w = WriteRecording(path, Stereo(), 60);
  MovReader r(path);
  const Timestamp target = Timestamp::FromSeconds(1.0);
  r.Seek(target);
  std::map<int, int64_t> first_index;
  while (auto s = r.Next()) {
    if (auto* v = std::get_if<VideoSample>(&*s)) {
      EXPECT_GE(v->pts, target);
      if (!first_index.count(v->track)) {
        first_index[v->track] = v->index;
        const auto& ts = w.video_t[static_cast<size_t>(v->track)];
        size_t expect = 0;
        while (ts[expect] - kStart < target.ns) ++expect;
        EXPECT_EQ(v->index, static_cast<int64_t>(expect));
        EXPECT_GE(Psnr(v->image, w.frames[static_cast<size_t>(v->track)][expect]), 40.0);
      }
    } else {
      EXPECT_GE(std::get<SonarSample>(*s).pts, target);
    }
  }
  EXPECT_EQ(first_index.size(), 2u);
}

TEST(Writer, DropsAreCountedWithReasons) {
  const auto path = test::TempDir() / "drops.mov";
  WriterOptions o;
  o.video = {{"cam0", kW, kH, 30, ""}};
  o.start_time = Timestamp(1'000'000'000);
  MovWriter w(path, o);
  const cv::Mat f = MakeFrame(0, kW, kH);
  EXPECT_FALSE(w.AddVideoFrame(0, Timestamp(999'000'000), f));  // before time zero
  EXPECT_TRUE(w.AddVideoFrame(0, Timestamp(1'010'000'000), f));
  EXPECT_FALSE(w.AddVideoFrame(0, Timestamp(1'010'000'000), f));  // not after the previous frame
  EXPECT_TRUE(w.AddSonar(Timestamp(1'020'000'000), testing::Blob(100, 1)));
  EXPECT_FALSE(w.AddSonar(Timestamp(1'015'000'000), testing::Blob(100, 2)));
  EXPECT_FALSE(w.AddSonar(Timestamp(1'030'000'000), testing::Blob(kGpmfMaxPingBytes + 4, 3)));
  EXPECT_THROW(w.AddVideoFrame(0, Timestamp(1'100'000'000), cv::Mat(10, 10, CV_8UC3)), InvalidArgument);
  EXPECT_THROW(w.AddVideoFrame(1, Timestamp(1'100'000'000), f), InvalidArgument);
  const WriterStats s = w.Close();
  EXPECT_FALSE(w.AddVideoFrame(0, Timestamp(2'000'000'000), f));
  const WriterStats s2 = w.Stats();
  EXPECT_EQ(s.video[0].dropped[static_cast<int>(DropReason::kBeforeStart)], 1u);
  EXPECT_EQ(s.video[0].dropped[static_cast<int>(DropReason::kNonMonotonic)], 1u);
  EXPECT_EQ(s.video[0].written, 1u);
  EXPECT_EQ(s.sonar.dropped[static_cast<int>(DropReason::kNonMonotonic)], 1u);
  EXPECT_EQ(s.sonar.dropped[static_cast<int>(DropReason::kTooLarge)], 1u);
  EXPECT_EQ(s.sonar.written, 1u);
  EXPECT_EQ(s2.video[0].dropped[static_cast<int>(DropReason::kClosed)], 1u);
  EXPECT_NE(s.ToString().find("non_monotonic=1"), std::string::npos);
}

TEST(Writer, DropPolicyCountsQueueOverflowAndNothingIsLostSilently) {
  const auto path = test::TempDir() / "overflow.mov";
  WriterOptions o;
  o.video = {{"cam0", 640, 480, 30, ""}};
  o.sonar = false;
  o.video_queue = 1;
  o.video_policy = QueuePolicy::kDrop;
  o.encoder = ProresEncoder::kKs;
  MovWriter w(path, o);
  const cv::Mat f = MakeFrame(0, 640, 480);
  int accepted = 0;
  for (int i = 0; i < 40; ++i) accepted += w.AddVideoFrame(0, Timestamp(1'000'000'000LL + i * 1'000'000LL), f);
  const WriterStats s = w.Close();
  EXPECT_LT(accepted, 40);  // a 1-frame queue cannot absorb a burst of 40 frames
  EXPECT_EQ(s.video[0].added, static_cast<uint64_t>(accepted));
  EXPECT_EQ(s.video[0].written + s.video[0].total_dropped(), 40u);
  EXPECT_EQ(s.video[0].dropped[static_cast<int>(DropReason::kQueueFull)], 40u - static_cast<uint64_t>(accepted));
  MovReader r(path);
  EXPECT_EQ(r.tracks()[0].sample_count, accepted);
}

TEST(Writer, ThreeMiBPingSurvives) {
  const auto path = test::TempDir() / "bigping.mov";
  WriterOptions o;
  o.video = {{"cam0", kW, kH, 30, ""}};
  const auto big = testing::Blob(3u << 20, 99);
  const auto odd = testing::Blob((4u << 20) + 1, 98);
  {
    MovWriter w(path, o);
    ASSERT_TRUE(w.AddVideoFrame(0, Timestamp(1'000'000'000), MakeFrame(0, kW, kH)));
    ASSERT_TRUE(w.AddSonar(Timestamp(1'010'000'000), big));
    ASSERT_TRUE(w.AddSonar(Timestamp(1'020'000'000), odd));
    ASSERT_TRUE(w.AddVideoFrame(0, Timestamp(1'033'000'000), MakeFrame(1, kW, kH)));
  }
  MovReader r(path);
  std::vector<std::shared_ptr<const std::vector<uint8_t>>> got;
  while (auto s = r.Next())
    if (auto* p = std::get_if<SonarSample>(&*s)) got.push_back(p->bytes);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(*got[0] == *big);
  EXPECT_TRUE(*got[1] == *odd);
}

TEST(Writer, OptionsValidate) {
  WriterOptions o;
  EXPECT_NO_THROW(o.Validate());  // sonar only
  o.sonar = false;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  o.video = {{"left", 161, 120, 30, ""}};
  EXPECT_THROW(o.Validate(), InvalidArgument);
  o.video = {{"left", 160, 120, 30, ""}, {"left", 160, 120, 30, ""}};
  EXPECT_THROW(o.Validate(), InvalidArgument);
  o.video = {{"left", 160, 120, 30, ""}};
  o.fragment_duration_s = 0;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  EXPECT_THROW(ParseProresProfile("ultra"), InvalidArgument);
  EXPECT_EQ(ParseProresProfile("hq"), ProresProfile::kHq);
  EXPECT_THROW(MovWriter(test::TempDir() / "no/such/dir/x.mov", WriterOptions{}), IoError);
}

}  // namespace
}  // namespace serdp::videoencoder
