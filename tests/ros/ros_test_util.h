#pragma once
// A small serdp .mov made from the tiny sim data set (test_util_sim.h): both cameras as
// ProRes, every ping, the calibration embedded and beside it, the sonar extrinsic beside it.
// And the built tools / npm folder the ros tests run.
#include <filesystem>
#include <string>
#include <vector>

namespace serdp::test {

struct SimMov {
  std::filesystem::path path;
  int64_t frames = 0, pings = 0;
  int64_t wall_epoch_ns = 0;
};

// Written once per process (name = file stem); `frames` of the sim data set.
const SimMov& MakeSimMov(const std::string& name, int frames = 40);

// build/<preset>/npm (holds node_modules with @mcap/core, @mcap/support, @foxglove/cdr).
std::filesystem::path NpmDir();

// Lines of the independent reader's report, split at spaces.
std::vector<std::vector<std::string>> RunMcapCheck(const std::filesystem::path& mcap,
                                                   const std::filesystem::path& outdir, std::string* error);

}  // namespace serdp::test
