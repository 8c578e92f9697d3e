// VANC embedding: 10-bit words with parity, checksum, v210 packing, and the reverse.
#include <gtest/gtest.h>

#include <bit>

#include "bmsdi/bmsdi.h"

namespace serdp::bmsdi {
namespace {

std::vector<std::uint8_t> SixExamples() {
  PacketGroup g;
  g.Add(InstantaneousAutofocus(4));
  g.Add(AssignBool(kBroadcast, ParamId::kOpticalImageStabilisation, true));
  g.Add(ExposureUs(4, 10000));
  g.Add(Offset(4, ParamId::kZebraLevel, {0.15}));
  g.Add(VideoMode(kBroadcast, "23ps"));
  g.Add(Offset(4, ParamId::kGammaAdjust, {0, -0.3, -0.3, 0}));
  return g.bytes();
}

TEST(Vanc, WordParity) {
  EXPECT_EQ(ToAncWord(0x00), 0x200);  // zero ones: parity 0, bit 9 = 1
  EXPECT_EQ(ToAncWord(0x51), 0x151);  // three ones
  EXPECT_EQ(ToAncWord(0x53), 0x253);  // four ones
  EXPECT_EQ(ToAncWord(0xFF), 0x2FF);
  for (int v = 0; v < 256; ++v) {
    const std::uint16_t w = ToAncWord(static_cast<std::uint8_t>(v));
    EXPECT_EQ(w & 0xFF, v);
    EXPECT_EQ(std::popcount(static_cast<unsigned>(w & 0x1FF)) % 2, 0) << v;  // even parity over bits 0-8
    EXPECT_NE((w >> 9) & 1, (w >> 8) & 1);
  }
}

TEST(Vanc, PacketLayoutAndChecksum) {
  const std::vector<std::uint8_t> autofocus = {0x04, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00};
  const auto words = BuildAncPacket(autofocus);
  ASSERT_EQ(words.size(), 3u + 3u + 8u + 1u);
  EXPECT_EQ(words[0], 0x000);
  EXPECT_EQ(words[1], 0x3FF);
  EXPECT_EQ(words[2], 0x3FF);
  EXPECT_EQ(words[3], 0x151);  // DID
  EXPECT_EQ(words[4], 0x253);  // SDID
  EXPECT_EQ(words[5], 0x108);  // DC = 8 (one bit -> parity 1)
  EXPECT_EQ(words[6], 0x104);
  EXPECT_EQ(words[8], 0x200);
  EXPECT_EQ(words[11], 0x101);
  // Checksum by hand: 0x151 + 0x053 + 0x108 + 0x104 + 0x104 + 0 + 0 + 0 + 0x101 + 0 + 0 (low 9 bits)
  const unsigned sum = (0x151 + 0x053 + 0x108 + 0x104 + 0x104 + 0x101) & 0x1FF;
  EXPECT_EQ(words[14], sum | (((~sum >> 8) & 1u) << 9));
  EXPECT_THROW(BuildAncPacket({}), CapacityError);
  EXPECT_THROW(BuildAncPacket(std::vector<std::uint8_t>(256, 0)), CapacityError);
}

TEST(Vanc, V210Packing) {
  const auto group = SixExamples();
  const auto line = EncodeVancLine(group);
  ASSERT_EQ(line.size(), 1280u);  // 1920 pixels
  EXPECT_EQ(V210WordsPerRow(1280), 864u);
  // Luma at bits 10-19 of word 0, 0-9 and 20-29 of word 1, ...; chroma fields stay 0.
  EXPECT_EQ(line[0], 0x000u << 10);
  EXPECT_EQ(line[1], 0x3FFu | 0x3FFu << 20);
  EXPECT_EQ(line[2], 0x151u << 10);
  EXPECT_EQ(line[3], 0x253u | (0x100u | 76u) << 20);
  for (std::size_t i = 0; i < line.size(); i += 4) {
    EXPECT_EQ(line[i] & 0x3FF, 0u);
    EXPECT_EQ(line[i] >> 20, 0u);
    EXPECT_EQ(line[i + 1] & (0x3FFu << 10), 0u);
    EXPECT_EQ(line[i + 2] & 0x3FF, 0u);
    EXPECT_EQ(line[i + 2] >> 20, 0u);
    EXPECT_EQ(line[i + 3] & (0x3FFu << 10), 0u);
  }
  const auto luma = ExtractLuma(line);
  EXPECT_EQ(luma.size(), 1920u);
  const auto packet = BuildAncPacket(group);
  EXPECT_EQ(std::vector<std::uint16_t>(luma.begin(), luma.begin() + packet.size()), packet);
}

TEST(Vanc, RoundTrip) {
  const auto group = SixExamples();
  EXPECT_EQ(DecodeVancLine(EncodeVancLine(group)), group);
  // Full 255-byte group on a 720p line.
  std::vector<std::uint8_t> big(255);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<std::uint8_t>(i * 37);
  VancOptions o;
  o.line_width = 1280;
  EXPECT_EQ(DecodeVancLine(EncodeVancLine(big, o), o), big);
  // Decoded back into messages.
  EXPECT_EQ(Decode(DecodeVancLine(EncodeVancLine(group))).messages.size(), 6u);
  // A line too short for the packet.
  o.line_width = 12;
  EXPECT_THROW(EncodeVancLine(group, o), CapacityError);
}

TEST(Vanc, CorruptedChecksumIsDetected) {
  const auto group = SixExamples();
  auto line = EncodeVancLine(group);
  const std::size_t cs = 3 + 3 + group.size();  // luma index of the checksum
  // Flip the low data bit of the checksum sample (luma index cs lives in group cs/6, slot cs%6).
  static constexpr int kWord[6] = {0, 1, 1, 2, 3, 3};
  static constexpr int kShift[6] = {10, 0, 20, 10, 0, 20};
  line[cs / 6 * 4 + kWord[cs % 6]] ^= 1u << kShift[cs % 6];
  try {
    DecodeVancLine(line);
    FAIL() << "corrupted checksum accepted";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), cs);
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST(Vanc, CorruptedUserWordIsDetected) {
  const auto group = SixExamples();
  static constexpr int kWord[6] = {0, 1, 1, 2, 3, 3};
  static constexpr int kShift[6] = {10, 0, 20, 10, 0, 20};
  // A single flipped data bit breaks the parity.
  auto line = EncodeVancLine(group);
  const std::size_t k = 6 + 10;
  line[k / 6 * 4 + kWord[k % 6]] ^= 1u << kShift[k % 6];
  try {
    DecodeVancLine(line);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), k);
    EXPECT_NE(std::string(e.what()).find("parity"), std::string::npos) << e.what();
  }
  // Two words changed consistently (parity right) are caught by the checksum.
  line = EncodeVancLine(group);
  auto set = [&](std::size_t idx, std::uint8_t v) {
    auto& w = line[idx / 6 * 4 + kWord[idx % 6]];
    w &= ~(0x3FFu << kShift[idx % 6]);
    w |= static_cast<std::uint32_t>(ToAncWord(v)) << kShift[idx % 6];
  };
  set(6 + 0, 0x05);  // destination 4 -> 5
  EXPECT_THROW(DecodeVancLine(line), FormatError);
}

TEST(Vanc, MissingPacket) {
  std::vector<std::uint32_t> blank(1280, 0);
  EXPECT_THROW(DecodeVancLine(blank), FormatError);
  // A packet with another DID/SDID is not ours.
  VancOptions other;
  other.did = 0x41;
  other.sdid = 0x05;
  const auto line = EncodeVancLine(SixExamples(), other);
  EXPECT_THROW(DecodeVancLine(line), FormatError);
  EXPECT_EQ(DecodeVancLine(line, other), SixExamples());
}

}  // namespace
}  // namespace serdp::bmsdi
