#pragma once
// Numbers in the summary JSON and the status line: 6 significant digits, non-finite as 0.
#include <cmath>
#include <cstdio>
#include <string>

namespace serdp::recorder::detail {

inline std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", std::isfinite(v) ? v : 0.0);
  return buf;
}

}  // namespace serdp::recorder::detail
