#include "bmsdi/video_mode.h"

#include <string>

#include "bmsdi/error.h"
#include "bmsdi/parameters.h"

namespace serdp::bmsdi {
namespace {

// From the original lib/modes.c, except that the UHD ("4k..") DeckLink modes are 3840x2160
// (the original said 4096x2160).
constexpr VideoModeInfo kModes[] = {
    {"23ps", 24, 1, 3, 0, 1920, 1080}, {"24ps", 24, 0, 3, 0, 1920, 1080}, {"Hp25", 25, 0, 3, 0, 1920, 1080},
    {"Hp29", 30, 1, 3, 0, 1920, 1080}, {"Hp30", 30, 0, 3, 0, 1920, 1080}, {"Hi50", 50, 0, 3, 1, 1920, 1080},
    {"Hi59", 60, 1, 3, 1, 1920, 1080}, {"Hi60", 60, 0, 3, 1, 1920, 1080}, {"Hp50", 50, 0, 3, 0, 1920, 1080},
    {"Hp59", 60, 1, 3, 0, 1920, 1080}, {"Hp60", 60, 0, 3, 0, 1920, 1080}, {"hp50", 50, 0, 2, 0, 1280, 720},
    {"hp59", 60, 1, 2, 0, 1280, 720},  {"hp60", 60, 0, 2, 0, 1280, 720},  {"2k23", 24, 1, 4, 0, 2048, 1080},
    {"2k24", 24, 0, 4, 0, 2048, 1080}, {"2k25", 25, 0, 4, 0, 2048, 1080}, {"4k23", 24, 1, 6, 0, 3840, 2160},
    {"4k24", 24, 0, 6, 0, 3840, 2160}, {"4k25", 25, 0, 6, 0, 3840, 2160}, {"4k29", 30, 1, 6, 0, 3840, 2160},
    {"4k30", 30, 0, 6, 0, 3840, 2160}, {"4k50", 50, 0, 6, 0, 3840, 2160}, {"4k59", 60, 1, 6, 0, 3840, 2160},
    {"4k60", 60, 0, 6, 0, 3840, 2160},
};

}  // namespace

std::span<const VideoModeInfo> AllVideoModes() { return kModes; }

const VideoModeInfo* FindVideoMode(std::string_view fourcc) {
  for (const auto& m : kModes)
    if (fourcc == m.fourcc) return &m;
  return nullptr;
}

const VideoModeInfo* FindVideoMode(std::uint8_t frame_rate, std::uint8_t m_rate, std::uint8_t dimensions,
                                   std::uint8_t interlaced) {
  for (const auto& m : kModes)
    if (m.frame_rate == frame_rate && m.m_rate == m_rate && m.dimensions == dimensions && m.interlaced == interlaced)
      return &m;
  return nullptr;
}

Message VideoMode(std::uint8_t destination, const VideoModeInfo& mode) {
  return Assign(destination, ParamId::kVideoMode,
                {static_cast<double>(mode.frame_rate), static_cast<double>(mode.m_rate),
                 static_cast<double>(mode.dimensions), static_cast<double>(mode.interlaced), 0.0},
                {RangePolicy::kReject});
}

Message VideoMode(std::uint8_t destination, std::string_view fourcc) {
  const VideoModeInfo* mode = FindVideoMode(fourcc);
  if (!mode) throw InvalidArgument("unknown video mode FourCC '" + std::string(fourcc) + "'");
  return VideoMode(destination, *mode);
}

}  // namespace serdp::bmsdi
