#pragma once
// Runs a built tool (build/bin) and checks the CLI contract of docs/cli.md: the exact exit
// code and, for an error, exactly one stderr line `<tool>: error: <message>`.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace serdp::test::cli {

struct Result {
  int code = -1;
  std::string out, err;
};

// `tool args` with stdin from /dev/null; stdout and stderr kept apart (in scratch, which must
// be the calling test's own folder).
Result Exec(const std::filesystem::path& scratch, const std::string& tool, const std::string& args);

// `code` and one stderr line starting with "<tool>: error: ".
::testing::AssertionResult IsError(const Result& r, const std::string& tool, int code);

// --help prints the usage on stdout and exits 0 with nothing on stderr.
::testing::AssertionResult IsHelp(const Result& r);

// `bytes` pseudo-random bytes (fixed seed) in a file: a malformed input of any format.
std::filesystem::path RandomFile(const std::filesystem::path& path, size_t bytes = 4096);

// A plain file at `dir/blocker`, and a path below it: a folder that cannot be created.
std::filesystem::path Unwritable(const std::filesystem::path& dir, const std::string& leaf);

// A tiny serdp_sim data set (64x48 stereo, 3 frames, pings, calibration.yaml,
// sonar_extrinsic.yaml), made once per test executable (its own folder) and only read afterwards.
const std::filesystem::path& TinySimDataset();

}  // namespace serdp::test::cli
