#pragma once
// The kinds of the serdp errors of core/error.h that decide a tool's exit code, and the
// debug-only invariant check beside SERDP_CHECK_ARG. Header-only, standard library only
// (bmsdi, below core, uses it). The map from an error to an exit code: core/exit_codes.h.
//
//   IoError            an input cannot be found, opened or read  (kind kRead; a bare IoError)
//   NoInputError       the same, by name                          (kRead)
//   CantCreateError    an output file or folder cannot be created  (kCreate)
//   WriteError         writing / closing an output failed (disk full, short write)  (kWrite)
//   InvalidData        an InvalidArgument that is input data: well-formed but unusable
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/error.h"

namespace serdp {

enum class IoErrorKind {
  kRead,    // an input (file, folder, side file, device, socket) cannot be opened or read
  kCreate,  // an output cannot be created (or opened for writing)
  kWrite,   // writing / flushing / closing an output that was created failed
};

// An input (file, folder, side file) is missing or unreadable: the meaning of a bare IoError.
class NoInputError : public IoError {
 public:
  using IoError::IoError;
};

// An output (folder, file) cannot be created.
class CantCreateError : public IoError {
 public:
  using IoError::IoError;
};

// Writing to an output that was created failed (short write, disk full, close failed).
class WriteError : public IoError {
 public:
  using IoError::IoError;
};

// An IoError carries its kind in its type; a plain IoError("...") is kRead.
inline IoErrorKind KindOf(const IoError& e) noexcept {
  if (dynamic_cast<const CantCreateError*>(&e)) return IoErrorKind::kCreate;
  if (dynamic_cast<const WriteError*>(&e)) return IoErrorKind::kWrite;
  return IoErrorKind::kRead;
}

// An argument that is input data cannot be used: well-formed but empty, degenerate or with
// nothing in common (no associated poses, too few observations, coplanar targets). Still an
// InvalidArgument for the caller of the function, but a tool reports it as bad data (exit 65),
// not as a bad command line.
class InvalidData : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

namespace detail {
// SERDP_DCHECK's failure path: one line on stderr, then abort (a broken invariant is a bug,
// not an error a caller could handle).
[[noreturn]] inline void DcheckFailed(const char* cond, const char* file, int line, const std::string& message) {
  std::fprintf(stderr, "%s:%d: internal error: SERDP_DCHECK(%s) failed%s%s\n", file, line, cond,
               message.empty() ? "" : ": ", message.c_str());
  std::abort();
}
}  // namespace detail

}  // namespace serdp

// Internal invariants (a bug if false, never bad input: that is SERDP_CHECK_ARG's job):
// checked and aborting when NDEBUG is not defined (debug, asan, tsan presets), compiled out
// otherwise (cond is not evaluated, but must compile).
#ifndef NDEBUG
#define SERDP_DCHECK(cond, ...)                                                              \
  do {                                                                                       \
    if (!(cond))                                                                             \
      ::serdp::detail::DcheckFailed(#cond, __FILE__, __LINE__,                               \
                                    ::serdp::detail::Concat("" __VA_OPT__(, ) __VA_ARGS__)); \
  } while (0)
#else
#define SERDP_DCHECK(cond, ...) \
  do {                          \
    if (false && (cond)) {      \
    }                           \
  } while (0)
#endif
