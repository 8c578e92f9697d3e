// CLI contract (docs/cli.md) of the tools that read data sets or recordings: serdp_sim,
// serdp_calib, serdp_fuse, lsd_slam_cli, serdp_player, serdp_recorder. Exit codes exact; an
// error is one stderr line starting with the tool's name.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "cli.h"
#include "test_util.h"
#include "videoencoder/writer.h"

namespace serdp::test::cli {
namespace {

namespace fs = std::filesystem;

TEST(SerdpSim, Contract) {
  const fs::path d = TempDir();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_sim", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_sim", "--bogus"), "serdp_sim", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_sim", "--frames 2"), "serdp_sim", 2));  // no -o
  EXPECT_TRUE(IsError(Exec(d, "serdp_sim", "--scene /nonexistent.yaml -o " + (d / "o").string()), "serdp_sim", 66));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_sim", "--scene " + RandomFile(d / "s.yaml").string() + " -o " + (d / "o").string()),
              "serdp_sim", 65));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_sim", "--frames 1 --size 64x48 -q -o " + Unwritable(d, "o").string()), "serdp_sim", 73));
}

TEST(SerdpCalib, Contract) {
  const fs::path d = TempDir();
  const fs::path& ds = TinySimDataset();
  const std::string calib = " --calib " + (ds / "calibration.yaml").string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_calib", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib", "--bogus"), "serdp_calib", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib", "stereo --left x"), "serdp_calib", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib", "sonar /nonexistent" + calib + " -o e.yaml"), "serdp_calib", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib", "sonar " + RandomFile(d / "junk.mov").string() + calib + " -o e.yaml"),
                      "serdp_calib", 65));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib",
                           "project " + ds.string() + calib + " --extrinsic " + (ds / "sonar_extrinsic.yaml").string() +
                               " --frame 0 -o " + Unwritable(d, "p.png").string()),
                      "serdp_calib", 73));
}

TEST(SerdpFuse, Contract) {
  const fs::path d = TempDir();
  const std::string ds = TinySimDataset().string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_fuse", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", "--bogus"), "serdp_fuse", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", ds), "serdp_fuse", 2));  // no -o
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", "/nonexistent -o " + (d / "o").string()), "serdp_fuse", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", ds + " -o " + Unwritable(d, "o").string()), "serdp_fuse", 73));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_fuse", ds + " -o " + (d / "o").string() + " --poses " + RandomFile(d / "p.tum").string()),
              "serdp_fuse", 65));
}

TEST(LsdSlamCli, Contract) {
  const fs::path d = TempDir();
  const std::string ds = TinySimDataset().string();
  EXPECT_TRUE(IsHelp(Exec(d, "lsd_slam_cli", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", "--bogus"), "lsd_slam_cli", 2));
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", "--left " + d.string()), "lsd_slam_cli", 2));
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", "/nonexistent/mav0 -q -o " + (d / "o").string()), "lsd_slam_cli", 66));
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", ds + " -q -o " + Unwritable(d, "o").string()), "lsd_slam_cli", 73));
  EXPECT_TRUE(IsError(
      Exec(d, "lsd_slam_cli", ds + " -q -o " + (d / "o").string() + " --calib " + RandomFile(d / "c.yaml").string()),
      "lsd_slam_cli", 65));
}

// Two frames of one ProRes track: a valid recording for the player.
fs::path TinyMov(const fs::path& path) {
  videoencoder::WriterOptions wo;
  wo.video = {{"left", 64, 48, 30, ""}};
  wo.sonar = false;
  videoencoder::MovWriter w(path, wo);
  for (int i = 0; i < 2; ++i)
    w.AddVideoFrame(0, Timestamp(1'000'000'000LL + i * 33'333'333LL), cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i)));
  w.Close();
  return path;
}

TEST(SerdpPlayer, Contract) {
  const fs::path d = TempDir();
  const std::string mov = TinyMov(d / "tiny.mov").string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_player", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", "--bogus"), "serdp_player", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", mov), "serdp_player", 2));  // nothing to do
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", (d / "missing.mov").string() + " --info"), "serdp_player", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", RandomFile(d / "junk.mov").string() + " --info"), "serdp_player", 65));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_player", mov + " -q --extract " + Unwritable(d, "x").string()), "serdp_player", 73));
  EXPECT_EQ(Exec(d, "serdp_player", mov + " --info").code, 0);
}

TEST(SerdpRecorder, Contract) {
  const fs::path d = TempDir();
  const std::string images = (TinySimDataset() / "mav0" / "cam0" / "data").string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_recorder", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_recorder", "--bogus"), "serdp_recorder", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_recorder", "--size 12by3 -o " + (d / "r.mov").string()), "serdp_recorder", 2));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_recorder", "-q --camera folder:/nonexistent --frames 1 -o " + (d / "r.mov").string()),
              "serdp_recorder", 66));
  EXPECT_TRUE(IsError(
      Exec(d, "serdp_recorder", "-q --camera folder:" + images + " --frames 1 -o " + Unwritable(d, "r.mov").string()),
      "serdp_recorder", 73));
  EXPECT_TRUE(IsError(Exec(d, "serdp_recorder",
                           "-q --sim --duration 1 --sim-trajectory " + RandomFile(d / "t.tum").string() + " -o " +
                               (d / "r.mov").string()),
                      "serdp_recorder", 65));
}

}  // namespace
}  // namespace serdp::test::cli
