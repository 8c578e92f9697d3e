#include <gtest/gtest.h>

#include "blackmagic/stereo_pairer.h"
#include "core/error.h"

namespace serdp::blackmagic {
namespace {

VideoFrame F(int camera, int64_t t_ns) {
  VideoFrame f;
  f.camera = camera;
  f.t = Timestamp(t_ns);
  f.image = cv::Mat(2, 2, CV_8UC1, cv::Scalar(camera));
  return f;
}

constexpr int64_t kMs = 1'000'000;

TEST(StereoPairer, PairsWithinToleranceInEitherArrivalOrder) {
  StereoPairer p;
  // 30 fps; right lags left by 3 ms, and arrives first every other instant.
  std::vector<CaptureSample> out;
  for (int i = 0; i < 30; ++i) {
    const int64_t t = i * 33 * kMs;
    auto add = [&](VideoFrame f) {
      for (auto& s : p.Add(std::move(f))) out.push_back(std::move(s));
    };
    if (i % 2) {
      add(F(1, t + 3 * kMs));
      add(F(0, t));
    } else {
      add(F(0, t));
      add(F(1, t + 3 * kMs));
    }
  }
  ASSERT_EQ(out.size(), 30u);
  for (size_t i = 0; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].stereo());
    EXPECT_EQ(out[i].frames[0].camera, 0);
    EXPECT_EQ(out[i].frames[1].camera, 1);
    EXPECT_EQ(out[i].frames[0].t.ns, static_cast<int64_t>(i) * 33 * kMs);
    EXPECT_EQ(out[i].skew_ns(), 3 * kMs);
  }
  EXPECT_EQ(p.stats().pairs, 30);
  EXPECT_EQ(p.stats().dropped(), 0);
  EXPECT_EQ(p.stats().max_skew_ns, 3 * kMs);
}

TEST(StereoPairer, SkewBeyondToleranceIsNeverMerged) {
  StereoPairer p;  // 1/120 s = 8.333 ms
  // Right is 9 ms late: outside tolerance, so nothing pairs.
  int pairs = 0;
  for (int i = 0; i < 10; ++i) {
    pairs += static_cast<int>(p.Add(F(0, i * 33 * kMs)).size());
    pairs += static_cast<int>(p.Add(F(1, i * 33 * kMs + 9 * kMs)).size());
  }
  p.Flush();
  EXPECT_EQ(pairs, 0);
  EXPECT_EQ(p.stats().pairs, 0);
  EXPECT_EQ(p.stats().unpaired[0] + p.stats().unpaired[1], 20);
}

TEST(StereoPairer, ToleranceBoundaryIsInclusive) {
  PairerOptions o;
  o.tolerance_ns = 8 * kMs;
  StereoPairer p(o);
  EXPECT_EQ(p.Add(F(0, 100 * kMs)).size(), 0u);
  EXPECT_EQ(p.Add(F(1, 108 * kMs)).size(), 1u);
  EXPECT_EQ(p.Add(F(0, 200 * kMs)).size(), 0u);
  EXPECT_EQ(p.Add(F(1, 208 * kMs + 1)).size(), 0u);
  p.Flush();
  EXPECT_EQ(p.stats().pairs, 1);
  EXPECT_EQ(p.stats().unpaired[0], 1);
  EXPECT_EQ(p.stats().unpaired[1], 1);
}

TEST(StereoPairer, MissingFramesAreCountedPerCamera) {
  StereoPairer p;
  std::vector<CaptureSample> out;
  // Left skips instant 3, right skips instants 5 and 6.
  for (int i = 0; i < 10; ++i) {
    const int64_t t = i * 50 * kMs;
    if (i != 3)
      for (auto& s : p.Add(F(0, t))) out.push_back(std::move(s));
    if (i != 5 && i != 6)
      for (auto& s : p.Add(F(1, t + kMs))) out.push_back(std::move(s));
  }
  p.Flush();
  ASSERT_EQ(out.size(), 7u);
  for (const auto& s : out) EXPECT_EQ(s.frames[1].t - s.frames[0].t, kMs);
  EXPECT_EQ(p.stats().unpaired[0], 2);  // left frames at instants 5 and 6
  EXPECT_EQ(p.stats().unpaired[1], 1);  // right frame at instant 3
  EXPECT_EQ(p.stats().late[0] + p.stats().late[1], 0);
}

TEST(StereoPairer, OutOfOrderFrameIsLate) {
  StereoPairer p;
  p.Add(F(0, 100 * kMs));
  p.Add(F(1, 100 * kMs));
  EXPECT_EQ(p.Add(F(1, 99 * kMs)).size(), 0u);   // older than the previous right frame
  EXPECT_EQ(p.Add(F(0, 100 * kMs)).size(), 0u);  // duplicate time
  EXPECT_EQ(p.stats().late[0], 1);
  EXPECT_EQ(p.stats().late[1], 1);
  EXPECT_EQ(p.stats().pairs, 1);
}

TEST(StereoPairer, DeadCameraBoundsPendingFrames) {
  PairerOptions o;
  o.max_pending = 4;
  StereoPairer p(o);
  for (int i = 0; i < 100; ++i) p.Add(F(0, i * 33 * kMs));
  EXPECT_EQ(p.pending(0), 4u);
  EXPECT_EQ(p.stats().unpaired[0], 96);
  p.Flush();
  EXPECT_EQ(p.stats().unpaired[0], 100);
}

TEST(StereoPairer, PrefersTheCloserPartner) {
  // Loose tolerance (20 ms) at 60 fps: a right frame could pair with two left frames.
  PairerOptions o;
  o.tolerance_ns = 20 * kMs;
  StereoPairer p(o);
  std::vector<CaptureSample> out;
  for (auto f : {F(1, 0), F(1, 17 * kMs), F(0, 16 * kMs)})
    for (auto& s : p.Add(f)) out.push_back(std::move(s));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].skew_ns(), kMs);
  EXPECT_EQ(p.stats().unpaired[1], 1);
}

TEST(StereoPairer, ValidatesOptions) {
  PairerOptions o;
  o.tolerance_ns = -1;
  EXPECT_THROW(StereoPairer{o}, InvalidArgument);
  StereoPairer p;
  EXPECT_THROW(p.Add(F(2, 0)), InvalidArgument);
}

}  // namespace
}  // namespace serdp::blackmagic
