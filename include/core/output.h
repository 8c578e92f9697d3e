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

// Real-time playback of timestamped frames (lsd_slam_cli --realtime, serdp_bench_stereo_slam):
// the frame `offset_s` after the first one is due at start + offset_s. One that comes more than
// a frame period (period_s, at least 1 ms) past due is stale, to be skipped and counted -- never
// the first frame processed (`first`). Otherwise this sleeps until the frame is due.
enum class PaceVerdict { kDue, kStale, kStopped };
PaceVerdict PaceFrame(std::chrono::steady_clock::time_point start, double offset_s, double period_s, bool first,
                      const std::stop_token& stop = {});

}  // namespace serdp
