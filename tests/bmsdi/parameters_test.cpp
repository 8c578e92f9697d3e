// The parameter table: official numbering, every parameter encodes and decodes, ranges.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "bmsdi/bmsdi.h"

namespace serdp::bmsdi {
namespace {

// Mid-range (and, separately, both ends) of each element, exactly representable.
std::vector<double> Values(const ParameterInfo& p, int which) {
  std::vector<double> v;
  for (std::size_t i = 0; i < p.count; ++i) {
    const double lo = p.ElementMin(i), hi = p.ElementMax(i);
    double x = which == 0 ? lo : which == 1 ? hi : lo + (hi - lo) / 2;
    if (p.kind == ValueKind::kFixed16) {
      x = std::clamp(x, kFixed16Min, kFixed16Max);
      x = FromFixed16(ToFixed16(x));
    } else if (p.kind == ValueKind::kInt64) {
      x = which == 2 ? 0 : (which == 0 ? -9.0e18 : 9.0e18);  // stay inside int64 after double rounding
    } else {
      x = std::floor(x);
    }
    v.push_back(x);
  }
  return v;
}

Message Build(const ParameterInfo& p, int which, std::uint8_t dest) {
  switch (p.kind) {
    case ValueKind::kVoid:
      return Trigger(dest, p);
    case ValueKind::kString:
      return AssignText(dest, p, std::string(which == 1 ? p.count : 2, 'q'));
    default:
      return Assign(dest, p, Values(p, which), {RangePolicy::kReject});
  }
}

TEST(Parameters, TableUsesOfficialNumbering) {
  const auto all = AllParameters();
  std::set<std::uint16_t> ids;
  std::set<std::string> names;
  std::map<int, int> per_category;
  for (const auto& p : all) {
    EXPECT_TRUE(ids.insert(p.id()).second) << "duplicate " << p.name;
    EXPECT_TRUE(names.insert(p.name).second) << "duplicate name " << p.name;
    for (char c : std::string(p.name))
      EXPECT_TRUE(std::islower(static_cast<unsigned char>(c)) || std::isdigit(c) || c == '-') << p.name;
    EXPECT_NE(CategoryName(p.category), nullptr) << p.name;
    ++per_category[p.category];
    EXPECT_EQ(FindParameter(p.name), &p);
    EXPECT_EQ(FindParameter(std::to_string(p.category) + "." + std::to_string(p.parameter)), &p);
    EXPECT_EQ(FindParameter(p.category, p.parameter), &p);
    EXPECT_EQ(&GetParameter(static_cast<ParamId>(p.id())), &p);
    if (p.kind == ValueKind::kVoid) {
      EXPECT_EQ(p.count, 0) << p.name;
    }
    if (p.kind != ValueKind::kString) {
      EXPECT_LE(p.count * ElementSize(WireType(p.kind)), kMaxValueBytes) << p.name;
      for (std::size_t i = 0; i < p.count; ++i) EXPECT_LE(p.ElementMin(i), p.ElementMax(i)) << p.name << i;
    } else {
      EXPECT_LE(p.count, kMaxValueBytes) << p.name;
    }
  }
  // Parameters per category in the official tables (media is 10, PTZ 11, metadata 12; 9 unused).
  const std::map<int, int> expected = {{0, 10}, {1, 17}, {2, 7}, {3, 4},  {4, 7},  {5, 3},
                                       {6, 2},  {7, 4},  {8, 8}, {10, 4}, {11, 2}, {12, 15}};
  EXPECT_EQ(per_category, expected);
  EXPECT_EQ(CategoryName(9), nullptr);
  EXPECT_STREQ(CategoryName(10), "media");
  EXPECT_STREQ(CategoryName(11), "ptz");
  EXPECT_STREQ(CategoryName(12), "metadata");
  // Spot checks against the manual.
  EXPECT_EQ(GetParameter(ParamId::kStillCapture).id(), 0x0A03);
  EXPECT_EQ(GetParameter(ParamId::kPanTiltVelocity).id(), 0x0B00);
  EXPECT_EQ(GetParameter(ParamId::kSlateMode).id(), 0x0C0E);
  EXPECT_EQ(GetParameter(ParamId::kGammaAdjust).count, 4);
  EXPECT_EQ(GetParameter(ParamId::kGammaAdjust).kind, ValueKind::kFixed16);
  EXPECT_EQ(FindParameter("autofocus"), &GetParameter(ParamId::kInstantaneousAutofocus));
  EXPECT_EQ(FindParameter("9.0"), nullptr);
  EXPECT_EQ(FindParameter("nonsense"), nullptr);
}

TEST(Parameters, EveryParameterRoundTrips) {
  // The official tables' 83 parameters (TableUsesOfficialNumbering: per category).
  ASSERT_EQ(AllParameters().size(), 83u);
  for (const auto& p : AllParameters()) {
    for (int which = 0; which < 3; ++which) {
      const Message m = Build(p, which, static_cast<std::uint8_t>(1 + which));
      PacketGroup g;
      g.Add(m);
      const auto r = Decode(g.bytes());
      ASSERT_EQ(r.messages.size(), 1u) << p.name;
      const Message& back = r.messages[0].message;
      EXPECT_EQ(back, m) << p.name << " " << which;
      ASSERT_EQ(Describe(back), &p) << p.name;
      EXPECT_EQ(back.category, p.category);
      EXPECT_EQ(back.parameter, p.parameter);
      EXPECT_EQ(back.type, WireType(p.kind));
      EXPECT_EQ(g.size() % 4, 0u);
      EXPECT_EQ(g.bytes()[1], 4 + m.ValueBytes());
      if (p.kind == ValueKind::kFixed16) {
        EXPECT_EQ(back.Reals(), Values(p, which)) << p.name;
      }
      // The text form round-trips as well: name=<FormatValues>.
      if (p.kind != ValueKind::kVoid && p.kind != ValueKind::kString) {
        const std::string word = std::string(p.name) + "=" + FormatValues(back);
        EXPECT_EQ(ParseCommand(word, back.destination, {RangePolicy::kReject}), m) << word;
      }
      EXPECT_NE(FormatMessage(back).find(p.name), std::string::npos);
    }
    // Offsets for every numeric parameter.
    if (p.kind != ValueKind::kVoid && p.kind != ValueKind::kString) {
      std::vector<double> d(p.count, p.kind == ValueKind::kFixed16 ? -0.5 : -1.0);
      if (p.kind == ValueKind::kBool) d = {1.0};
      const Message m = Offset(9, p, d);
      EXPECT_EQ(m.operation, 1);
      EXPECT_EQ(Decode(EncodeMessage(m)).messages.at(0).message, m) << p.name;
    }
  }
}

TEST(Parameters, RangesAreClampedOrRejected) {
  // Default policy clamps like the camera; kReject refuses.
  EXPECT_EQ(Assign(1, ParamId::kFocus, {1.5}).ints, (std::vector<std::int64_t>{2048}));
  EXPECT_EQ(Assign(1, ParamId::kFocus, {-0.2}).ints, (std::vector<std::int64_t>{0}));
  EXPECT_THROW(Assign(1, ParamId::kFocus, {1.5}, {RangePolicy::kReject}), InvalidArgument);
  // White balance temperature 2500-10000 K, tint -50..50 (per element).
  EXPECT_EQ(WhiteBalance(1, 20000, -80).ints, (std::vector<std::int64_t>{10000, -50}));
  EXPECT_EQ(WhiteBalance(1, 1000, 80).ints, (std::vector<std::int64_t>{2500, 50}));
  EXPECT_THROW(Assign(1, ParamId::kManualWhiteBalance, {2400, 0}, {RangePolicy::kReject}), InvalidArgument);
  EXPECT_EQ(ExposureUs(1, 100000).ints, (std::vector<std::int64_t>{42000}));
  EXPECT_EQ(Assign(1, ParamId::kGammaAdjust, {5, -5, 0, 0}).Reals(), (std::vector<double>{4, -4, 0, 0}));
  // Contrast pivot 0..1, adjust 0..2.
  EXPECT_EQ(Assign(1, ParamId::kContrastAdjust, {1.5, 1.5}).Reals(), (std::vector<double>{1.0, 1.5}));
  // Bit fields take all 16 bits.
  EXPECT_EQ(ToHex(EncodeMessage(OverlayEnables(1, 0xFFFF))), "01 06 00 00 03 00 02 00 FF FF 00 00");
}

TEST(Parameters, KindAndCountAreChecked) {
  EXPECT_THROW(Assign(1, ParamId::kFocus, {0.1, 0.2}), InvalidArgument);
  EXPECT_THROW(Assign(1, ParamId::kManualWhiteBalance, {6500}), InvalidArgument);
  EXPECT_THROW(Assign(1, ParamId::kApertureOrdinal, {2.5}), InvalidArgument);
  EXPECT_THROW(Trigger(1, ParamId::kFocus), InvalidArgument);
  EXPECT_THROW(Offset(1, ParamId::kInstantaneousAutofocus, {1}), InvalidArgument);
  EXPECT_THROW(AssignText(1, ParamId::kFocus, "x"), InvalidArgument);
  EXPECT_THROW(AssignText(1, ParamId::kSystemLanguage, "eng"), InvalidArgument);
  EXPECT_THROW(AssignText(1, ParamId::kScene, "123456"), InvalidArgument);
  EXPECT_THROW(Assign(1, ParamId::kSystemLanguage, {1}), InvalidArgument);
  EXPECT_THROW(Offset(1, ParamId::kFocus, {17.0}), InvalidArgument);      // not representable
  EXPECT_THROW(Offset(1, ParamId::kSensorGain, {200}), InvalidArgument);  // does not fit int8
  EXPECT_THROW(GetParameter(static_cast<ParamId>(0x0900)), InvalidArgument);
  // Offsets with fewer elements pad with 0.
  EXPECT_EQ(Offset(1, ParamId::kGammaAdjust, {0.5}).Reals(), (std::vector<double>{0.5, 0, 0, 0}));
  EXPECT_EQ(ToHex(EncodeMessage(AssignText(2, ParamId::kSystemLanguage, "en"))), "02 06 00 00 07 01 05 00 65 6E 00 00");
  EXPECT_EQ(ToHex(EncodeMessage(Toggle(2, ParamId::kOpticalImageStabilisation))),
            "02 05 00 00 00 06 00 01 01 00 00 00");
}

TEST(Parameters, Int64IsExact) {
  const ParameterInfo& loc = GetParameter(ParamId::kLocation);
  const std::int64_t lat = 0x1047123456789012, lon = INT64_MIN + 1;
  const std::int64_t vals[] = {lat, lon};
  const Message m = AssignInts(5, loc, vals);
  const auto back = Decode(EncodeMessage(m)).messages.at(0).message;
  EXPECT_EQ(back.ints, (std::vector<std::int64_t>{lat, lon}));
  EXPECT_EQ(EncodeMessage(m).size(), 24u);
}

TEST(Parameters, VideoModeTable) {
  ASSERT_NE(FindVideoMode("23ps"), nullptr);
  EXPECT_NEAR(FindVideoMode("23ps")->Fps(), 23.976, 1e-3);
  EXPECT_NEAR(FindVideoMode("Hp29")->Fps(), 29.97, 1e-3);
  EXPECT_EQ(FindVideoMode("hp50")->height, 720);
  EXPECT_EQ(FindVideoMode("Hp50")->height, 1080);
  EXPECT_EQ(FindVideoMode("4k30")->width, 3840);
  EXPECT_EQ(FindVideoMode("Hi59")->interlaced, 1);
  EXPECT_EQ(FindVideoMode("HD1080p31"), nullptr);
  EXPECT_THROW(VideoMode(1, "xxxx"), InvalidArgument);
  ASSERT_EQ(AllVideoModes().size(), 25u);  // the original modes table
  for (const auto& mode : AllVideoModes()) {
    EXPECT_EQ(FindVideoMode(mode.frame_rate, mode.m_rate, mode.dimensions, mode.interlaced), &mode) << mode.fourcc;
    const Message m = VideoMode(kBroadcast, mode);
    EXPECT_EQ(m.ints.size(), 5u);
    EXPECT_EQ(m.ints[4], 0);  // YUV
  }
}

}  // namespace
}  // namespace serdp::bmsdi
