// Sonar at 10 Hz + video at 30 fps for 20 s: sonar must sit among the video samples of the
// same time in the file (the original wrote late sonar as a block at the end).
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

#include "ve_test_util.h"
#include "videoencoder/writer.h"

namespace serdp::videoencoder {
namespace {

struct Pkt {
  int stream;
  double pts;
  int64_t pos;
};

void CheckInterleaving(const std::filesystem::path& path, int sonar_stream, double max_gap_s) {
  int rc = 0;
  const std::string out =
      testing::Ffprobe("-show_entries packet=stream_index,pts_time,pos -of csv=p=0 " + path.string(), &rc);
  ASSERT_EQ(rc, 0);
  std::vector<Pkt> pk;
  for (const auto& row : testing::Csv(out)) {
    ASSERT_EQ(row.size(), 3u);
    const int s = std::stoi(row[0]);
    if (s > sonar_stream) continue;  // tmcd
    pk.push_back({s, std::stod(row[1]), std::stoll(row[2])});
  }
  std::sort(pk.begin(), pk.end(), [](const Pkt& a, const Pkt& b) { return a.pos < b.pos; });
  int64_t last_video_pos = -1;
  int sonar = 0, video = 0;
  for (const auto& p : pk) {
    if (p.stream != sonar_stream) {
      last_video_pos = std::max(last_video_pos, p.pos);
      ++video;
    } else {
      ++sonar;
    }
  }
  EXPECT_EQ(video, 2 * 600);
  EXPECT_EQ(sonar, 200);
  double worst = 0;
  int sonar_after_video = 0;
  for (size_t i = 0; i < pk.size(); ++i) {
    if (pk[i].stream != sonar_stream) continue;
    // The muxer keeps each track's newest sample until the fragment ends, so at most the last
    // ping may follow the last video sample (no block of late sonar at the end).
    if (pk[i].pos > last_video_pos) ++sonar_after_video;
    // The video samples next to it in file order, before and after.
    for (int dir : {-1, 1}) {
      for (long j = static_cast<long>(i) + dir; j >= 0 && j < static_cast<long>(pk.size()); j += dir) {
        if (pk[static_cast<size_t>(j)].stream == sonar_stream) continue;
        const double gap = std::abs(pk[static_cast<size_t>(j)].pts - pk[i].pts);
        worst = std::max(worst, gap);
        EXPECT_LE(gap, max_gap_s) << "sonar at " << pk[i].pts << " s next to video at "
                                  << pk[static_cast<size_t>(j)].pts;
        break;
      }
    }
  }
  EXPECT_LE(sonar_after_video, 1) << path;
  std::cout << path.filename() << ": worst sonar-to-neighbouring-video gap in file order " << worst << " s\n";
}

TEST(Interleave, SonarTenHzVideoThirtyFpsTwentySeconds) {
  const auto dir = test::TempDir();
  for (bool indexed : {true, false}) {
    const auto path = dir / (indexed ? "indexed.mov" : "fragmented.mov");
    WriterOptions o;
    o.video = {{"left", 160, 120, 30, ""}, {"right", 160, 120, 30, ""}};
    o.finalize_indexed = indexed;
    o.start_time = Timestamp(0);
    const cv::Mat f = testing::MakeFrame(0, 160, 120);
    const auto ping = testing::Blob(2000, 5);
    {
      MovWriter w(path, o);
      // Sonar runs 0.4 s ahead of video start and its pings arrive between frames.
      for (int i = 0; i < 600; ++i) {
        const int64_t t = 400'000'000LL + i * 33'333'333LL;
        ASSERT_TRUE(w.AddVideoFrame(0, Timestamp(t), f));
        ASSERT_TRUE(w.AddVideoFrame(1, Timestamp(t + 200'000), f));
        if (i % 3 == 0) {
          ASSERT_TRUE(w.AddSonar(Timestamp((i / 3) * 100'000'000LL + 17'000'000), ping));
        }
      }
      const auto s = w.Close();
      EXPECT_EQ(s.sonar.written, 200u);
    }
    CheckInterleaving(path, 2, 0.5);
  }
}

// Sonar that keeps coming while the video stalls (1.2 s mid-recording) and after the last video
// frame (1.4 s) must all be in the file. FFmpeg 5.1's mov muxer with frag_interleave loses the
// samples of a fragment without a first-stream sample; the writer never cuts such a fragment.
TEST(Interleave, SonarDuringVideoStallAndAfterLastFrameIsKept) {
  const auto dir = test::TempDir();
  for (bool indexed : {true, false}) {
    const auto path = dir / (indexed ? "indexed.mov" : "fragmented.mov");
    WriterOptions o;
    o.video = {{"left", 160, 120, 30, ""}, {"right", 160, 120, 30, ""}};
    o.finalize_indexed = indexed;
    o.start_time = Timestamp(0);
    const cv::Mat f = testing::MakeFrame(0, 160, 120);
    const auto ping = testing::Blob(2000, 5);
    WriterStats s;
    {
      MovWriter w(path, o);
      int64_t next_ping = 5'000'000;
      const int64_t video_end = 4'000'000'000LL, sonar_end = 5'400'000'000LL;
      for (int64_t t = 0; t < video_end; t += 33'333'333) {
        for (; next_ping <= t; next_ping += 100'000'000) ASSERT_TRUE(w.AddSonar(Timestamp(next_ping), ping));
        if (t >= 1'500'000'000 && t < 2'700'000'000LL) continue;  // video stall
        ASSERT_TRUE(w.AddVideoFrame(0, Timestamp(t), f));
        ASSERT_TRUE(w.AddVideoFrame(1, Timestamp(t + 100'000), f));
      }
      for (; next_ping < sonar_end; next_ping += 100'000'000) ASSERT_TRUE(w.AddSonar(Timestamp(next_ping), ping));
      s = w.Close();
    }
    EXPECT_EQ(s.sonar.written, 54u);
    EXPECT_EQ(s.sonar.total_dropped(), 0u);
    int rc = 0;
    const std::string out =
        testing::Ffprobe("-show_entries packet=stream_index,pts_time -of csv=p=0 " + path.string(), &rc);
    ASSERT_EQ(rc, 0);
    int64_t sonar = 0, video = 0;
    double last_ping = 0;
    for (const auto& row : testing::Csv(out)) {
      ASSERT_EQ(row.size(), 2u);
      if (row[0] == "2") {
        ++sonar;
        last_ping = std::stod(row[1]);
      } else if (row[0] == "0" || row[0] == "1") {
        ++video;
      }
    }
    EXPECT_EQ(sonar, static_cast<int64_t>(s.sonar.written)) << path;
    EXPECT_EQ(video, static_cast<int64_t>(s.video[0].written + s.video[1].written)) << path;
    EXPECT_NEAR(last_ping, 5.305, 0.001) << path;
  }
}

}  // namespace
}  // namespace serdp::videoencoder
