#include "videoencoder/gpmf.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "ve_test_util.h"

namespace serdp::videoencoder {
namespace {

uint32_t U32(const std::vector<uint8_t>& b, size_t o) {
  return (uint32_t{b[o]} << 24) | (uint32_t{b[o + 1]} << 16) | (uint32_t{b[o + 2]} << 8) | b[o + 3];
}
std::string Key(const std::vector<uint8_t>& b, size_t o) {
  return std::string(b.begin() + static_cast<long>(o), b.begin() + static_cast<long>(o) + 4);
}

// The layout the original gpmf-write calls produced for a 24-byte ping (reference §2).
TEST(Gpmf, GoldenLayoutOf24BytePing) {
  std::vector<uint8_t> ping(24);
  for (size_t i = 0; i < ping.size(); ++i) ping[i] = static_cast<uint8_t>(0xA0 + i);
  GpmfSonarEncoder enc;
  const auto p = enc.Encode(ping, 1600000000000000ull);
  std::vector<uint8_t> golden;
  auto put = [&](std::initializer_list<int> v) {
    for (int x : v) golden.push_back(static_cast<uint8_t>(x));
  };
  auto str = [&](const char* s) {
    for (; *s; ++s) golden.push_back(static_cast<uint8_t>(*s));
  };
  // clang-format off
  str("DEVC"); put({0x00, 0x01, 0x00, 0x8C});
  str("DVID"); put({'L', 0x04, 0x00, 0x01, 0xAA, 0x00, 0x00, 0x01});
  str("DVNM"); put({'c', 0x01, 0x00, 0x0B}); str("OculusSonar"); put({0});
  str("STRM"); put({0x00, 0x01, 0x00, 0x64});
  str("STMP"); put({'J', 0x08, 0x00, 0x01, 0x00, 0x05, 0xAF, 0x31, 0x07, 0xA4, 0x00, 0x00});
  str("TSMP"); put({'L', 0x04, 0x00, 0x01, 0x00, 0x00, 0x00, 0x06});
  str("STNM"); put({'c', 0x0E, 0x00, 0x01}); str("Oculus MB1200d"); put({0, 0});
  str("STPS"); put({'J', 0x08, 0x00, 0x01, 0x00, 0x05, 0xAF, 0x31, 0x07, 0xA4, 0x00, 0x00});
  str("OCUS"); put({'L', 0x04, 0x00, 0x06});
  // clang-format on
  golden.insert(golden.end(), ping.begin(), ping.end());
  ASSERT_EQ(golden.size(), 148u);
  EXPECT_EQ(p, golden);
  const auto p2 = enc.Encode(ping, 1600000000100000ull);
  EXPECT_EQ(U32(p2, 72), 12u);  // TSMP accumulates across the recording
  const auto d = DecodeGpmfPing(p);
  EXPECT_EQ(d.ping, ping);
  EXPECT_EQ(d.timestamp_us, 1600000000000000ull);
  EXPECT_EQ(d.total_samples, 6u);
}

TEST(Gpmf, RealPingHeadersMatchOriginal) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  const auto ping = testing::ReadFileBytes(test::SharedDataDir() / "oculus/one_ping_8bit.raw");
  ASSERT_EQ(ping->size(), 182016u);
  GpmfSonarEncoder enc;
  const auto p = enc.Encode(*ping, 1);
  ASSERT_EQ(p.size(), 182140u);  // 124 bytes of GPMF overhead, as the original
  EXPECT_EQ(Key(p, 0), "DEVC");
  EXPECT_EQ(U32(p, 4), 0x0004B1DDu);
  EXPECT_EQ(Key(p, 40), "STRM");
  EXPECT_EQ(U32(p, 44), 0x0004B1D3u);
  EXPECT_EQ(Key(p, 116), "OCUS");
  EXPECT_EQ(U32(p, 120), (uint32_t{'L'} << 24) | 0x0004B1C0u);
  EXPECT_EQ(DecodeGpmfPing(p).ping, *ping);
  EXPECT_FALSE(DecodeGpmfPing(p).exact_size);  // original layout, no OCSZ
}

// Pings beyond gpmf-write's 262 140-byte limit: bigger struct sizes, exact length in OCSZ.
TEST(Gpmf, LargePingsRoundTripLosslessly) {
  for (size_t n : {262140ul, 262141ul, 262144ul, 3ul << 20, (4ul << 20) + 3, kGpmfMaxPingBytes}) {
    const auto ping = testing::Blob(n, static_cast<uint32_t>(n));
    GpmfSonarEncoder enc;
    const auto p = enc.Encode(*ping, 42);
    const auto d = DecodeGpmfPing(p);
    ASSERT_EQ(d.ping.size(), n) << n;
    EXPECT_TRUE(d.ping == *ping) << n;
    EXPECT_EQ(d.timestamp_us, 42u);
    EXPECT_LT(p.size(), n + 1024) << "overhead for " << n;  // headers + padding to struct sizes
    EXPECT_EQ(p.size() % 4, 0u);
    if (n % 4 != 0) {
      EXPECT_TRUE(d.exact_size) << n;
    }
    if (n == 262140) {
      EXPECT_FALSE(d.exact_size);  // still the original layout
    }
  }
  GpmfSonarEncoder enc;
  const auto big = testing::Blob(kGpmfMaxPingBytes + 1, 3);
  EXPECT_THROW(enc.Encode(*big, 0), InvalidArgument);
}

TEST(Gpmf, OriginalPaddingIsTrimmedByTheOculusHeader) {
  // A 21-byte Oculus message (payloadSize 5) padded to 24 by the original recorder.
  std::vector<uint8_t> msg(21, 0x11);
  msg[0] = 0x53;
  msg[1] = 0x4F;
  msg[10] = 5;
  msg[11] = msg[12] = msg[13] = 0;
  std::vector<uint8_t> padded = msg;
  padded.resize(24, 0);
  auto p = GpmfSonarEncoder().Encode(padded, 7);  // multiple of 4: original layout, no OCSZ
  EXPECT_EQ(DecodeGpmfPing(p).ping, msg);
  p = GpmfSonarEncoder().Encode(msg, 7);  // ours keeps exact sizes
  EXPECT_EQ(DecodeGpmfPing(p).ping, msg);
}

TEST(Gpmf, CorruptPayloadsGiveFormatErrors) {
  std::vector<uint8_t> ping(40, 1);
  auto p = GpmfSonarEncoder().Encode(ping, 1);
  EXPECT_THROW(DecodeGpmfPing(std::vector<uint8_t>(p.begin(), p.begin() + 60)), FormatError);
  auto q = p;
  q[0] = 'X';
  EXPECT_THROW(DecodeGpmfPing(q), FormatError);
  auto r = p;
  r[r.size() - ping.size() - 8] = 'X';  // OCUS renamed: no ping inside
  EXPECT_THROW(DecodeGpmfPing(r), FormatError);
  EXPECT_THROW(DecodeGpmfPing(std::vector<uint8_t>{}), FormatError);
}

}  // namespace
}  // namespace serdp::videoencoder
