#pragma once
// "WxH" (or "WXH") with positive integers, as the recorder and its benchmark take --size.
#include <cstdio>
#include <string>

namespace serdp::tools {

inline bool ParseFrameSize(const std::string& s, int* width, int* height) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w <= 0 || h <= 0)
    return false;
  *width = w;
  *height = h;
  return true;
}

}  // namespace serdp::tools
