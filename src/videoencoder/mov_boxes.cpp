#include "mov_boxes.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <set>
#include <sstream>

#include "core/error.h"
#include "ffmpeg_util.h"

namespace serdp::videoencoder::detail {
namespace {

struct FileCloser {
  void operator()(FILE* f) const {
    if (f) std::fclose(f);
  }
};

uint64_t BigEndian(const unsigned char* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

const std::set<std::string>& KnownTopLevel() {
  static const std::set<std::string> k = {"ftyp", "moov", "mdat", "free", "skip", "wide", "moof", "mfra",
                                          "pnot", "uuid", "styp", "sidx", "meta", "junk", "prfl"};
  return k;
}

struct Clipped {
  FILE* f = nullptr;
  uint64_t limit = 0;
  uint64_t pos = 0;
};

int ReadClipped(void* opaque, uint8_t* buf, int size) {
  auto* c = static_cast<Clipped*>(opaque);
  if (c->pos >= c->limit) return AVERROR_EOF;
  const uint64_t n = std::min<uint64_t>(static_cast<uint64_t>(size), c->limit - c->pos);
  const size_t got = std::fread(buf, 1, n, c->f);
  c->pos += got;
  if (got == 0) return AVERROR_EOF;
  return static_cast<int>(got);
}

int64_t SeekClipped(void* opaque, int64_t offset, int whence) {
  auto* c = static_cast<Clipped*>(opaque);
  int64_t target;
  switch (whence & ~AVSEEK_FORCE) {
    case AVSEEK_SIZE:
      return static_cast<int64_t>(c->limit);
    case SEEK_SET:
      target = offset;
      break;
    case SEEK_CUR:
      target = static_cast<int64_t>(c->pos) + offset;
      break;
    case SEEK_END:
      target = static_cast<int64_t>(c->limit) + offset;
      break;
    default:
      return AVERROR(EINVAL);
  }
  if (target < 0) return AVERROR(EINVAL);
  if (fseeko(c->f, target, SEEK_SET) != 0) return AVERROR(errno);
  c->pos = static_cast<uint64_t>(target);
  return target;
}

}  // namespace

RecoveryInfo ScanMovFile(const std::string& path) {
  std::unique_ptr<FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  SERDP_CHECK_THROW(f, IoError, "cannot open ", path, ": ", std::strerror(errno));
  fseeko(f.get(), 0, SEEK_END);
  RecoveryInfo info;
  info.file_bytes = static_cast<uint64_t>(ftello(f.get()));
  SERDP_CHECK_THROW(info.file_bytes >= 8, FormatError, path, ": not a QuickTime/MP4 file (", info.file_bytes,
                    " bytes)");
  uint64_t pos = 0;
  uint64_t good_end = 0;      // end of the last box after which the file is consistent
  uint64_t pending_moof = 0;  // offset of a moof still waiting for its mdat (0 = none)
  bool have_moov = false;
  bool first = true;
  while (pos < info.file_bytes) {
    unsigned char h[16];
    fseeko(f.get(), static_cast<off_t>(pos), SEEK_SET);
    const size_t got = std::fread(h, 1, 16, f.get());
    if (got < 8) {
      info.truncated = true;
      break;
    }
    uint64_t size = BigEndian(h, 4);
    const std::string type(reinterpret_cast<const char*>(h + 4), 4);
    if (first) {
      SERDP_CHECK_THROW(KnownTopLevel().count(type), FormatError, path,
                        ": not a QuickTime/MP4 file (first box type is not a known atom)");
      first = false;
    }
    uint64_t header = 8;
    if (size == 1) {
      if (got < 16) {
        info.truncated = true;
        break;
      }
      size = BigEndian(h + 8, 8);
      header = 16;
    } else if (size == 0) {
      size = info.file_bytes - pos;  // extends to the end of the file
    }
    if (size < header) {
      // Corrupt or an mdat whose size was never patched (a writer that died before close).
      SERDP_CHECK_THROW(have_moov || pending_moof || info.fragments, FormatError, path, ": corrupt box '", type,
                        "' at offset ", pos, " (size ", size, ")");
      info.truncated = true;
      break;
    }
    if (pos + size > info.file_bytes) {
      info.truncated = true;
      break;
    }
    if (type == "moov") have_moov = true;
    if (type == "moof") {
      info.fragmented = true;
      pending_moof = pos;
    } else if (type == "mdat" && pending_moof) {
      pending_moof = 0;
      ++info.fragments;
      good_end = pos + size;
    } else if (!pending_moof) {
      good_end = pos + size;
    }
    pos += size;
  }
  if (pending_moof) {
    info.truncated = true;  // a moof whose mdat never came: drop it
    good_end = pending_moof;
  }
  info.usable_bytes = info.truncated ? good_end : info.file_bytes;
  SERDP_CHECK_THROW(have_moov, FormatError, path,
                    ": no 'moov' index (not a finished QuickTime file and not a fragmented recording)");
  if (info.truncated)
    spdlog::warn("{}: truncated after {} of {} bytes; reading {} complete fragment(s)", path, info.usable_bytes,
                 info.file_bytes, info.fragments);
  return info;
}

AVIOContext* OpenClippedIo(const std::string& path, uint64_t limit) {
  FILE* f = std::fopen(path.c_str(), "rb");
  SERDP_CHECK_THROW(f, IoError, "cannot open ", path, ": ", std::strerror(errno));
  auto* c = new Clipped{f, limit, 0};
  constexpr int kBuf = 1 << 16;
  auto* buf = static_cast<unsigned char*>(av_malloc(kBuf));
  AVIOContext* io = avio_alloc_context(buf, kBuf, 0, c, ReadClipped, nullptr, SeekClipped);
  if (!io) {
    av_free(buf);
    std::fclose(f);
    delete c;
    throw Error("out of memory opening " + path);
  }
  io->seekable = AVIO_SEEKABLE_NORMAL;
  return io;
}

void FreeClippedIo(AVIOContext** io) {
  if (!io || !*io) return;
  auto* c = static_cast<Clipped*>((*io)->opaque);
  av_freep(&(*io)->buffer);
  avio_context_free(io);
  if (c) {
    std::fclose(c->f);
    delete c;
  }
}

}  // namespace serdp::videoencoder::detail
