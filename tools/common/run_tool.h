#pragma once
// The one way a serdp tool turns errors into exit codes (docs/cli.md). A tool's main is
//   int main(int argc, char** argv) { return serdp::tools::RunTool("my_tool", argc, argv, Run); }
// Run parses with tools::Parse and returns an exit code (kOk, or kInterrupted after a clean
// stop); every error is thrown, and RunTool prints it as one line `<tool>: error: <message>`
// on stderr and returns its code:
//   --help / --version (CLI::Success)  0        CLI::ParseError, serdp::InvalidArgument  2
//   serdp::FormatError                 65       serdp::IoError: kRead 66, kCreate 73, kWrite 74
//   any other std::exception           1        anything else                            70
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <string_view>

namespace serdp::tools {

using ToolMain = std::function<int(int argc, char** argv)>;

int RunTool(std::string_view name, int argc, char** argv, const ToolMain& run);

// app.parse; --help / --version print on stdout and end the tool with exit code 0 (through
// RunTool), parse errors reach RunTool as CLI::ParseError (exit code 2).
void Parse(CLI::App& app, int argc, char** argv);

// The message as RunTool prints it: `<tool>: error: <what>` on one line (newlines folded).
std::string ErrorLine(std::string_view name, std::string_view what);

}  // namespace serdp::tools
