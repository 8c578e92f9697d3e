#pragma once
// What a recording holds, read back with MovReader (no decoding): shared by the recorder's
// in-process and end-to-end tests.
#include <cstdint>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "core/time.h"
#include "videoencoder/reader.h"

namespace serdp::test {

struct FileContents {
  std::vector<std::vector<Timestamp>> video;  // per video track
  std::vector<std::string> roles;
  std::vector<std::string> codecs;
  int64_t pings = 0;
  int64_t valid_pings = 0;
  bool fragmented = false;
  bool truncated = false;
  std::vector<Timestamp> ping_times;
};

inline FileContents ReadBack(const std::filesystem::path& file) {
  videoencoder::ReaderOptions ro;
  ro.decode_video = false;
  videoencoder::MovReader r(file, ro);
  FileContents fc;
  fc.video.resize(r.video_tracks().size());
  for (int idx : r.video_tracks()) {
    fc.roles.push_back(r.tracks()[static_cast<size_t>(idx)].role);
    fc.codecs.push_back(r.tracks()[static_cast<size_t>(idx)].codec_tag);
  }
  fc.fragmented = r.recovery().fragmented;
  fc.truncated = r.recovery().truncated;
  while (auto s = r.Next()) {
    if (auto* v = std::get_if<videoencoder::VideoSample>(&*s)) {
      fc.video.at(static_cast<size_t>(v->track)).push_back(v->pts);
    } else if (auto* p = std::get_if<videoencoder::SonarSample>(&*s)) {
      ++fc.pings;
      fc.ping_times.push_back(p->pts);
      // The raw Oculus message: starts with the "SO" magic (0x4F53 little-endian).
      if (p->bytes && p->bytes->size() > 16 && (*p->bytes)[0] == 0x53 && (*p->bytes)[1] == 0x4F) ++fc.valid_pings;
    }
  }
  return fc;
}

}  // namespace serdp::test
