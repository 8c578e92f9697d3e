#pragma once
// Logging setup for tools. Libraries log through spdlog's default logger and never
// print to stdout; InitLogging routes everything to stderr.
namespace serdp {

struct LogOptions {
  // -1 = warnings only (-q), 0 = info, 1 = debug (-v), 2 = trace (-vv).
  int verbosity = 0;
};

// Sends spdlog's default logger to stderr with the level from options, then applies
// SPDLOG_LEVEL from the environment when set.
void InitLogging(const LogOptions& options);

}  // namespace serdp
