#pragma once
// Exceptions of the bmsdi library. bmsdi is the bottom layer (standard library only) and uses
// core's header-only core/error.h for the serdp error kinds: each bmsdi error is a serdp::Error
// of the kind it is (so catch (const serdp::Error&) and the tools' exit-code map see it) and a
// bmsdi::Error (so catch (const bmsdi::Error&) sees bmsdi's errors and nothing else).
#include <cstddef>
#include <string>

#include "core/error.h"

namespace serdp::bmsdi {

// Base of everything bmsdi throws (a mix-in beside the serdp::Error kind; what() is the
// message of that serdp::Error).
class Error {
 public:
  virtual ~Error() = default;
  virtual const char* what() const noexcept = 0;

 protected:
  Error() = default;
  Error(const Error&) = default;
  Error& operator=(const Error&) = default;
};

namespace detail {
// A bmsdi::Error that is a serdp `Kind`.
template <typename Kind>
class ErrorOf : public Kind, public Error {
 public:
  using Kind::Kind;
  const char* what() const noexcept override { return Kind::what(); }
};
}  // namespace detail

// A byte buffer (packet group, VANC line) is malformed. offset() is the byte offset (or, for
// VANC, the luma sample index) where the problem was found.
class FormatError : public detail::ErrorOf<serdp::FormatError> {
 public:
  FormatError(const std::string& what, std::size_t offset) : ErrorOf(what), offset_(offset) {}
  std::size_t offset() const { return offset_; }

 private:
  std::size_t offset_;
};

// A value or parameter of a message is invalid (out of range, wrong count/type, unknown id or
// video mode). The value was understood but is bad camera-control data, so it is a
// serdp::FormatError (bm_camctl exits 65); text that cannot be understood is a SyntaxError.
class InvalidArgument : public detail::ErrorOf<serdp::FormatError> {
 public:
  using ErrorOf::ErrorOf;
};

// A message does not fit: > 64 bytes per message or > 255 bytes per packet group.
class CapacityError : public detail::ErrorOf<serdp::FormatError> {
 public:
  using ErrorOf::ErrorOf;
};

}  // namespace serdp::bmsdi
