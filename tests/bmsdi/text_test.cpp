// The text syntax bm_camctl uses: name, name=v, name+=d, name-=d.
#include <gtest/gtest.h>

#include "bmsdi/bmsdi.h"

namespace serdp::bmsdi {
namespace {

std::string HexOf(const char* word, std::uint8_t cam = 4, EncodeOptions o = {RangePolicy::kReject}) {
  return ToHex(EncodeMessage(ParseCommand(word, cam, o)));
}

TEST(Text, OfficialExamplesFromText) {
  EXPECT_EQ(HexOf("autofocus"), "04 04 00 00 00 01 00 00");
  EXPECT_EQ(HexOf("instantaneous-autofocus"), "04 04 00 00 00 01 00 00");
  EXPECT_EQ(HexOf("ois=on", kBroadcast), "FF 05 00 00 00 06 00 00 01 00 00 00");
  EXPECT_EQ(HexOf("exposure-us=10000"), "04 08 00 00 01 05 03 00 10 27 00 00");
  EXPECT_EQ(HexOf("zebra-level+=0.15"), "04 06 00 00 04 02 80 01 33 01 00 00");
  EXPECT_EQ(HexOf("video-mode=23ps", kBroadcast), "FF 09 00 00 01 00 01 00 18 01 03 00 00 00 00 00");
  EXPECT_EQ(HexOf("video-mode=24,1,3,0,0", kBroadcast), "FF 09 00 00 01 00 01 00 18 01 03 00 00 00 00 00");
  EXPECT_EQ(HexOf("gamma+=0,-0.3,-0.3,0"), "04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00");
  EXPECT_EQ(HexOf("8.1+=0,-0.3,-0.3,0"), "04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00");
  EXPECT_EQ(HexOf("gamma-=0,0.3,0.3"), "04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00");
  EXPECT_EQ(HexOf("focus+=0.05", 1), "01 06 00 00 00 00 80 01 66 00 00 00");
  EXPECT_EQ(HexOf("focus-=0.05", 1), "01 06 00 00 00 00 80 01 9A FF 00 00");
  EXPECT_EQ(HexOf("white-balance+=500", 1), "01 08 00 00 01 02 02 01 F4 01 00 00");
  EXPECT_EQ(HexOf("overlay-enables=0x3", 1), "01 06 00 00 03 00 02 00 03 00 00 00");
  EXPECT_EQ(HexOf("camera-id=Left cam", 1), "01 0C 00 00 0C 05 05 00 4C 65 66 74 20 63 61 6D");
}

TEST(Text, ErrorsAreClassified) {
  EXPECT_THROW(ParseCommand("nope=1", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("focus", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("autofocus=1", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("focus=abc", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("focus=", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("aperture-ordinal=1.5", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("ois=maybe", 1), SyntaxError);
  EXPECT_THROW(ParseCommand("camera-id+=x", 1), SyntaxError);
  // Understood but out of range / wrong count: InvalidArgument, not SyntaxError.
  try {
    ParseCommand("focus=2", 1, {RangePolicy::kReject});
    FAIL();
  } catch (const SyntaxError&) {
    FAIL() << "range error reported as syntax error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("outside [0, 1]"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ParseCommand("focus=2", 1).Reals(), std::vector<double>{1.0});  // default clamps
  EXPECT_THROW(ParseCommand("white-balance=6500,0,1", 1), InvalidArgument);
}

TEST(Text, Camera) {
  EXPECT_EQ(ParseCamera("all"), kBroadcast);
  EXPECT_EQ(ParseCamera("255"), kBroadcast);
  EXPECT_EQ(ParseCamera("4"), 4);
  EXPECT_EQ(ParseCamera("0"), 0);
  EXPECT_THROW(ParseCamera("256"), SyntaxError);
  EXPECT_THROW(ParseCamera("-1"), SyntaxError);
  EXPECT_THROW(ParseCamera("four"), SyntaxError);
}

TEST(Text, FormatParameterLists) {
  EXPECT_EQ(FormatParameter(GetParameter(ParamId::kFocus)), "0.0 focus fixed16 [0, 1] -- Focus: 0.0 = near, 1.0 = far");
  EXPECT_NE(
      FormatParameter(GetParameter(ParamId::kManualWhiteBalance)).find("temperature [2500, 10000], tint [-50, 50]"),
      std::string::npos);
}

}  // namespace
}  // namespace serdp::bmsdi
