// FFmpeg's log through ours: noise at debug, data problems at warning with their meaning; a
// recording's finalize (the re-index) logs no FFmpeg warning, and ffprobe finds a pts on every
// sample of every track, the timecode tracks included.
#include <gtest/gtest.h>

#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>

#include <ctime>
#include <map>
#include <mutex>
#include <sstream>

#include "ve_test_util.h"
#include "videoencoder/ffmpeg_util.h"
#include "videoencoder/writer.h"

namespace serdp::videoencoder {
namespace {

using detail::ClassifyFfmpegLog;

TEST(FfmpegLog, NoiseIsDebugDataProblemsAreWarningsWithTheirMeaning) {
  auto c = ClassifyFfmpegLog(AV_LOG_WARNING, "[mov] Using non-standard frame rate 15/1");
  EXPECT_EQ(c.spdlog_level, spdlog::level::debug);
  EXPECT_TRUE(c.meaning.empty());
  c = ClassifyFfmpegLog(AV_LOG_WARNING, "[mov,mp4,m4a,3gp,3g2,mj2] Could not find codec parameters for stream 2");
  EXPECT_EQ(c.spdlog_level, spdlog::level::debug);
  c = ClassifyFfmpegLog(AV_LOG_WARNING, "[mov] Packet duration: 6912048000 / dts: 6912048000 is out of range");
  EXPECT_EQ(c.spdlog_level, spdlog::level::warn);
  EXPECT_NE(c.meaning.find("timing in the file is altered"), std::string::npos) << c.meaning;
  c = ClassifyFfmpegLog(AV_LOG_WARNING, "[mov] pts has no value");
  EXPECT_EQ(c.spdlog_level, spdlog::level::warn);
  EXPECT_FALSE(c.meaning.empty());
  // A data problem FFmpeg calls an error stays an error; unknown messages keep FFmpeg's level.
  EXPECT_EQ(ClassifyFfmpegLog(AV_LOG_ERROR, "[mov] Application provided invalid, non monotonically increasing dts")
                .spdlog_level,
            spdlog::level::err);
  EXPECT_EQ(ClassifyFfmpegLog(AV_LOG_WARNING, "[x] something new").spdlog_level, spdlog::level::warn);
  EXPECT_EQ(ClassifyFfmpegLog(AV_LOG_ERROR, "[x] something broken").spdlog_level, spdlog::level::err);
  EXPECT_EQ(ClassifyFfmpegLog(AV_LOG_INFO, "[x] chatter").spdlog_level, spdlog::level::debug);
}

// Keeps every message with its level.
class CaptureSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::vector<std::pair<spdlog::level::level_enum, std::string>> lines;

 protected:
  void sink_it_(const spdlog::details::log_msg& m) override {
    lines.emplace_back(m.level, std::string(m.payload.data(), m.payload.size()));
  }
  void flush_() override {}
};

// Local wall time of today at hh:00 (the timecode is local time of day).
int64_t TodayAt(int hour) {
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  tm.tm_hour = hour;
  tm.tm_min = 17;
  tm.tm_sec = 3;
  return static_cast<int64_t>(std::mktime(&tm)) * 1'000'000'000LL + 250'000'000LL;
}

TEST(FfmpegLog, FinalizeLogsNoFfmpegWarningAndEverySampleHasAPts) {
  const auto dir = test::TempDir();
  const auto path = dir / "rec.mov";
  auto sink = std::make_shared<CaptureSink>();
  auto previous = spdlog::default_logger();
  auto logger = std::make_shared<spdlog::logger>("capture", sink);
  logger->set_level(spdlog::level::debug);  // to see that the noise arrives, demoted
  spdlog::set_default_logger(logger);

  constexpr int kW = 160, kH = 120, kFrames = 20;
  // 15 fps (not a SMPTE rate) and 22:17 local time: the two cases the demo's log showed.
  ManualClock clock{Timestamp(1'000'000'000)};
  WriterOptions o;
  o.video = {{"left", kW, kH, 15.0, ""}, {"right", kW, kH, 15.0, ""}};
  o.clock = &clock;
  o.start_time = Timestamp(1'000'000'000);
  o.wall_epoch_ns = TodayAt(22);
  int pings = 0;
  {
    MovWriter w(path, o);
    for (int i = 0; i < kFrames; ++i) {
      const int64_t t = 1'000'000'000 + 30'000'000 + i * 66'666'667LL;
      for (int k = 0; k < 2; ++k)
        ASSERT_TRUE(w.AddVideoFrame(k, Timestamp(t + k * 200'000), testing::MakeFrame(i, kW, kH, 8, k + 1)));
      if (i % 2 == 0) pings += w.AddSonar(Timestamp(t + 5'000'000), testing::Blob(800 + i, i)) ? 1 : 0;
    }
    w.Close();
  }
  spdlog::set_default_logger(previous);

  std::ostringstream warned, noise;
  for (const auto& [lvl, msg] : sink->lines) {
    if (msg.rfind("ffmpeg:", 0) != 0) continue;
    if (lvl >= spdlog::level::warn) warned << msg << "\n";
    if (lvl == spdlog::level::debug) noise << msg << "\n";
  }
  EXPECT_EQ(warned.str(), "") << "FFmpeg warnings at the default level";
  // Not vacuous: the bridge saw the messages and demoted them.
  EXPECT_NE(noise.str().find("non-standard frame rate"), std::string::npos) << noise.str();
  EXPECT_NE(noise.str().find("timecode sample"), std::string::npos) << noise.str();

  // ffprobe: every sample of every track has a pts and a duration.
  const std::string packets =
      testing::Ffprobe("-show_entries packet=stream_index,pts,duration -of csv=p=0 " + path.string());
  std::map<int, int> count;
  std::istringstream in(packets);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream f(line);
    std::string idx, pts, dur;
    std::getline(f, idx, ',');
    std::getline(f, pts, ',');
    std::getline(f, dur, ',');
    EXPECT_NE(pts, "N/A") << line;
    EXPECT_NE(dur, "N/A") << line;
    if (dur != "N/A") {
      EXPECT_GT(std::stoll(dur), 0) << line;
    }
    ++count[std::stoi(idx)];
  }
  EXPECT_EQ(count[0], kFrames);
  EXPECT_EQ(count[1], kFrames);
  EXPECT_EQ(count[2], pings);
  EXPECT_EQ(count[3], 1);  // one timecode sample per video track
  EXPECT_EQ(count[4], 1);
  // The timecode survived the re-index: local 22:17:03, frame 3 of 15 (0.25 s).
  const std::string tags =
      testing::Ffprobe("-show_entries stream=index:stream_tags=timecode -of csv=p=0 " + path.string());
  EXPECT_NE(tags.find("3,22:17:03:03"), std::string::npos) << tags;
  EXPECT_NE(tags.find("4,22:17:03:03"), std::string::npos) << tags;
}

}  // namespace
}  // namespace serdp::videoencoder
