#include "fusion/oculus_adapter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "fusion/sonar_fusion.h"
#include "test_util.h"

namespace serdp::fusion {

TEST(OculusAdapter, RealPingBecomesAPolarImage) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  std::ifstream in(test::SharedDataDir() / "oculus/one_ping_8bit.raw", std::ios::binary);
  auto bytes =
      std::make_shared<std::vector<uint8_t>>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  oculus::PingView ping(bytes);
  const oculus::SonarImage img = ToPolarImage(ping);
  EXPECT_NO_THROW(img.Validate());
  EXPECT_EQ(img.n_ranges, 703);
  EXPECT_EQ(img.n_beams, 256);
  EXPECT_NEAR(img.elevation_aperture, 12.0 * M_PI / 180.0, 1e-12);  // 2.1 MHz mode
  EXPECT_NEAR(img.bearings.front(), -30.0 * M_PI / 180.0, 1e-9);
  EXPECT_NEAR(img.bearings.back(), 30.0 * M_PI / 180.0, 1e-9);
  // Values from the data README: row 0 beams 0..7 and (beam 128, range 350).
  EXPECT_EQ(img.at(0, 0), 42.f);
  EXPECT_EQ(img.at(0, 7), 46.f);
  EXPECT_EQ(img.at(350, 128), 237.f);
  double sum = 0;
  for (float v : img.intensity) sum += v;
  EXPECT_EQ(sum, 10052524.0);
  // The real tank ping has returns well above its noise floor on most beams.
  const BeamDetections det = DetectReturns(img, AcousticOptions{});
  int with_return = 0;
  for (int fr : det.first_return) with_return += fr >= 0;
  EXPECT_GT(with_return, 128);
}

// The real ping's echoes span the pulse as the simulator's do: requiring runs of
// min_run_bins = 3 (speckle filter, docs/fusion.md fourth pass) keeps its surfaces.
TEST(OculusAdapter, RealPingReturnsSurviveTheRunFilter) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  std::ifstream in(test::SharedDataDir() / "oculus/one_ping_8bit.raw", std::ios::binary);
  auto bytes =
      std::make_shared<std::vector<uint8_t>>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  const oculus::SonarImage img = ToPolarImage(oculus::PingView(bytes));
  AcousticOptions single;
  single.min_run_bins = 1;
  const BeamDetections one = DetectReturns(img, single), three = DetectReturns(img, AcousticOptions{});
  size_t strong1 = 0, strong3 = 0;
  for (size_t i = 0; i < one.strong.size(); ++i) strong1 += one.strong[i], strong3 += three.strong[i];
  std::vector<int> shift;
  int with_return = 0;
  for (int b = 0; b < img.n_beams; ++b) {
    with_return += three.first_return[b] >= 0;
    if (one.first_return[b] >= 0 && three.first_return[b] >= 0)
      shift.push_back(three.first_return[b] - one.first_return[b]);
  }
  std::sort(shift.begin(), shift.end());
  ASSERT_FALSE(shift.empty());
  std::printf(
      "real ping: strong bins %zu -> %zu with runs of 3; first return moved by median %d, p90 %d bins; "
      "%d beams with a return\n",
      strong1, strong3, shift[shift.size() / 2], shift[shift.size() * 9 / 10], with_return);
  EXPECT_GT(with_return, 128);
  EXPECT_GT(static_cast<double>(strong3), 0.8 * static_cast<double>(strong1));
}

}  // namespace serdp::fusion
