// The benchmarks (bench/, built with SERDP_BUILD_BENCH) follow the tool conventions, and the
// tools' --bench flags run them with the documented arguments.
#include <gtest/gtest.h>

#include "cli.h"
#include "test_util.h"

namespace serdp::test::cli {
namespace {

namespace fs = std::filesystem;

TEST(Benchmarks, HelpAndBadFlags) {
  const fs::path d = TempDir();
  for (const char* b :
       {"serdp_bench_fusion", "serdp_bench_lsdslam", "serdp_bench_oculus", "serdp_bench_videoencoder"}) {
    EXPECT_TRUE(IsHelp(Exec(d, b, "--help"))) << b;
    EXPECT_TRUE(IsError(Exec(d, b, "--bogus"), b, 2)) << b;
  }
}

TEST(Benchmarks, ToolBenchFlagRunsTheBenchmark) {
  const fs::path d = TempDir();
  const Result r = Exec(d, "serdp_fuse", "--bench --pings 3 --beams 256 --voxel 0.02");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("{\"pings\": 3, \"beams\": 256,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"voxel_m\": 0.0200"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"parallel_speedup\""), std::string::npos) << r.out;
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", "--bench --beams 300"), "serdp_fuse", 2));
  EXPECT_TRUE(IsError(Exec(d, "oc_client", "--bench --bogus"), "oc_client", 2));
}

}  // namespace
}  // namespace serdp::test::cli
