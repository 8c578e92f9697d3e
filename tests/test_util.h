#pragma once
// Helpers shared by all test executables.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace serdp::sim {
struct DatasetOptions;
}

namespace serdp::test {

// ../shared/data (or $SERDP_SHARED_DIR/data). Empty path when absent.
std::filesystem::path SharedDataDir();

// Skips the current test with a clear message when a shared data file is missing.
#define SERDP_REQUIRE_SHARED(relpath)                                                                                  \
  do {                                                                                                                 \
    if (serdp::test::SharedDataDir().empty() || !std::filesystem::exists(serdp::test::SharedDataDir() / (relpath))) {  \
      GTEST_SKIP() << "shared data not found: " << (relpath) << " (expected in ../shared/data; set SERDP_SHARED_DIR)"; \
    }                                                                                                                  \
  } while (0)

// A fresh, empty directory under the build tree's Testing/tmp, unique per test.
std::filesystem::path TempDir(const std::string& name = "");

// Directory of the built tools (build/bin).
std::filesystem::path ToolDir();

// Runs a shell command, returns its exit status (as from WEXITSTATUS, or 128+signal).
int RunCommand(const std::string& cmd, std::string* output = nullptr);

// Rows of a comma-separated file as strings; blank lines and '#' comment lines skipped.
std::vector<std::vector<std::string>> ReadCsv(const std::filesystem::path& path);

// A tiny serdp_sim data set, written once per process into TempDir(name): 320x240 cameras at
// 20 fps, 256 sonar beams at 20 Hz, 60 frames, no depth maps, no scene.ply, quiet; `configure`
// changes what the test needs. Defined in test_util_sim.cpp: link serdp_test_sim.
const std::filesystem::path& SimDataset(const std::string& name,
                                        const std::function<void(sim::DatasetOptions&)>& configure = {});

}  // namespace serdp::test
