#pragma once
// Helpers shared by all test executables.
#include <filesystem>
#include <string>
#include <vector>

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

}  // namespace serdp::test
