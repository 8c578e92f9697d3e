// serdp_calib run as a process.
#include <gtest/gtest.h>

#include "core/camera.h"
#include "test_util.h"

namespace serdp::calib {
namespace {

std::string Tool() { return (serdp::test::ToolDir() / "serdp_calib").string(); }

TEST(Cli, StereoOnSharedPairs) {
  SERDP_REQUIRE_SHARED("calib-chessboard/left01.jpg");
  const auto d = serdp::test::SharedDataDir() / "calib-chessboard";
  const auto tmp = serdp::test::TempDir();
  std::string out;
  const int rc = serdp::test::RunCommand(Tool() + " stereo --left '" + (d / "left*.jpg").string() + "' --right '" +
                                             (d / "right*.jpg").string() + "' --board 9x6 --square 0.025 -o " +
                                             (tmp / "calib.yaml").string() + " --ros-dir " + (tmp / "ros").string() +
                                             " 2>/dev/null",
                                         &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("RMS reprojection error"), std::string::npos) << out;
  EXPECT_NE(out.find("left14.jpg"), std::string::npos) << out;  // per-view line
  const double rms = std::stod(out.substr(out.find("stereo ", out.find("RMS")) + 7));
  EXPECT_GT(rms, 0.0);
  EXPECT_LT(rms, 0.5);
  const StereoCalibration c = ReadStereoCalibration(tmp / "calib.yaml");
  EXPECT_NEAR(c.left.fx, 535.9, 0.01 * 535.9);
  EXPECT_TRUE(std::filesystem::exists(tmp / "ros" / "left.yaml"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "ros" / "right.yaml"));
}

TEST(Cli, BadInputGivesDocumentedExitCodes) {
  const auto tmp = serdp::test::TempDir();
  std::string out;
  EXPECT_EQ(serdp::test::RunCommand(Tool() + " stereo --left x 2>&1", &out), 2) << out;  // missing options
  EXPECT_EQ(serdp::test::RunCommand(Tool() + " 2>&1", &out), 2) << out;                  // no subcommand
  EXPECT_EQ(serdp::test::RunCommand(Tool() +
                                        " stereo --left '/nonexistent/l*.jpg' --right '/nonexistent/r*.jpg' "
                                        "--board 9x6 --square 0.025 -o " +
                                        (tmp / "c.yaml").string() + " 2>&1",
                                    &out),
            66)
      << out;
  EXPECT_EQ(serdp::test::RunCommand(Tool() + " stereo --left a --right b --board nine --square 0.025 -o x 2>&1", &out),
            2)
      << out;
  EXPECT_NE(out.find("9x6"), std::string::npos) << out;
  EXPECT_EQ(serdp::test::RunCommand(Tool() + " sonar /nonexistent --calib c.yaml -o e.yaml 2>&1", &out), 66) << out;
}

}  // namespace
}  // namespace serdp::calib
