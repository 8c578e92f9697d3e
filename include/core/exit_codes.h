#pragma once
// Exit codes shared by every serdp tool (documented in docs/cli.md), and the errors a tool
// throws to reach the two that no library error maps to.
#include "core/error.h"

namespace serdp {

// A tool's input (file, folder, side file) is missing or unreadable: exit_code::kNoInput.
class NoInputError : public Error {
 public:
  using Error::Error;
};

// A tool's output (folder, file) cannot be created: exit_code::kCantCreate.
class CantCreateError : public Error {
 public:
  using Error::Error;
};

}  // namespace serdp

namespace serdp::exit_code {
constexpr int kOk = 0;
constexpr int kFailure = 1;        // anything else
constexpr int kUsage = 2;          // bad command line (CLI11 parse errors are mapped here)
constexpr int kDataError = 65;     // input data malformed (EX_DATAERR)
constexpr int kNoInput = 66;       // input missing or unreadable (EX_NOINPUT)
constexpr int kSoftware = 70;      // internal error (EX_SOFTWARE)
constexpr int kCantCreate = 73;    // output cannot be created (EX_CANTCREAT)
constexpr int kIoError = 74;       // I/O error while running, e.g. disk full (EX_IOERR)
constexpr int kInterrupted = 130;  // stopped by SIGINT/SIGTERM after finalizing outputs
}  // namespace serdp::exit_code
