#pragma once
// Numbers in the summary JSON and the status line: core's formatter at 6 significant digits;
// non-finite as 0 (the summary's fields are counts and durations, never unknown).
#include <cmath>
#include <string>

#include "core/json.h"

namespace serdp::recorder::detail {

inline std::string Num(double v) { return JsonNumber(std::isfinite(v) ? v : 0.0, 6); }

}  // namespace serdp::recorder::detail
