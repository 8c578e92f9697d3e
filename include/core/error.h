#pragma once
// serdp::Error: the one exception type thrown at library boundaries. Messages carry
// context (file, offset, what was expected) so a CLI can print them as one line.
#include <sstream>
#include <stdexcept>
#include <string>

namespace serdp {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Input data (a file, a message, a packet) is malformed.
class FormatError : public Error {
 public:
  using Error::Error;
};

// An I/O operation (open, read, write, socket) failed.
class IoError : public Error {
 public:
  using Error::Error;
};

// An option or argument is out of range or inconsistent.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

namespace detail {
template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

}  // namespace serdp

// Throws ExceptionType with the streamed message when cond is false.
#define SERDP_CHECK_THROW(cond, ExceptionType, ...)                          \
  do {                                                                       \
    if (!(cond)) throw ExceptionType(::serdp::detail::Concat(__VA_ARGS__));  \
  } while (0)

#define SERDP_CHECK_ARG(cond, ...) SERDP_CHECK_THROW(cond, ::serdp::InvalidArgument, __VA_ARGS__)
