#include "oculus/files.h"

#include <spdlog/spdlog.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstring>

#include "core/error.h"
#include "core/error_kinds.h"
#include "oculus/byte_io.h"

namespace serdp::oculus {

using detail::GetLe;
using detail::PutLe;

namespace {

std::ifstream OpenIn(const std::filesystem::path& path) {
  std::error_code ec;
  SERDP_CHECK_THROW(!std::filesystem::is_directory(path, ec), IoError, path.string(), ": is a directory");
  std::ifstream in(path, std::ios::binary);
  SERDP_CHECK_THROW(in.is_open(), IoError, "cannot read ", path.string(), ": cannot open for reading");
  return in;
}

std::ofstream OpenOut(const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  SERDP_CHECK_THROW(out.is_open(), CantCreateError, path.string(), ": cannot create");
  return out;
}

// Reads up to n bytes; returns the count read.
size_t ReadSome(std::ifstream& in, uint8_t* dst, size_t n) {
  in.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n));
  return static_cast<size_t>(in.gcount());
}

}  // namespace

SonarFileType DetectSonarFileType(const std::filesystem::path& path) {
  std::ifstream in = OpenIn(path);
  std::array<uint8_t, 16> b{};
  const size_t n = ReadSome(in, b.data(), b.size());
  SERDP_CHECK_THROW(!in.bad(), IoError, path.string(), ": read error");
  if (n >= 2 && b[0] == 0x53 && b[1] == 0x4f) return SonarFileType::kRaw;
  if (n >= 4 && GetLe<uint32_t>(b.data()) == kOculusLogMagic) return SonarFileType::kOculusV1;
  if (n >= 16 && std::memcmp(b.data(), "SQLite format 3\0", 16) == 0) return SonarFileType::kOculusV2Sqlite;
  return FindFirstMessage(path) ? SonarFileType::kRaw : SonarFileType::kUnknown;
}

namespace {

bool KnownMessageId(uint16_t id) {
  switch (static_cast<MessageId>(id)) {
    case MessageId::kSimpleFire:
    case MessageId::kPingResult:
    case MessageId::kSimplePingResult:
    case MessageId::kUserConfig:
    case MessageId::kLogs:
    case MessageId::kDummy:
      return true;
  }
  return false;
}

}  // namespace

std::optional<uint64_t> FindFirstMessage(const std::filesystem::path& path) {
  std::ifstream in = OpenIn(path);
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  SERDP_CHECK_THROW(!ec, IoError, path.string(), ": ", ec.message());
  // Scan in chunks; keep the last header's worth of bytes so a header across chunks is seen.
  constexpr size_t kChunk = 1 << 20;
  Bytes buf;
  uint64_t base = 0;  // file offset of buf[0]
  while (true) {
    const size_t keep = std::min(buf.size(), kHeaderSize - 1);
    base += buf.size() - keep;
    buf.erase(buf.begin(), buf.end() - static_cast<std::ptrdiff_t>(keep));
    buf.resize(keep + kChunk);
    const size_t n = ReadSome(in, buf.data() + keep, kChunk);
    SERDP_CHECK_THROW(!in.bad(), IoError, path.string(), ": read error");
    buf.resize(keep + n);
    if (n == 0) return std::nullopt;
    for (size_t i = 0; i + kHeaderSize <= buf.size(); ++i) {
      if (buf[i] != 0x53 || buf[i + 1] != 0x4f) continue;
      const MessageHeader h = DecodeHeader(std::span<const uint8_t>(buf).subspan(i, kHeaderSize));
      const uint64_t at = base + i;
      if (!KnownMessageId(h.msg_id) || h.payload_size > kMaxMessageSize - kHeaderSize ||
          at + kHeaderSize + h.payload_size > file_size)
        continue;
      if (h.msg_id != static_cast<uint16_t>(MessageId::kSimplePingResult)) return at;
      // A ping must also parse: read it (it may run past this chunk).
      std::ifstream msg_in = OpenIn(path);
      msg_in.seekg(static_cast<std::streamoff>(at));
      Bytes msg(kHeaderSize + h.payload_size);
      if (ReadSome(msg_in, msg.data(), msg.size()) == msg.size() && ValidatePing(msg).empty()) return at;
    }
  }
}

const char* SonarFileTypeName(SonarFileType t) {
  switch (t) {
    case SonarFileType::kRaw:
      return "raw";
    case SonarFileType::kOculusV1:
      return "oculus-v1";
    case SonarFileType::kOculusV2Sqlite:
      return "oculus-v2-sqlite";
    case SonarFileType::kUnknown:
      break;
  }
  return "unknown";
}

// ---- raw ---------------------------------------------------------------------------------
RawStreamReader::RawStreamReader(const std::filesystem::path& path, uint64_t start)
    : path_(path), in_(OpenIn(path)), start_(start), consumed_(start) {
  if (start > 0) {
    in_.seekg(static_cast<std::streamoff>(start));
    SERDP_CHECK_THROW(in_.good(), IoError, path.string(), ": cannot seek to offset ", start);
  }
}

std::optional<SonarRecord> RawStreamReader::Next() {
  while (true) {
    const size_t before = framer_.pending();
    if (auto msg = framer_.Pop()) {
      ++stats_.messages;
      // Offset of this message: everything consumed minus what is still pending, minus it.
      SERDP_DCHECK(consumed_ >= framer_.pending() + (*msg)->size(), "framer holds more than was read");
      const uint64_t off = consumed_ - framer_.pending() - (*msg)->size();
      (void)before;
      return SonarRecord{std::move(*msg), std::nullopt, off};
    }
    if (eof_) {
      stats_.truncated = framer_.pending() > 0;
      return std::nullopt;
    }
    std::vector<uint8_t> chunk(1 << 20);
    const size_t n = ReadSome(in_, chunk.data(), chunk.size());
    SERDP_CHECK_THROW(!in_.bad(), IoError, path_.string(), ": read error at offset ", consumed_);
    if (n == 0) {
      eof_ = true;
      continue;
    }
    framer_.Push(std::span<const uint8_t>(chunk.data(), n));
    consumed_ += n;
  }
}

SonarReaderStats RawStreamReader::stats() const {
  SonarReaderStats s = stats_;
  s.resyncs = framer_.stats().resyncs + (start_ > 0 ? 1 : 0);
  s.skipped_bytes = framer_.stats().skipped_bytes + start_;
  return s;
}

RawStreamWriter::RawStreamWriter(const std::filesystem::path& path) : path_(path), out_(OpenOut(path)) {}

void RawStreamWriter::Write(std::span<const uint8_t> message) {
  out_.write(reinterpret_cast<const char*>(message.data()), static_cast<std::streamsize>(message.size()));
  SERDP_CHECK_THROW(out_.good(), WriteError, path_.string(), ": write failed at offset ", bytes_);
  bytes_ += message.size();
}

void RawStreamWriter::Close() {
  if (!out_.is_open()) return;
  out_.close();
  SERDP_CHECK_THROW(!out_.fail(), WriteError, path_.string(), ": close failed");
}

// ---- zlib --------------------------------------------------------------------------------
Bytes QCompress(std::span<const uint8_t> data, int level) {
  uLongf bound = compressBound(static_cast<uLong>(data.size()));
  Bytes out(4 + bound);
  const uint32_t n = static_cast<uint32_t>(data.size());
  out[0] = static_cast<uint8_t>(n >> 24);
  out[1] = static_cast<uint8_t>(n >> 16);
  out[2] = static_cast<uint8_t>(n >> 8);
  out[3] = static_cast<uint8_t>(n);
  const int rc = compress2(out.data() + 4, &bound, data.data(), static_cast<uLong>(data.size()), level);
  SERDP_CHECK_THROW(rc == Z_OK, Error, "zlib compress failed (", rc, ")");
  out.resize(4 + bound);
  return out;
}

Bytes QUncompress(std::span<const uint8_t> data, size_t max_size) {
  // qCompress: BE length + zlib stream; also accept a bare zlib stream (0x78 ..).
  size_t expected = 0;
  std::span<const uint8_t> z = data;
  if (data.size() >= 6 && data[4] == 0x78) {
    expected = (static_cast<size_t>(data[0]) << 24) | (static_cast<size_t>(data[1]) << 16) |
               (static_cast<size_t>(data[2]) << 8) | data[3];
    SERDP_CHECK_THROW(expected <= max_size, FormatError, "compressed payload claims ", expected,
                      " bytes, more than the limit ", max_size);
    z = data.subspan(4);
  } else {
    SERDP_CHECK_THROW(!data.empty() && data[0] == 0x78, FormatError, "payload is neither qCompress nor zlib data");
  }
  z_stream s{};
  SERDP_CHECK_THROW(inflateInit(&s) == Z_OK, Error, "zlib inflateInit failed");
  Bytes out(expected ? expected : std::min<size_t>(max_size, std::max<size_t>(4 * data.size(), 4096)));
  s.next_in = const_cast<Bytef*>(z.data());
  s.avail_in = static_cast<uInt>(z.size());
  int rc = Z_OK;
  while (true) {
    s.next_out = out.data() + s.total_out;
    s.avail_out = static_cast<uInt>(out.size() - s.total_out);
    rc = inflate(&s, Z_NO_FLUSH);
    if (rc == Z_STREAM_END) break;
    if (rc != Z_OK && rc != Z_BUF_ERROR) break;
    if (s.avail_out == 0) {
      if (out.size() >= max_size || expected) {
        rc = Z_DATA_ERROR;  // larger than promised / allowed
        break;
      }
      out.resize(std::min(max_size, out.size() * 2));
    } else if (s.avail_in == 0) {
      rc = Z_DATA_ERROR;  // input ended before the stream did
      break;
    }
  }
  const size_t total = s.total_out;
  inflateEnd(&s);
  SERDP_CHECK_THROW(rc == Z_STREAM_END, FormatError, "corrupt zlib stream (", rc, ")");
  SERDP_CHECK_THROW(!expected || total == expected, FormatError, "inflated ", total, " bytes, qCompress header said ",
                    expected);
  out.resize(total);
  return out;
}

// ---- .oculus v1 --------------------------------------------------------------------------
OculusLogReader::OculusLogReader(const std::filesystem::path& path) : path_(path), in_(OpenIn(path)) {
  std::array<uint8_t, kOculusLogHeaderSize> h{};
  const size_t n = ReadSome(in_, h.data(), h.size());
  SERDP_CHECK_THROW(n == h.size(), FormatError, path.string(), ": ", n,
                    " bytes, too short for the 48-byte .oculus header");
  const uint32_t magic = GetLe<uint32_t>(h.data());
  SERDP_CHECK_THROW(magic == kOculusLogMagic, FormatError, path.string(), ": file magic 0x", std::hex, magic,
                    ", expected 0x11223344");
  const uint32_t size = GetLe<uint32_t>(h.data() + 4);
  SERDP_CHECK_THROW(size == kOculusLogHeaderSize, FormatError, path.string(), ": header size ", size, ", expected 48");
  const char* src = reinterpret_cast<const char*>(h.data() + 8);
  header_.source.assign(src, strnlen(src, 16));
  header_.version = GetLe<uint16_t>(h.data() + 24);
  header_.encryption = GetLe<uint16_t>(h.data() + 26);
  header_.key = GetLe<int64_t>(h.data() + 32);
  header_.time = GetLe<double>(h.data() + 40);
  SERDP_CHECK_THROW(header_.encryption == 0, FormatError, path.string(), ": encrypted .oculus files (encryption ",
                    header_.encryption, ") are not supported");
  offset_ = kOculusLogHeaderSize;
}

std::optional<SonarRecord> OculusLogReader::Next() {
  std::array<uint8_t, kOculusItemHeaderSize> h{};
  while (true) {
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset_));
    const size_t n = ReadSome(in_, h.data(), h.size());
    SERDP_CHECK_THROW(!in_.bad(), IoError, path_.string(), ": read error at offset ", offset_);
    if (n == 0) return std::nullopt;
    if (n < h.size()) {
      stats_.truncated = true;
      return std::nullopt;
    }
    const uint32_t magic = GetLe<uint32_t>(h.data());
    const uint32_t size = GetLe<uint32_t>(h.data() + 4);
    const uint32_t payload_size = GetLe<uint32_t>(h.data() + 32);
    if (magic != kOculusItemMagic || size != kOculusItemHeaderSize || payload_size > kMaxMessageSize) {
      // Damaged item: scan forward for the next item magic.
      ++stats_.bad_items;
      const uint64_t start = offset_ + 1;
      in_.clear();
      in_.seekg(static_cast<std::streamoff>(start));
      std::vector<uint8_t> chunk(1 << 16);
      uint64_t base = start;
      bool found = false;
      while (!found) {
        const size_t m = ReadSome(in_, chunk.data(), chunk.size());
        if (m < 4) break;
        for (size_t i = 0; i + 4 <= m; ++i) {
          if (GetLe<uint32_t>(chunk.data() + i) == kOculusItemMagic) {
            offset_ = base + i;
            found = true;
            break;
          }
        }
        base += m - 3;
        in_.clear();
        in_.seekg(static_cast<std::streamoff>(base));
      }
      if (!found) {
        stats_.truncated = true;
        return std::nullopt;
      }
      continue;
    }
    const uint16_t type = GetLe<uint16_t>(h.data() + 8);
    const double time = GetLe<double>(h.data() + 16);
    const uint16_t compression = GetLe<uint16_t>(h.data() + 24);
    const uint32_t original_size = GetLe<uint32_t>(h.data() + 28);
    const uint64_t item_offset = offset_;
    offset_ += kOculusItemHeaderSize + payload_size;
    if (type != kOculusRecordSonar) {
      ++stats_.skipped_items;
      continue;
    }
    Bytes payload(payload_size);
    const size_t got = ReadSome(in_, payload.data(), payload.size());
    if (got < payload_size) {
      stats_.truncated = true;
      return std::nullopt;
    }
    try {
      if (compression == 1) {
        payload = QUncompress(payload);
        if (original_size != 0 && payload.size() != original_size) throw FormatError("originalSize mismatch");
      } else if (compression != 0) {
        throw FormatError("unknown compression");
      }
    } catch (const FormatError&) {
      ++stats_.bad_items;
      continue;
    }
    if (payload.size() < kHeaderSize || payload[0] != 0x53 || payload[1] != 0x4f ||
        DecodeHeader(payload).PacketSize() != payload.size()) {
      ++stats_.bad_items;
      continue;
    }
    ++stats_.messages;
    return SonarRecord{MakeShared(std::move(payload)), time, item_offset};
  }
}

OculusLogWriter::OculusLogWriter(const std::filesystem::path& path, double creation_unix_time, bool compress)
    : path_(path), out_(OpenOut(path)), compress_(compress) {
  std::array<uint8_t, kOculusLogHeaderSize> h{};
  PutLe(h.data(), kOculusLogMagic);
  PutLe(h.data() + 4, static_cast<uint32_t>(kOculusLogHeaderSize));
  std::memcpy(h.data() + 8, "Oculus", 6);
  PutLe<uint16_t>(h.data() + 24, 1);
  PutLe<uint16_t>(h.data() + 26, 0);
  PutLe<int64_t>(h.data() + 32, 0);
  PutLe(h.data() + 40, creation_unix_time);
  out_.write(reinterpret_cast<const char*>(h.data()), h.size());
  SERDP_CHECK_THROW(out_.good(), WriteError, path.string(), ": write failed");
}

void OculusLogWriter::WriteItem(uint16_t type, uint16_t version, double unix_time, std::span<const uint8_t> payload) {
  std::array<uint8_t, kOculusItemHeaderSize> h{};
  PutLe(h.data(), kOculusItemMagic);
  PutLe(h.data() + 4, static_cast<uint32_t>(kOculusItemHeaderSize));
  PutLe(h.data() + 8, type);
  PutLe(h.data() + 10, version);
  PutLe(h.data() + 16, unix_time);
  PutLe<uint16_t>(h.data() + 24, 0);
  PutLe(h.data() + 28, static_cast<uint32_t>(payload.size()));
  PutLe(h.data() + 32, static_cast<uint32_t>(payload.size()));
  out_.write(reinterpret_cast<const char*>(h.data()), h.size());
  out_.write(reinterpret_cast<const char*>(payload.data()), static_cast<std::streamsize>(payload.size()));
  SERDP_CHECK_THROW(out_.good(), WriteError, path_.string(), ": write failed");
}

void OculusLogWriter::Write(std::span<const uint8_t> message, double unix_time) {
  if (!compress_) {
    WriteItem(kOculusRecordSonar, 0, unix_time, message);
    return;
  }
  const Bytes z = QCompress(message, 1);
  std::array<uint8_t, kOculusItemHeaderSize> h{};
  PutLe(h.data(), kOculusItemMagic);
  PutLe(h.data() + 4, static_cast<uint32_t>(kOculusItemHeaderSize));
  PutLe(h.data() + 8, kOculusRecordSonar);
  PutLe<uint16_t>(h.data() + 10, 0);
  PutLe(h.data() + 16, unix_time);
  PutLe<uint16_t>(h.data() + 24, 1);
  PutLe(h.data() + 28, static_cast<uint32_t>(message.size()));
  PutLe(h.data() + 32, static_cast<uint32_t>(z.size()));
  out_.write(reinterpret_cast<const char*>(h.data()), h.size());
  out_.write(reinterpret_cast<const char*>(z.data()), static_cast<std::streamsize>(z.size()));
  SERDP_CHECK_THROW(out_.good(), WriteError, path_.string(), ": write failed");
}

void OculusLogWriter::Close() {
  if (!out_.is_open()) return;
  out_.close();
  SERDP_CHECK_THROW(!out_.fail(), WriteError, path_.string(), ": close failed");
}

// ---- auto-detecting reader ---------------------------------------------------------------
SonarFileReader::SonarFileReader(const std::filesystem::path& path) : type_(DetectSonarFileType(path)) {
  switch (type_) {
    case SonarFileType::kRaw: {
      // A capture may start mid-stream: begin at the first valid message, wherever it is. A
      // file that starts with the magic is read from byte 0 (a damaged first ping is counted).
      std::ifstream in = OpenIn(path);
      std::array<uint8_t, 2> b{};
      const bool magic = ReadSome(in, b.data(), 2) == 2 && b[0] == 0x53 && b[1] == 0x4f;
      const uint64_t start = magic ? 0 : FindFirstMessage(path).value_or(0);
      if (start > 0) spdlog::warn("{}: {} bytes before the first sonar message skipped", path.string(), start);
      raw_ = std::make_unique<RawStreamReader>(path, start);
      break;
    }
    case SonarFileType::kOculusV1:
      log_ = std::make_unique<OculusLogReader>(path);
      break;
    case SonarFileType::kOculusV2Sqlite:
      throw FormatError(path.string() + ": .oculus v2 (SQLite) files are not supported; export as v1");
    case SonarFileType::kUnknown:
      throw FormatError(path.string() + ": not a sonar file (neither a raw Oculus stream nor a .oculus v1 log)");
  }
}

SonarFileReader::~SonarFileReader() = default;
SonarFileReader::SonarFileReader(SonarFileReader&&) noexcept = default;

std::optional<SonarRecord> SonarFileReader::Next() { return raw_ ? raw_->Next() : log_->Next(); }

SonarReaderStats SonarFileReader::stats() const { return raw_ ? raw_->stats() : log_->stats(); }

}  // namespace serdp::oculus
