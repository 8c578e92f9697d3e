#pragma once
// Exit codes shared by every serdp tool (documented in docs/cli.md) and the one map from an
// error to its code. Tools reach it through serdp::tools::RunTool (tools/common/run_tool.h);
// libraries and tests may call ExitCodeFor directly.
#include <exception>

#include "core/error_kinds.h"

namespace serdp::exit_code {
constexpr int kOk = 0;
constexpr int kFailure = 1;        // anything else
constexpr int kUsage = 2;          // bad command line: CLI11 parse errors, InvalidArgument
constexpr int kDataError = 65;     // input data malformed (EX_DATAERR): FormatError, InvalidData
constexpr int kNoInput = 66;       // input missing or unreadable (EX_NOINPUT): IoError kRead
constexpr int kSoftware = 70;      // internal error (EX_SOFTWARE): a non-std exception
constexpr int kCantCreate = 73;    // output cannot be created (EX_CANTCREAT): IoError kCreate
constexpr int kIoError = 74;       // I/O error while running, e.g. disk full (EX_IOERR): IoError kWrite
constexpr int kInterrupted = 130;  // stopped by SIGINT/SIGTERM after finalizing outputs (a tool's result)
}  // namespace serdp::exit_code

namespace serdp {

// The exit code for an error, by its type (an IoError's kind is its type), never by its message.
inline int ExitCodeFor(const std::exception& e) noexcept {
  if (dynamic_cast<const InvalidData*>(&e)) return exit_code::kDataError;
  if (dynamic_cast<const InvalidArgument*>(&e)) return exit_code::kUsage;
  if (dynamic_cast<const FormatError*>(&e)) return exit_code::kDataError;
  if (const auto* io = dynamic_cast<const IoError*>(&e)) {
    switch (KindOf(*io)) {
      case IoErrorKind::kRead:
        return exit_code::kNoInput;
      case IoErrorKind::kCreate:
        return exit_code::kCantCreate;
      case IoErrorKind::kWrite:
        return exit_code::kIoError;
    }
  }
  return exit_code::kFailure;
}

}  // namespace serdp
