// CLI contract (docs/cli.md) of the tools that need no data set: bm_camctl, oc_client,
// oculus_sim, serdp_eval, serdp_stereo. Exit codes exact; an error is one stderr line.
#include <gtest/gtest.h>

#include <fstream>

#include "cli.h"
#include "test_util.h"

namespace serdp::test::cli {
namespace {

namespace fs = std::filesystem;

TEST(BmCamctl, Contract) {
  const fs::path d = TempDir();
  EXPECT_TRUE(IsHelp(Exec(d, "bm_camctl", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", "--bogus"), "bm_camctl", 2));
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", ""), "bm_camctl", 2));                                 // no mode
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", "--camera 4 nope=1"), "bm_camctl", 2));                // SyntaxError
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", "--camera 4 focus=1.5"), "bm_camctl", 65));            // out of range
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", "--decode \"04 08 00 00 01 05\""), "bm_camctl", 65));  // malformed
  EXPECT_TRUE(IsError(Exec(d, "bm_camctl", "--decode - < " + RandomFile(d / "junk.bin").string()), "bm_camctl", 65));
}

TEST(OcClient, Contract) {
  const fs::path d = TempDir();
  EXPECT_TRUE(IsHelp(Exec(d, "oc_client", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--bogus"), "oc_client", 2));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--bits 12"), "oc_client", 2));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--input " + (d / "missing.raw").string()), "oc_client", 66));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--input " + RandomFile(d / "junk.raw").string()), "oc_client", 65));
  const std::string pings = (TinySimDataset() / "sonar" / "pings.raw").string();
  ASSERT_TRUE(fs::exists(pings));
  EXPECT_TRUE(
      IsError(Exec(d, "oc_client", "--input " + pings + " -o " + Unwritable(d, "out.raw").string()), "oc_client", 73));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--input " + pings + " --fan-png " + Unwritable(d, "fans").string()),
                      "oc_client", 73));
}

TEST(OculusSim, Contract) {
  const fs::path d = TempDir();
  EXPECT_TRUE(IsHelp(Exec(d, "oculus_sim", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "oculus_sim", "--bogus"), "oculus_sim", 2));
  EXPECT_TRUE(IsError(Exec(d, "oculus_sim", "--source " + (d / "missing.raw").string()), "oculus_sim", 66));
  EXPECT_TRUE(IsError(Exec(d, "oculus_sim", "--source " + RandomFile(d / "junk.raw").string()), "oculus_sim", 65));
}

void WriteTum(const fs::path& p, double shift) {
  std::ofstream f(p);
  for (int i = 0; i < 20; ++i)
    f << 1.0 + 0.1 * i << " " << 0.01 * i + shift << " " << 0.02 * i * i * 0.01 << " " << 0.005 * (i % 3)
      << " 0 0 0 1\n";
}

TEST(SerdpEval, Contract) {
  const fs::path d = TempDir();
  WriteTum(d / "gt.tum", 0);
  WriteTum(d / "est.tum", 0.001);
  const std::string pair = (d / "gt.tum").string() + " " + (d / "est.tum").string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_eval", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_eval", "--bogus"), "serdp_eval", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_eval", "ate " + pair + " --align bogus"), "serdp_eval", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_eval", "ate " + (d / "missing.tum").string() + " " + (d / "est.tum").string()),
                      "serdp_eval", 66));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_eval", "ate " + RandomFile(d / "junk.tum").string() + " " + (d / "est.tum").string()),
              "serdp_eval", 65));
  EXPECT_TRUE(IsError(Exec(d, "serdp_eval", "ate " + pair + " --t-offset 1000"), "serdp_eval", 65));  // no pairs
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_eval", "ate " + pair + " --plot " + Unwritable(d, "plots").string()), "serdp_eval", 73));
  EXPECT_EQ(Exec(d, "serdp_eval", "ate " + pair).code, 0);
}

TEST(SerdpStereo, Contract) {
  const fs::path d = TempDir();
  fs::path left, right;
  for (const auto& e : fs::directory_iterator(TinySimDataset() / "mav0" / "cam0" / "data")) left = e.path();
  right = TinySimDataset() / "mav0" / "cam1" / "data" / left.filename();
  ASSERT_TRUE(fs::exists(right)) << right;
  const std::string pair = left.string() + " " + right.string();
  EXPECT_TRUE(IsHelp(Exec(d, "serdp_stereo", "--help")));
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", "--bogus"), "serdp_stereo", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", "--max-disp"), "serdp_stereo", 2));
  EXPECT_TRUE(IsError(
      Exec(d, "serdp_stereo", (d / "missing.png").string() + " " + right.string() + " -o " + (d / "d.pfm").string()),
      "serdp_stereo", 66));
  EXPECT_TRUE(IsError(
      Exec(d, "serdp_stereo", pair + " -o " + (d / "d.pfm").string() + " --calib " + RandomFile(d / "c.yaml").string()),
      "serdp_stereo", 65));
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", pair + " --max-disp 16 -o " + Unwritable(d, "d.pfm").string()),
                      "serdp_stereo", 73));
  EXPECT_EQ(Exec(d, "serdp_stereo", pair + " --max-disp 16 -o " + (d / "d.pfm").string()).code, 0);
}

}  // namespace
}  // namespace serdp::test::cli
