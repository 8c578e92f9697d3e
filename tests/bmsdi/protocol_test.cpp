// Message layout, golden vectors (official manual examples and the recorder's calls), packet
// group limits and decoder error reporting.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "bmsdi/bmsdi.h"

namespace serdp::bmsdi {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes Hex(const char* s) { return ParseHex(s); }

Bytes Group(std::initializer_list<Message> messages) {
  PacketGroup g;
  for (const auto& m : messages) g.Add(m);
  return g.bytes();
}

// The six examples of the Blackmagic manual.
struct Golden {
  const char* what;
  Message message;
  const char* hex;
};

std::vector<Golden> OfficialExamples() {
  return {
      {"autofocus cam 4", InstantaneousAutofocus(4), "04 04 00 00 00 01 00 00"},
      {"OIS on, all", AssignBool(kBroadcast, ParamId::kOpticalImageStabilisation, true),
       "FF 05 00 00 00 06 00 00 01 00 00 00"},
      {"exposure 10 ms cam 4", ExposureUs(4, 10000), "04 08 00 00 01 05 03 00 10 27 00 00"},
      {"zebra +15% cam 4", Offset(4, ParamId::kZebraLevel, {0.15}), "04 06 00 00 04 02 80 01 33 01 00 00"},
      {"1080p23.98 all", VideoMode(kBroadcast, "23ps"), "FF 09 00 00 01 00 01 00 18 01 03 00 00 00 00 00"},
      {"gamma -0.3 green+blue cam 4", Offset(4, ParamId::kGammaAdjust, {0.0, -0.3, -0.3, 0.0}),
       "04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00"},
  };
}

TEST(Protocol, OfficialExamplesByteExact) {
  for (const auto& g : OfficialExamples()) {
    EXPECT_EQ(ToHex(EncodeMessage(g.message)), g.hex) << g.what;
    EXPECT_EQ(EncodeMessage(g.message), Hex(g.hex)) << g.what;
  }
}

TEST(Protocol, AllSixConcatenatedIs76Bytes) {
  PacketGroup group;
  Bytes expected;
  for (const auto& g : OfficialExamples()) {
    group.Add(g.message);
    const Bytes b = Hex(g.hex);
    expected.insert(expected.end(), b.begin(), b.end());
  }
  ASSERT_EQ(group.size(), 76u);
  EXPECT_EQ(group.bytes(), expected);
  EXPECT_EQ(group.message_count(), 6u);

  // And back: six messages at the right offsets, identical to what was encoded.
  const auto decoded = Decode(group.bytes());
  ASSERT_EQ(decoded.messages.size(), 6u);
  EXPECT_TRUE(decoded.skipped.empty());
  const std::size_t offsets[] = {0, 8, 20, 32, 44, 60};
  const auto examples = OfficialExamples();
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(decoded.messages[i].offset, offsets[i]);
    EXPECT_EQ(decoded.messages[i].message, examples[i].message) << examples[i].what;
    ASSERT_NE(decoded.messages[i].parameter, nullptr);
  }
  EXPECT_STREQ(decoded.messages[0].parameter->name, "instantaneous-autofocus");
  EXPECT_STREQ(decoded.messages[1].parameter->title, "Optical image stabilisation");
  EXPECT_STREQ(decoded.messages[5].parameter->name, "gamma");
  EXPECT_EQ(FormatMessage(decoded.messages[5].message), "4 8.1 gamma offset 0,-0.2998046875,-0.2998046875,0");
  EXPECT_EQ(FormatMessage(decoded.messages[4].message), "all 1.0 video-mode assign 24,1,3,0,0 (23ps)");
}

TEST(Protocol, RecorderHelperVectors) {  // reference section 6.7 (camera 1) and 6.5
  struct V {
    Message m;
    const char* hex;
  };
  const V vectors[] = {
      {FocusOffset(1, 0.05), "01 06 00 00 00 00 80 01 66 00 00 00"},
      {FocusOffset(1, -0.05), "01 06 00 00 00 00 80 01 9A FF 00 00"},
      {Focus(1, 1.0), "01 06 00 00 00 00 80 00 00 08 00 00"},
      {ApertureOrdinal(1, 3), "01 06 00 00 00 04 02 00 03 00 00 00"},
      {ExposureOrdinal(1, 10), "01 06 00 00 01 06 02 00 0A 00 00 00"},
      {SensorGain(1, 4), "01 05 00 00 01 01 01 00 04 00 00 00"},
      {SetAutoExposureMode(1, AutoExposureMode::kShutter), "01 05 00 00 01 0A 01 00 02 00 00 00"},
      {AutoWhiteBalance(1), "01 04 00 00 01 03 00 00"},
      {RestoreAutoWhiteBalance(1), "01 04 00 00 01 04 00 00"},
      {WhiteBalanceOffset(1, 500), "01 08 00 00 01 02 02 01 F4 01 00 00"},
      {WhiteBalance(1, 6500, 10), "01 08 00 00 01 02 02 00 64 19 0A 00"},
      {VideoMode(1, "Hp29"), "01 09 00 00 01 00 01 00 1E 01 03 00 00 00 00 00"},
      {VideoMode(1, "Hp30"), "01 09 00 00 01 00 01 00 1E 00 03 00 00 00 00 00"},
      {VideoMode(1, "Hp60"), "01 09 00 00 01 00 01 00 3C 00 03 00 00 00 00 00"},
      {SetReferenceSource(1, ReferenceSource::kProgram), "01 05 00 00 06 00 01 00 01 00 00 00"},
      {OverlayEnables(1, 3), "01 06 00 00 03 00 02 00 03 00 00 00"},
      {ShutterSpeed(1, 50), "01 08 00 00 01 0C 03 00 32 00 00 00"},
      {Focus(4, 0.0), "04 06 00 00 00 00 80 00 00 00 00 00"},
      {WhiteBalance(4, 6500), "04 08 00 00 01 02 02 00 64 19 00 00"},
  };
  for (const auto& v : vectors) EXPECT_EQ(ToHex(EncodeMessage(v.m)), v.hex);
  // The 6.5 test: two autofocus messages stack.
  EXPECT_EQ(ToHex(Group({InstantaneousAutofocus(4), InstantaneousAutofocus(4)})),
            "04 04 00 00 00 01 00 00 04 04 00 00 00 01 00 00");
}

TEST(Protocol, Fixed16EdgeValues) {
  EXPECT_EQ(ToFixed16(0.0), 0);
  EXPECT_EQ(ToFixed16(1.0), 0x0800);
  EXPECT_EQ(ToFixed16(-1.0), -2048);
  EXPECT_EQ(static_cast<std::uint16_t>(ToFixed16(0.15)), 0x0133);
  EXPECT_EQ(static_cast<std::uint16_t>(ToFixed16(-0.3)), 0xFD9A);
  EXPECT_EQ(ToFixed16(-16.0), -32768);
  EXPECT_EQ(ToFixed16(kFixed16Max), 32767);
  EXPECT_EQ(ToFixed16(15.9995), 32767);
  EXPECT_EQ(ToFixed16(1.0 / 2048), 1);
  EXPECT_EQ(ToFixed16(-1.0 / 2048), -1);
  EXPECT_EQ(ToFixed16(0.4 / 2048), 0);  // rounds to nearest
  EXPECT_THROW(ToFixed16(16.0), InvalidArgument);
  EXPECT_THROW(ToFixed16(-16.001), InvalidArgument);
  EXPECT_THROW(ToFixed16(std::nan("")), InvalidArgument);
  EXPECT_DOUBLE_EQ(FromFixed16(-32768), -16.0);
  EXPECT_DOUBLE_EQ(FromFixed16(32767), 32767.0 / 2048.0);
  // Every raw value survives raw -> real -> raw.
  for (int raw = -32768; raw <= 32767; ++raw)
    ASSERT_EQ(ToFixed16(FromFixed16(static_cast<std::int16_t>(raw))), raw) << raw;
  // Edge values on the wire, little-endian.
  Message m;
  m.destination = 2;
  m.type = DataType::kFixed16;
  m.ints = {-32768, 32767, -1};
  EXPECT_EQ(ToHex(EncodeMessage(m)), "02 0A 00 00 00 00 80 00 00 80 FF 7F FF FF 00 00");
  EXPECT_EQ(Decode(EncodeMessage(m)).messages.at(0).message.Reals(),
            (std::vector<double>{-16.0, 32767.0 / 2048.0, -1.0 / 2048.0}));
}

TEST(Protocol, ThirtySecondEightByteMessageIsRefused) {
  PacketGroup group;
  for (int i = 0; i < 31; ++i) ASSERT_NO_THROW(group.Add(InstantaneousAutofocus(4))) << i;
  EXPECT_EQ(group.size(), 248u);
  const Bytes before = group.bytes();
  EXPECT_THROW(group.Add(InstantaneousAutofocus(4)), CapacityError);
  EXPECT_EQ(group.bytes(), before);  // unchanged
  EXPECT_EQ(group.message_count(), 31u);
  EXPECT_FALSE(group.TryAdd(InstantaneousAutofocus(4)));
  EXPECT_EQ(group.bytes(), before);
  EXPECT_EQ(Decode(group.bytes()).messages.size(), 31u);
  group.Clear();
  EXPECT_TRUE(group.empty());
  EXPECT_NO_THROW(group.Add(InstantaneousAutofocus(4)));
}

TEST(Protocol, SixtyFourByteMessageLimit) {
  // Lens type holds 56 bytes: 4 header + 4 config + 56 = 64, the maximum.
  const std::string s56(56, 'a');
  const Message m = AssignText(3, ParamId::kLensType, s56);
  EXPECT_EQ(EncodeMessage(m).size(), 64u);
  EXPECT_EQ(EncodeMessage(m)[1], 60);
  Message too_long = m;
  too_long.text.push_back('b');
  Bytes buf = {1, 2, 3};
  EXPECT_THROW(AppendMessage(too_long, buf), CapacityError);
  EXPECT_EQ(buf, (Bytes{1, 2, 3}));
  PacketGroup g;
  EXPECT_THROW(g.Add(too_long), CapacityError);
  EXPECT_TRUE(g.empty());
  // A group fills with 3 of them (192) but not 4 (256 > 255).
  g.Add(m);
  g.Add(m);
  g.Add(m);
  EXPECT_THROW(g.Add(m), CapacityError);
  EXPECT_EQ(g.size(), 192u);
}

TEST(Protocol, ValueMustFitWireType) {
  Message m;
  m.type = DataType::kInt8;
  m.ints = {128};
  EXPECT_THROW(EncodeMessage(m), InvalidArgument);
  m.ints = {-128, 127};
  EXPECT_EQ(ToHex(EncodeMessage(m)), "FF 06 00 00 00 00 01 00 80 7F 00 00");
  m.type = DataType::kInt64;
  m.ints = {INT64_MIN};
  EXPECT_EQ(ToHex(EncodeMessage(m)), "FF 0C 00 00 00 00 04 00 00 00 00 00 00 00 00 80");
  m.type = DataType::kVoidOrBool;
  m.ints = {1, 0};
  EXPECT_THROW(EncodeMessage(m), InvalidArgument);
}

TEST(Protocol, UnknownCommandsAreSkippedByLength) {
  // command 0x80 (device specific) with 5 data bytes (+3 padding), then autofocus.
  const Bytes b = Hex("07 05 80 00 AA BB CC DD EE 00 00 00 04 04 00 00 00 01 00 00");
  const auto r = Decode(b);
  ASSERT_EQ(r.skipped.size(), 1u);
  EXPECT_EQ(r.skipped[0].offset, 0u);
  EXPECT_EQ(r.skipped[0].command_id, 0x80);
  EXPECT_EQ(r.skipped[0].length, 5);
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_EQ(r.messages[0].offset, 12u);
  EXPECT_EQ(r.messages[0].message, InstantaneousAutofocus(4));
}

TEST(Protocol, UnknownParametersDecodeWithoutName) {
  const auto r = Decode(Hex("04 05 00 00 09 07 01 00 2A 00 00 00"));
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_EQ(Describe(r.messages[0].message), nullptr);
  EXPECT_EQ(r.messages[0].parameter, nullptr);
  EXPECT_EQ(FormatMessage(r.messages[0].message), "4 9.7 unknown assign 42");
}

TEST(Protocol, MissingFinalPaddingIsAccepted) {
  const auto r = Decode(Hex("04 05 00 00 00 06 00 00 01"));
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_EQ(r.messages[0].message.ints, (std::vector<std::int64_t>{1}));
}

void ExpectFormatError(const char* hex, std::size_t offset, const char* fragment) {
  try {
    Decode(Hex(hex));
    ADD_FAILURE() << "no error for " << hex;
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), offset) << hex << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Protocol, MalformedBuffersSayWhere) {
  ExpectFormatError("04 04 00 00 00 01 00 00 04 04", 8, "truncated message header at byte 8");
  ExpectFormatError("04 08 00 00 01 05 03 00 10 27", 1, "declares 8 command bytes but only 6 follow");
  ExpectFormatError("04 04 00 00 00 01 00 00 04 3D 00 00", 9, "command length 61");
  ExpectFormatError("04 02 00 00 00 01", 1, "needs at least 4");
  ExpectFormatError("04 05 00 00 00 00 80 00 01 00 00 00", 8, "not a whole number of fixed16");
  ExpectFormatError("04 06 00 00 00 00 06 00 01 00 00 00", 6, "reserved/device-specific data type 6");
  ExpectFormatError("04 06 00 00 00 06 00 00 01 01 00 00", 8, "void/bool with 2 value bytes");
  EXPECT_NO_THROW(Decode(Bytes{}));
}

TEST(Protocol, RandomBuffersDecodeOrThrowFormatError) {
  // Mutated valid groups and random bytes: Decode either succeeds (and the decoded messages
  // re-encode to the same header, config and value bytes) or throws FormatError with an offset
  // inside the buffer.
  std::mt19937 rng(1234);
  PacketGroup base;
  for (const auto& g : OfficialExamples()) base.Add(g.message);
  int ok = 0, rejected = 0;
  for (int iter = 0; iter < 20000; ++iter) {
    Bytes b = base.bytes();
    if (iter % 2) {
      b.resize(rng() % 80);
      for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    } else {
      for (int k = 0; k < 3; ++k) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
      b.resize(b.size() - rng() % 5);
    }
    try {
      const auto r = Decode(b);
      for (const auto& d : r.messages) {
        if (d.message.type == DataType::kVoidOrBool) continue;  // bool bytes other than 0/1 become 1
        const Bytes again = EncodeMessage(d.message);
        const std::size_t n = kHeaderBytes + kConfigHeaderBytes + d.message.ValueBytes();  // without padding
        ASSERT_LE(d.offset + n, b.size());
        for (std::size_t i = 0; i < n; ++i) {
          if (i == 3) continue;  // the reserved header byte is ignored and re-encoded as 0
          ASSERT_EQ(again[i], b[d.offset + i]) << "byte " << i << " of the message at " << d.offset;
        }
      }
      ++ok;
    } catch (const FormatError& e) {
      EXPECT_LT(e.offset(), b.size());
      ++rejected;
    }
  }
  EXPECT_GT(ok, 1000);
  EXPECT_GT(rejected, 1000);
}

TEST(Protocol, HexParsing) {
  EXPECT_EQ(ParseHex("04 0c,0xFF:ab"), (Bytes{0x04, 0x0C, 0xFF, 0xAB}));
  EXPECT_EQ(ParseHex("040C"), (Bytes{0x04, 0x0C}));
  try {
    ParseHex("04 0G");
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), 3u);
  }
  EXPECT_THROW(ParseHex("04 0"), FormatError);
}

}  // namespace
}  // namespace serdp::bmsdi
