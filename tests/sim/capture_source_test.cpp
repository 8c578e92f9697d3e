#include "sim/capture_source.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "blackmagic/capture_source.h"
#include "test_util.h"

namespace serdp::sim {
using blackmagic::SourceOptions;
using blackmagic::SynchronizedCapture;
using blackmagic::VideoFrame;
namespace {

TEST(SimCaptureSource, StereoPairsCarryTheHeadsFrameTimes) {
  ManualClock clock(Timestamp(1'000'000'000));
  SensorHeadOptions ho;
  ho.scene.tank.texture_resolution = 0.004;  // fast scene build
  ho.cameras.width = 160;
  ho.cameras.height = 120;
  ho.cameras.fps = 20;
  auto head = std::make_shared<SensorHead>(ho, clock);
  SourceOptions o;
  o.clock = &clock;
  o.stereo = true;
  o.realtime = false;
  SynchronizedCapture cap(OpenSimCamera(head, o));
  EXPECT_EQ(cap.info().size, cv::Size(160, 120));
  EXPECT_TRUE(cap.info().live);
  for (int k = 0; k < 4; ++k) {
    auto s = cap.Next();
    ASSERT_TRUE(s.has_value());
    ASSERT_TRUE(s->stereo());
    EXPECT_EQ(s->t(), head->FrameTime(k));
    EXPECT_EQ(s->skew_ns(), 0);
    EXPECT_EQ(s->frames[0].image.size(), cv::Size(160, 120));
    // Two different viewpoints: the images differ.
    EXPECT_GT(cv::norm(s->frames[0].image, s->frames[1].image, cv::NORM_L1), 0.0);
  }
  EXPECT_EQ(head->FrameTime(1) - head->FrameTime(0), 50'000'000);
  ASSERT_NE(cap.source().camera_control(), nullptr);
}

TEST(SimCaptureSource, RealtimeReadIsInterruptedByStop) {
  test::CountingClock clock(Timestamp(0));
  SensorHeadOptions ho;
  ho.scene.tank.texture_resolution = 0.004;  // fast scene build
  ho.cameras.width = 64;
  ho.cameras.height = 48;
  auto head = std::make_shared<SensorHead>(ho, clock);
  SourceOptions o;
  o.clock = &clock;
  auto src = OpenSimCamera(head, o);
  ASSERT_TRUE(src->Read().has_value());  // frame 0 is due at start
  std::optional<VideoFrame> f;
  std::atomic<bool> returned{false};
  const int64_t polls = clock.polls();
  std::thread t([&] {
    f = src->Read();  // frame 1 never becomes due
    returned = true;
  });
  // Stop() only once the reader is provably waiting for frame 1: it keeps polling the clock.
  ASSERT_TRUE(clock.WaitForPolls(polls + 5));
  EXPECT_FALSE(returned.load());
  src->Stop();
  t.join();
  EXPECT_FALSE(f.has_value());
}

TEST(SimCaptureSource, DefaultHeadTakesTheRequestedSizeAndRate) {
  ManualClock clock(Timestamp(0));
  SourceOptions o;
  o.clock = &clock;
  o.size = cv::Size(96, 64);
  o.fps = 12;
  o.realtime = false;
  auto src = OpenDefaultSimCamera(o);
  EXPECT_EQ(src->info().size, cv::Size(96, 64));
  EXPECT_EQ(src->info().fps, 12);
  EXPECT_EQ(src->info().cameras, 1);
  const auto a = src->Read(), b = src->Read();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->image.size(), cv::Size(96, 64));
  EXPECT_EQ(b->t - a->t, 1'000'000'000 / 12);
  const SensorHeadOptions ho = CaptureHeadOptions(cv::Size(96, 64), 12);
  EXPECT_FALSE(ho.realtime) << "the capture source paces itself";
  EXPECT_EQ(ho.cameras.width, 96);
  EXPECT_EQ(ho.cameras.fps, 12);
}

}  // namespace
}  // namespace serdp::sim
