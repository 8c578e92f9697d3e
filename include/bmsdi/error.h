#pragma once
// Exceptions of the bmsdi library. bmsdi is the bottom layer and depends on the standard
// library only, so it has its own hierarchy rooted in std::runtime_error.
#include <cstddef>
#include <stdexcept>
#include <string>

namespace serdp::bmsdi {

// Base of everything bmsdi throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A byte buffer (packet group, VANC line) is malformed. offset() is the byte offset (or, for
// VANC, the luma sample index) where the problem was found.
class FormatError : public Error {
 public:
  FormatError(const std::string& what, std::size_t offset) : Error(what), offset_(offset) {}
  std::size_t offset() const { return offset_; }

 private:
  std::size_t offset_;
};

// A value, parameter or option is invalid (unknown name, out of range, wrong count/type).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// A message does not fit: > 64 bytes per message or > 255 bytes per packet group.
class CapacityError : public Error {
 public:
  using Error::Error;
};

}  // namespace serdp::bmsdi
