#include "blackmagic/camera_keys.h"

#include <gtest/gtest.h>

namespace serdp::blackmagic {
namespace {

using Bytes = std::vector<uint8_t>;

// Expected bytes: the libbmsdi helper packets of the original recorder (camera 1), from the
// reference tables, with the destination byte changed where noted.
TEST(CameraKeys, OriginalKeyBindingsProduceTheDocumentedPackets) {
  CollectingCameraControl out;
  CameraKeyController keys(out, kCameraLeft);
  EXPECT_TRUE(keys.HandleKey('['));
  EXPECT_TRUE(keys.HandleKey(']'));
  EXPECT_TRUE(keys.HandleKey('f'));
  EXPECT_TRUE(keys.HandleKey('w'));
  EXPECT_TRUE(keys.HandleKey('e'));
  EXPECT_TRUE(keys.HandleKey('t'));
  EXPECT_TRUE(keys.HandleKey('9'));
  const auto p = out.packets();
  ASSERT_EQ(p.size(), 7u);
  EXPECT_EQ(p[0], (Bytes{0x01, 0x06, 0x00, 0x00, 0x00, 0x00, 0x80, 0x01, 0x66, 0x00, 0x00, 0x00}));
  EXPECT_EQ(p[1], (Bytes{0x01, 0x06, 0x00, 0x00, 0x00, 0x00, 0x80, 0x01, 0x9A, 0xFF, 0x00, 0x00}));
  EXPECT_EQ(p[2], (Bytes{0x01, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00}));
  EXPECT_EQ(p[3], (Bytes{0x01, 0x04, 0x00, 0x00, 0x01, 0x03, 0x00, 0x00}));
  EXPECT_EQ(p[4], (Bytes{0x01, 0x04, 0x00, 0x00, 0x01, 0x04, 0x00, 0x00}));
  EXPECT_EQ(p[5], (Bytes{0x01, 0x08, 0x00, 0x00, 0x01, 0x02, 0x02, 0x01, 0xF4, 0x01, 0x00, 0x00}));
  EXPECT_EQ(p[6], (Bytes{0x01, 0x06, 0x00, 0x00, 0x03, 0x00, 0x02, 0x00, 0x03, 0x00, 0x00, 0x00}));
}

TEST(CameraKeys, OrdinalsAndGainAreStatefulAndClamped) {
  CollectingCameraControl out;
  CameraKeyController keys(out, kCameraRight);
  for (int i = 0; i < 3; ++i) keys.HandleKey('\'');  // aperture 0 -> 3
  EXPECT_EQ(keys.aperture_ordinal(), 3);
  EXPECT_EQ(out.packets().back(), (Bytes{0x02, 0x06, 0x00, 0x00, 0x00, 0x04, 0x02, 0x00, 0x03, 0x00, 0x00, 0x00}));
  for (int i = 0; i < 5; ++i) keys.HandleKey(';');
  EXPECT_EQ(keys.aperture_ordinal(), 0);  // clamped at 0
  keys.HandleKey('/');                    // exposure starts at 10
  EXPECT_EQ(out.packets().back(), (Bytes{0x02, 0x06, 0x00, 0x00, 0x01, 0x06, 0x02, 0x00, 0x09, 0x00, 0x00, 0x00}));
  EXPECT_EQ(keys.sensor_gain(), 4);  // 0 dB
  for (int i = 0; i < 4; ++i) keys.HandleKey('z');
  EXPECT_EQ(keys.sensor_gain(), 16);  // clamped at +12 dB
  EXPECT_EQ(out.packets().back(), (Bytes{0x02, 0x05, 0x00, 0x00, 0x01, 0x01, 0x01, 0x00, 0x10, 0x00, 0x00, 0x00}));
}

TEST(CameraKeys, ModeKeySendsOneGroupWithThreeMessagesToAllCameras) {
  CollectingCameraControl out;
  CameraKeyController keys(out);  // default destination: all cameras
  EXPECT_EQ(keys.destination(), kCameraAll);
  keys.HandleKey('1');
  ASSERT_EQ(out.total(), 1);
  const Bytes expect = {0xFF, 0x09, 0x00, 0x00, 0x01, 0x00, 0x01, 0x00, 0x1E, 0x01, 0x03, 0x00, 0x00, 0x00,
                        0x00, 0x00, 0xFF, 0x05, 0x00, 0x00, 0x06, 0x00, 0x01, 0x00, 0x01, 0x00, 0x00, 0x00,
                        0xFF, 0x05, 0x00, 0x00, 0x01, 0x0A, 0x01, 0x00, 0x02, 0x00, 0x00, 0x00};
  EXPECT_EQ(out.packets()[0], expect);
}

TEST(CameraKeys, DestinationCyclesAndOtherKeysAreIgnored) {
  CollectingCameraControl out;
  CameraKeyController keys(out);
  EXPECT_TRUE(keys.HandleKey('c'));
  EXPECT_EQ(keys.destination(), kCameraLeft);
  EXPECT_TRUE(keys.HandleKey('c'));
  EXPECT_EQ(keys.destination(), kCameraRight);
  EXPECT_TRUE(keys.HandleKey('c'));
  EXPECT_EQ(keys.destination(), kCameraAll);
  EXPECT_FALSE(keys.HandleKey('q'));
  EXPECT_FALSE(keys.HandleKey('\\'));
  EXPECT_FALSE(keys.HandleKey(-1));
  EXPECT_EQ(out.total(), 0);
  // Preview does not change state.
  EXPECT_FALSE(keys.Preview('\'').empty());
  EXPECT_EQ(keys.aperture_ordinal(), 0);
}

}  // namespace
}  // namespace serdp::blackmagic
