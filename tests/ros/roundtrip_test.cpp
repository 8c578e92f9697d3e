// A .mov exported to MCAP and read back by lsd_slam_cli gives the .mov's trajectory: in
// sequential mode the same frames, the same stamps (to 1 us) and the same poses.
#include <gtest/gtest.h>

#include "core/trajectory.h"
#include "ros_test_util.h"
#include "test_util.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

TEST(RoundTrip, LsdSlamOnTheMcapGivesTheMovTrajectory) {
  const auto& mov = test::MakeSimMov("roundtrip_mov", 40);
  const fs::path dir = test::TempDir("roundtrip");
  const fs::path mcap = dir / "rec.mcap";
  const std::string bin = test::ToolDir().string();
  std::string log;
  ASSERT_EQ(test::RunCommand(
                bin + "/serdp_player '" + mov.path.string() + "' --export-mcap '" + mcap.string() + "' -q 2>&1", &log),
            0)
      << log;
  for (const auto& [in, out] : {std::pair{mov.path, dir / "mov"}, std::pair{mcap, dir / "mcap"}}) {
    ASSERT_EQ(test::RunCommand(
                  bin + "/lsd_slam_cli '" + in.string() + "' --sequential -q -o '" + out.string() + "' 2>&1", &log),
              0)
        << in << ": " << log;
  }
  const Trajectory a = ReadTumTrajectory(dir / "mov" / "trajectory.tum");
  const Trajectory b = ReadTumTrajectory(dir / "mcap" / "trajectory.tum");
  ASSERT_GT(a.size(), static_cast<size_t>(mov.frames / 2)) << "the SLAM tracked the sequence";
  ASSERT_EQ(a.size(), b.size()) << "same frames";
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_NEAR(a[i].t, b[i].t, 1e-6) << "pose " << i;
    ASSERT_EQ(a[i].p, b[i].p) << "pose " << i << ": sequential mode is deterministic, the frames identical";
    ASSERT_EQ(a[i].q.coeffs(), b[i].q.coeffs()) << "pose " << i;
  }
}

}  // namespace
}  // namespace serdp::ros
