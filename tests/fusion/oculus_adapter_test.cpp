#include "fusion/oculus_adapter.h"

#include <gtest/gtest.h>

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

}  // namespace serdp::fusion
