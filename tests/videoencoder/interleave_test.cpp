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
  for (size_t i = 0; i < pk.size(); ++i) {
    if (pk[i].stream != sonar_stream) continue;
    EXPECT_LT(pk[i].pos, last_video_pos) << "sonar at " << pk[i].pts << " s written after the last video sample";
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

}  // namespace
}  // namespace serdp::videoencoder
