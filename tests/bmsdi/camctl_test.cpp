// bm_camctl run as a process: the official bytes, decoding, VANC and exit codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "bmsdi/bmsdi.h"
#include "test_util.h"

namespace serdp {
namespace {

std::string Tool() { return (test::ToolDir() / "bm_camctl").string(); }

int Camctl(const std::string& args, std::string* out) { return test::RunCommand(Tool() + " " + args, out); }

TEST(BmCamctl, PrintsOfficialBytes) {
  std::string out;
  ASSERT_EQ(Camctl("--camera 4 --hex autofocus", &out), 0) << out;
  EXPECT_EQ(out, "04 04 00 00 00 01 00 00\n");
  ASSERT_EQ(Camctl("--camera 4 --hex focus=0.5 aperture-ordinal=3 autofocus", &out), 0) << out;
  EXPECT_EQ(out, "04 06 00 00 00 00 80 00 00 04 00 00 04 06 00 00 00 04 02 00 03 00 00 00 04 04 00 00 00 01 00 00\n");
  ASSERT_EQ(Camctl("--camera all ois=on", &out), 0) << out;
  EXPECT_EQ(out, "FF 05 00 00 00 06 00 00 01 00 00 00\n");
  ASSERT_EQ(Camctl("--camera 4 autofocus exposure-us=10000 zebra-level+=0.15 gamma+=0,-0.3,-0.3,0", &out), 0);
  EXPECT_EQ(out,
            "04 04 00 00 00 01 00 00 04 08 00 00 01 05 03 00 10 27 00 00 04 06 00 00 04 02 80 01 33 01 00 00 "
            "04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00\n");
  ASSERT_EQ(Camctl("--camera 255 video-mode=23ps", &out), 0);
  EXPECT_EQ(out, "FF 09 00 00 01 00 01 00 18 01 03 00 00 00 00 00\n");
}

TEST(BmCamctl, Decode) {
  std::string out;
  ASSERT_EQ(Camctl("--decode \"04 04 00 00 00 01 00 00\"", &out), 0) << out;
  EXPECT_EQ(out, "4 0.1 instantaneous-autofocus assign\n");
  ASSERT_EQ(
      Camctl("--decode \"FF 05 00 00 00 06 00 00 01 00 00 00 04 0C 00 00 08 01 80 01 00 00 9A FD 9A FD 00 00\"", &out),
      0);
  EXPECT_EQ(out,
            "all 0.6 optical-image-stabilisation assign true\n"
            "4 8.1 gamma offset 0,-0.2998046875,-0.2998046875,0\n");
  EXPECT_EQ(Camctl("--decode \"04 08 00 00 01 05\"", &out), 65);
  EXPECT_NE(out.find("at byte 0"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
}

TEST(BmCamctl, VancLineRoundTrip) {
  std::string out;
  ASSERT_EQ(Camctl("--camera 4 --vanc autofocus exposure-us=10000", &out), 0);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);
  EXPECT_EQ(std::count(out.begin(), out.end(), ' '), 1279);  // 1280 words
  EXPECT_EQ(out.substr(0, 27), "00000000 3FF003FF 00054400 ");
  std::string decoded;
  ASSERT_EQ(Camctl("--decode-vanc \"" + out.substr(0, out.size() - 1) + "\"", &decoded), 0) << decoded;
  EXPECT_EQ(decoded, "4 0.1 instantaneous-autofocus assign\n4 1.5 exposure-us assign 10000\n");
}

TEST(BmCamctl, ListsEveryParameter) {
  std::string out;
  ASSERT_EQ(Camctl("--list", &out), 0);
  EXPECT_EQ(static_cast<std::size_t>(std::count(out.begin(), out.end(), '\n')), bmsdi::AllParameters().size());
  EXPECT_NE(out.find("12.14 slate-mode"), std::string::npos);
  EXPECT_NE(out.find("10.3 still-capture"), std::string::npos);
}

TEST(BmCamctl, BadInputExitCodes) {
  std::string out;
  EXPECT_EQ(Camctl("--camera 4 nope=1", &out), 2);
  EXPECT_EQ(out.rfind("bm_camctl: error: unknown parameter 'nope'", 0), 0u) << out;
  EXPECT_EQ(Camctl("--camera 4 focus=abc", &out), 2);
  EXPECT_EQ(Camctl("--camera 300 autofocus", &out), 2);
  EXPECT_EQ(Camctl("--no-such-option", &out), 2);
  EXPECT_EQ(Camctl("", &out), 2);
  EXPECT_EQ(Camctl("--camera 4 focus=1.5", &out), 65);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_EQ(Camctl("--camera 4 --clamp focus=1.5", &out), 0);
  EXPECT_EQ(out, "04 06 00 00 00 00 80 00 00 08 00 00\n");
  // 32 autofocus messages do not fit one 255-byte group.
  std::string many;
  for (int i = 0; i < 32; ++i) many += " autofocus";
  EXPECT_EQ(Camctl("--camera 4" + many, &out), 65);
  EXPECT_NE(out.find("does not fit"), std::string::npos) << out;
  EXPECT_EQ(Camctl("--decode \"zz\"", &out), 65);
}

}  // namespace
}  // namespace serdp
