#pragma once
// What every tool does with its outputs (docs/cli.md "Outputs"): never replace existing data
// unless asked (--force), never one of its own inputs, and never report a failed write as
// success. Also the interruptible sleep of the paced (real-time) loops.
#include <chrono>
#include <filesystem>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

namespace serdp {

enum class OutputKind {
  kFile,    // one file: refused when it exists
  kFolder,  // a folder the tool writes into: refused when it exists and is not empty
};

// Throws InvalidArgument (exit 2) when `output` is one of `inputs` (or, for a folder, holds
// one of them), --force or not; CantCreateError (exit 73) when it exists -- a file, or a
// non-empty folder -- and `force` is false. `what` names it in the message ("-o", "--euroc").
void CheckOutput(const std::filesystem::path& output, OutputKind kind, bool force,
                 const std::vector<std::filesystem::path>& inputs = {}, std::string_view what = "output");

// Writes `text` to `path`: CantCreateError when it cannot be opened, WriteError when writing or
// closing fails (disk full).
void WriteTextFile(const std::filesystem::path& path, std::string_view text);

// Writes `text` to stdout and flushes: WriteError when that fails (a closed pipe, a full disk).
void WriteStdout(std::string_view text);

// Sleeps until `deadline` unless `stop` is requested first; false when stopped.
bool SleepUntil(std::chrono::steady_clock::time_point deadline, const std::stop_token& stop);

}  // namespace serdp
