#pragma once
// Top-level box scan of a QuickTime/MP4 file: recognises the format, finds the end of the last
// complete fragment of a truncated fragmented file, and gives libavformat a view clipped there.
#include <cstdint>
#include <string>

#include "videoencoder/reader.h"

struct AVIOContext;

namespace serdp::videoencoder::detail {

// Throws FormatError for a file that is not QuickTime/MP4 or has no usable index.
RecoveryInfo ScanMovFile(const std::string& path);

// An AVIOContext reading `path` as if it ended at `limit` bytes. Free with FreeClippedIo.
AVIOContext* OpenClippedIo(const std::string& path, uint64_t limit);
void FreeClippedIo(AVIOContext** io);

}  // namespace serdp::videoencoder::detail
