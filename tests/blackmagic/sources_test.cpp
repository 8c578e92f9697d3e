#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <fstream>
#include <thread>

#include "blackmagic/capture_source.h"
#include "core/error.h"
#include "test_util.h"

namespace serdp::blackmagic {
namespace {

constexpr char kEuroc[] = "euroc-v101-micro/mav0/cam0/data.csv";

std::vector<CaptureSample> ReadAll(SynchronizedCapture& cap) {
  std::vector<CaptureSample> out;
  while (auto s = cap.Next()) out.push_back(std::move(*s));
  return out;
}

TEST(EurocSource, StereoPairsEveryFrameAndCountsMissingFiles) {
  SERDP_REQUIRE_SHARED(kEuroc);
  ManualClock clock(Timestamp(5'000'000'000));
  SourceOptions o;
  o.clock = &clock;
  o.stereo = true;
  o.realtime = false;
  SynchronizedCapture cap(OpenSource("euroc:" + (test::SharedDataDir() / "euroc-v101-micro").string(), o));
  EXPECT_EQ(cap.info().cameras, 2);
  EXPECT_EQ(cap.info().size, cv::Size(752, 480));
  EXPECT_NEAR(cap.info().fps, 20.0, 0.01);
  const auto samples = ReadAll(cap);
  ASSERT_EQ(samples.size(), 95u);
  // cam0 and cam1 are hardware-triggered together: identical stamps.
  for (const auto& s : samples) {
    ASSERT_TRUE(s.stereo());
    EXPECT_EQ(s.skew_ns(), 0);
    EXPECT_EQ(s.frames[0].image.type(), CV_8UC1);
  }
  // t = start + (csv time - first csv time): first 1403715273262142976, second ...312143104.
  EXPECT_EQ(samples[0].t().ns, 5'000'000'000);
  EXPECT_EQ(samples[1].t().ns, 5'000'000'000 + (1403715273312143104LL - 1403715273262142976LL));
  EXPECT_EQ(samples[94].t().ns, 5'000'000'000 + (1403715277962142976LL - 1403715273262142976LL));
  EXPECT_EQ(cap.pairing_stats().pairs, 95);
  EXPECT_EQ(cap.pairing_stats().dropped(), 0);
  const auto st = cap.source_stats();
  EXPECT_EQ(st.delivered, 190);
  EXPECT_EQ(st.drops.at("missing_file"), 4);  // cam1/data.csv names 4 images that are absent
}

TEST(EurocSource, MonoReadsCam0Only) {
  SERDP_REQUIRE_SHARED(kEuroc);
  SourceOptions o;
  o.realtime = false;
  o.size = cv::Size(376, 240);
  SynchronizedCapture cap(OpenEuroc(test::SharedDataDir() / "euroc-v101-micro" / "mav0", o));
  const auto samples = ReadAll(cap);
  ASSERT_EQ(samples.size(), 95u);
  EXPECT_FALSE(samples[0].stereo());
  EXPECT_EQ(samples[0].frames[0].image.size(), cv::Size(376, 240));
  EXPECT_EQ(samples[10].frames[0].sequence, 10);
}

TEST(EurocSource, RealtimeWaitsForTheClockAndStopUnblocks) {
  SERDP_REQUIRE_SHARED(kEuroc);
  test::CountingClock clock(Timestamp(0));
  SourceOptions o;
  o.clock = &clock;
  auto src = OpenEuroc(test::SharedDataDir() / "euroc-v101-micro", o);
  // The first frame is due at once; the second 50 ms later on a clock that does not move.
  ASSERT_TRUE(src->Read().has_value());
  std::optional<VideoFrame> second;
  std::atomic<bool> returned{false};
  const int64_t polls = clock.polls();
  std::thread reader([&] {
    second = src->Read();
    returned = true;
  });
  // The reader is provably waiting (it keeps polling the clock), and still after 10 ms of the 50.
  ASSERT_TRUE(clock.WaitForPolls(polls + 5));
  clock.Advance(10'000'000);
  ASSERT_TRUE(clock.WaitForPolls(clock.polls() + 3));
  EXPECT_FALSE(returned.load());
  src->Stop();
  reader.join();
  EXPECT_FALSE(second.has_value());
}

TEST(ImageFolderSource, StereoSubfoldersAtNominalRate) {
  const auto dir = test::TempDir();
  std::filesystem::create_directories(dir / "left");
  std::filesystem::create_directories(dir / "right");
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "img_%03d.png", i);
    cv::imwrite((dir / "left" / name).string(), cv::Mat(24, 32, CV_16UC1, cv::Scalar(1000 + i)));
    cv::imwrite((dir / "right" / name).string(), cv::Mat(24, 32, CV_16UC1, cv::Scalar(2000 + i)));
  }
  std::ofstream(dir / "right" / "img_005.png") << "not a png";  // unmatched extra file
  ManualClock clock(Timestamp(42));
  SourceOptions o;
  o.clock = &clock;
  o.stereo = true;
  o.realtime = false;
  o.fps = 10;
  SynchronizedCapture cap(OpenSource("folder:" + dir.string(), o));
  EXPECT_EQ(cap.info().bit_depth, 16);
  const auto samples = ReadAll(cap);
  ASSERT_EQ(samples.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(samples[i].t().ns, 42 + i * 100'000'000LL);
    EXPECT_EQ(samples[i].frames[0].image.at<uint16_t>(0, 0), 1000 + i);  // 16-bit kept
    EXPECT_EQ(samples[i].frames[1].image.at<uint16_t>(0, 0), 2000 + i);
  }
  EXPECT_EQ(cap.source_stats().drops.at("unmatched_file"), 1);
}

TEST(ImageFolderSource, UnreadableImageIsCountedNotSilent) {
  const auto dir = test::TempDir();
  cv::imwrite((dir / "a.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  std::ofstream(dir / "b.png") << "garbage";
  cv::imwrite((dir / "c.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(4, 5, 6)));
  SourceOptions o;
  o.realtime = false;
  SynchronizedCapture cap(OpenImageFolder(dir, o));
  const auto samples = ReadAll(cap);
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[1].frames[0].image.at<cv::Vec3b>(0, 0), cv::Vec3b(4, 5, 6));
  EXPECT_EQ(cap.source_stats().drops.at("read_error"), 1);
}

TEST(VideoFileSource, SideBySideStereoSplitAndContainerTimes) {
  const auto file = (test::TempDir() / "sbs.avi").string();
  {
    cv::VideoWriter w(file, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, cv::Size(128, 48));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 10; ++i) {
      cv::Mat f(48, 128, CV_8UC3);
      f(cv::Rect(0, 0, 64, 48)).setTo(cv::Scalar(50, 50, 50));
      f(cv::Rect(64, 0, 64, 48)).setTo(cv::Scalar(200, 200, 200));
      w.write(f);
    }
  }
  ManualClock clock(Timestamp(1'000));
  SourceOptions o;
  o.clock = &clock;
  o.stereo = true;
  o.realtime = false;
  SynchronizedCapture cap(OpenSource("video:" + file, o));
  EXPECT_EQ(cap.info().size, cv::Size(64, 48));
  EXPECT_NEAR(cap.info().fps, 25.0, 1e-6);
  const auto samples = ReadAll(cap);
  ASSERT_EQ(samples.size(), 10u);
  for (size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(samples[i].skew_ns(), 0);
    EXPECT_NEAR(cv::mean(samples[i].frames[0].image)[0], 50, 3);
    EXPECT_NEAR(cv::mean(samples[i].frames[1].image)[0], 200, 3);
    if (i > 0) {
      EXPECT_NEAR(static_cast<double>(samples[i].t() - samples[i - 1].t()), 40e6, 1e6);
    }
  }
}

TEST(SourceFactory, RejectsBadSpecsWithClearErrors) {
  SourceOptions o;
  EXPECT_THROW(OpenSource("camera:0", o), InvalidArgument);
  EXPECT_THROW(OpenSource("folder:", o), InvalidArgument);
  EXPECT_THROW(OpenSource("folder:/nonexistent/dir", o), IoError);
  EXPECT_THROW(OpenSource("euroc:/nonexistent/dir", o), IoError);
  EXPECT_THROW(OpenSource("video:/nonexistent.mov", o), IoError);
  EXPECT_THROW(OpenSource("decklink:x", o), InvalidArgument);
  o.fps = -1;
  EXPECT_THROW(o.Validate(), InvalidArgument);
}

}  // namespace
}  // namespace serdp::blackmagic
