#pragma once
// Numbers in the summary JSON and the status line: core's formatter at 6 significant digits;
// non-finite as 0 (the summary's fields are counts and durations, never unknown).
#include <sys/statvfs.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/json.h"

namespace serdp::recorder::detail {

inline std::string Num(double v) { return JsonNumber(std::isfinite(v) ? v : 0.0, 6); }

// Free bytes for an unprivileged writer in dir's file system; -1 if unknown.
inline int64_t FreeBytes(const std::filesystem::path& dir) {
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) != 0) return -1;
  return static_cast<int64_t>(st.f_bavail) * static_cast<int64_t>(st.f_frsize);
}

}  // namespace serdp::recorder::detail
