#include "blackmagic/v210.h"

#include <gtest/gtest.h>

#include "blackmagic/camera_control.h"
#include "blackmagic/decklink.h"
#include "core/error.h"

namespace serdp::blackmagic {
namespace {

TEST(V210, RowBytesFollowThe48PixelBlocks) {
  EXPECT_EQ(V210RowBytes(1920), 5120u);  // the DeckLink 1080p row size
  EXPECT_EQ(V210RowBytes(1280), 3456u);
  EXPECT_EQ(V210RowBytes(48), 128u);
  EXPECT_EQ(V210RowBytes(50), 256u);
}

TEST(V210, UnpacksTheDocumentedFieldOrder) {
  // One 6-pixel group: w0 = Cb0 Y0 Cr0, w1 = Y1 Cb1 Y2, w2 = Cr1 Y3 Cb2, w3 = Y4 Cr2 Y5.
  std::vector<uint8_t> row(V210RowBytes(6), 0);
  auto put = [&](int word, uint32_t a, uint32_t b, uint32_t c) {
    const uint32_t v = a | (b << 10) | (c << 20);
    for (int k = 0; k < 4; ++k) row[static_cast<size_t>(4 * word + k)] = static_cast<uint8_t>(v >> (8 * k));
  };
  put(0, 100, 200, 300);   // Cb0 Y0 Cr0
  put(1, 201, 101, 202);   // Y1 Cb1 Y2
  put(2, 301, 203, 102);   // Cr1 Y3 Cb2
  put(3, 204, 302, 1023);  // Y4 Cr2 Y5
  const cv::Mat m = UnpackV210(row.data(), 6, 1, row.size());
  ASSERT_EQ(m.type(), CV_16UC2);
  const auto* p = m.ptr<uint16_t>(0);
  const uint16_t expect[12] = {200, 100, 201, 300, 202, 101, 203, 301, 204, 102, 1023, 302};
  for (int i = 0; i < 12; ++i) EXPECT_EQ(p[i], expect[i]) << "component " << i;
}

TEST(V210, RoundTripKeepsAllTenBits) {
  cv::Mat yc(7, 1920, CV_16UC2);
  cv::RNG rng(7);
  rng.fill(yc, cv::RNG::UNIFORM, 0, 1024);
  const auto bytes = PackV210(yc);
  ASSERT_EQ(bytes.size(), 7u * 5120u);
  const cv::Mat back = UnpackV210(bytes.data(), 1920, 7, 5120);
  EXPECT_EQ(cv::norm(yc, back, cv::NORM_INF), 0.0);
}

TEST(V210, Bt709VideoRangeToBgr16) {
  cv::Mat yc(1, 4, CV_16UC2);
  auto* p = yc.ptr<uint16_t>(0);
  // Pixels 0-1: white (Y 940, neutral chroma); pixels 2-3: black (Y 64).
  const uint16_t v[8] = {940, 512, 940, 512, 64, 512, 64, 512};
  std::copy(v, v + 8, p);
  const cv::Mat bgr = YCbCr422ToBgr16(yc);
  ASSERT_EQ(bgr.type(), CV_16UC3);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(bgr.at<cv::Vec3w>(0, 0)[c], 65535);
    EXPECT_EQ(bgr.at<cv::Vec3w>(0, 3)[c], 0);
  }
  // A 10-bit step of Y (one code) is visible in the 16-bit output: no 8-bit truncation.
  const uint16_t v2[8] = {500, 512, 501, 512, 64, 512, 64, 512};
  std::copy(v2, v2 + 8, p);
  const cv::Mat b2 = YCbCr422ToBgr16(yc);
  EXPECT_GT(b2.at<cv::Vec3w>(0, 1)[1], b2.at<cv::Vec3w>(0, 0)[1]);
  EXPECT_NEAR(b2.at<cv::Vec3w>(0, 1)[1] - b2.at<cv::Vec3w>(0, 0)[1], 65535.0 / 876.0, 1.0);
}

TEST(V210, RejectsBadGeometry) {
  std::vector<uint8_t> row(128, 0);
  EXPECT_THROW(UnpackV210(row.data(), 7, 1, 128), InvalidArgument);
  EXPECT_THROW(UnpackV210(row.data(), 64, 1, 128), InvalidArgument);
}

TEST(CameraControl, CollectsAndBoundsPackets) {
  CollectingCameraControl out(2);
  out.Send({0x01, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00});
  out.Send({0x02, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00});
  out.Send({0xFF, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00});
  EXPECT_EQ(out.total(), 3);
  const auto kept = out.packets();
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0][0], 2);
  EXPECT_EQ(kept[1][0], 255);
  EXPECT_EQ(HexBytes(kept[1]), "ff 04 00 00 00 01 00 00");
  EXPECT_THROW(out.Send({}), InvalidArgument);
  EXPECT_THROW(out.Send(std::vector<uint8_t>(256, 0)), InvalidArgument);
}

TEST(DeckLink, StubReportsMissingSdkClearly) {
  if (DeckLinkCompiled()) GTEST_SKIP() << "built with the DeckLink SDK; needs hardware";
  DeckLinkOptions o;
  try {
    OpenDeckLink(o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("DeckLink"), std::string::npos) << e.what();
  }
  o.mode = "1080p31";
  EXPECT_THROW(o.Validate(), InvalidArgument);
}

}  // namespace
}  // namespace serdp::blackmagic
