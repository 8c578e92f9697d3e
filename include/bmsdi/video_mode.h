#pragma once
// Video modes for parameter 1.0 (5 x int8: frame rate, M-rate, dimensions, interlaced, colour
// space), keyed by the DeckLink display-mode FourCC as in the original libbmsdi table.
#include <cstdint>
#include <span>
#include <string_view>

#include "bmsdi/protocol.h"

namespace serdp::bmsdi {

struct VideoModeInfo {
  const char* fourcc;       // DeckLink display mode, e.g. "Hp29"
  std::uint8_t frame_rate;  // nominal integer rate (24, 25, 30, 50, 60)
  std::uint8_t m_rate;      // 1 = x1000/1001 (23.98, 29.97, 59.94)
  std::uint8_t dimensions;  // 2 = 720, 3 = 1080, 4 = 2k, 6 = UHD (older numbering)
  std::uint8_t interlaced;
  int width;
  int height;
  double Fps() const { return m_rate ? frame_rate * 1000.0 / 1001.0 : frame_rate; }
};

std::span<const VideoModeInfo> AllVideoModes();
// Exact FourCC match (case matters: "hp50" is 720p50, "Hp50" 1080p50); nullptr when unknown.
const VideoModeInfo* FindVideoMode(std::string_view fourcc);
// Reverse lookup from the protocol bytes; nullptr when no table entry matches.
const VideoModeInfo* FindVideoMode(std::uint8_t frame_rate, std::uint8_t m_rate, std::uint8_t dimensions,
                                   std::uint8_t interlaced);
// Parameter 1.0 assign, colour space 0 (YUV).
Message VideoMode(std::uint8_t destination, const VideoModeInfo& mode);
// Same, by FourCC; throws InvalidArgument for an unknown FourCC.
Message VideoMode(std::uint8_t destination, std::string_view fourcc);

}  // namespace serdp::bmsdi
