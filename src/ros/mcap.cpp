#include "ros/mcap.h"

#include <lz4frame.h>
#include <spdlog/spdlog.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/yaml.h"

namespace serdp::ros {
namespace fs = std::filesystem;
namespace {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
// Record opcodes (spec: "Records").
enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

uint32_t Crc(std::span<const uint8_t> b, uint32_t crc = 0) {
  return static_cast<uint32_t>(::crc32(crc, b.data(), static_cast<uInt>(b.size())));
}

// Little-endian record body builder.
class Body {
 public:
  template <class T>
  Body& Int(T v) {
    for (size_t i = 0; i < sizeof(T); ++i) b_.push_back(static_cast<uint8_t>(static_cast<uint64_t>(v) >> (8 * i)));
    return *this;
  }
  Body& Str(const std::string& s) {
    Int<uint32_t>(static_cast<uint32_t>(s.size()));
    b_.insert(b_.end(), s.begin(), s.end());
    return *this;
  }
  Body& Raw(std::span<const uint8_t> d) {
    b_.insert(b_.end(), d.begin(), d.end());
    return *this;
  }
  Body& StrMap(const std::map<std::string, std::string>& m) {
    Body inner;
    for (const auto& [k, v] : m) inner.Str(k).Str(v);
    Int<uint32_t>(static_cast<uint32_t>(inner.b_.size()));
    return Raw(inner.b_);
  }
  template <class K, class V>
  Body& IntMap(const std::map<K, V>& m) {
    Int<uint32_t>(static_cast<uint32_t>(m.size() * (sizeof(K) + sizeof(V))));
    for (const auto& [k, v] : m) Int<K>(k).template Int<V>(v);
    return *this;
  }
  // opcode + uint64 length + body
  std::vector<uint8_t> Record(uint8_t op) const {
    Body r;
    r.Int<uint8_t>(op).Int<uint64_t>(b_.size()).Raw(b_);
    return std::move(r.b_);
  }
  const std::vector<uint8_t>& bytes() const { return b_; }

 private:
  std::vector<uint8_t> b_;
};

// Bounds-checked little-endian record body parser.
class Parse {
 public:
  Parse(std::span<const uint8_t> b, const char* what, uint64_t offset) : b_(b), what_(what), offset_(offset) {}
  template <class T>
  T Int() {
    Need(sizeof(T));
    uint64_t v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v |= static_cast<uint64_t>(b_[pos_ + i]) << (8 * i);
    pos_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::string Str() {
    const uint32_t n = Int<uint32_t>();
    Need(n);
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  std::span<const uint8_t> Bytes(uint64_t n) {
    Need(n);
    auto s = b_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  std::map<std::string, std::string> StrMap() {
    const uint32_t n = Int<uint32_t>();
    Parse inner(Bytes(n), what_, offset_);
    std::map<std::string, std::string> m;
    while (!inner.end()) {
      std::string k = inner.Str();
      m[k] = inner.Str();
    }
    return m;
  }
  template <class K, class V>
  std::map<K, V> IntMap() {
    const uint32_t n = Int<uint32_t>();
    Parse inner(Bytes(n), what_, offset_);
    std::map<K, V> m;
    while (!inner.end()) {
      const K k = inner.Int<K>();
      m[k] = inner.Int<V>();
    }
    return m;
  }
  std::span<const uint8_t> Rest() { return Bytes(b_.size() - pos_); }
  bool end() const { return pos_ >= b_.size(); }

 private:
  void Need(uint64_t n) const {
    if (n > b_.size() - pos_)
      throw FormatError(std::string("MCAP: ") + what_ + " record at byte " + std::to_string(offset_) +
                        " is shorter than its fields");
  }
  std::span<const uint8_t> b_;
  const char* what_;
  uint64_t offset_;
  size_t pos_ = 0;
};

std::vector<uint8_t> Compress(Compression c, std::span<const uint8_t> in, int level) {
  std::vector<uint8_t> out;
  if (c == Compression::kZstd) {
    out.resize(ZSTD_compressBound(in.size()));
    const size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), level);
    if (ZSTD_isError(n)) throw Error(std::string("zstd: ") + ZSTD_getErrorName(n));
    out.resize(n);
  } else {
    out.resize(LZ4F_compressFrameBound(in.size(), nullptr));
    const size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr);
    if (LZ4F_isError(n)) throw Error(std::string("lz4: ") + LZ4F_getErrorName(n));
    out.resize(n);
  }
  return out;
}

void Decompress(const std::string& c, std::span<const uint8_t> in, std::vector<uint8_t>& out, const std::string& what) {
  if (c == "zstd") {
    const size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(n)) throw FormatError(what + ": zstd: " + ZSTD_getErrorName(n));
    if (n != out.size())
      throw FormatError(what + ": zstd data decompresses to " + std::to_string(n) + " bytes, not the " +
                        std::to_string(out.size()) + " the chunk states");
    return;
  }
  if (c == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) throw Error("lz4: no decompression context");
    size_t done = 0, used = 0;
    size_t ret = 1;
    while (ret != 0 && used < in.size() && done < out.size()) {
      size_t dst = out.size() - done, src = in.size() - used;
      ret = LZ4F_decompress(ctx, out.data() + done, &dst, in.data() + used, &src, nullptr);
      if (LZ4F_isError(ret)) {
        LZ4F_freeDecompressionContext(ctx);
        throw FormatError(what + ": lz4: " + LZ4F_getErrorName(ret));
      }
      done += dst;
      used += src;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (done != out.size())
      throw FormatError(what + ": lz4 data decompresses to " + std::to_string(done) + " bytes, not the " +
                        std::to_string(out.size()) + " the chunk states");
    return;
  }
  throw FormatError(what + ": unsupported compression '" + c + "' (none, zstd, lz4)");
}

}  // namespace

std::string ToString(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    default:
      return "";
  }
}

Compression ParseCompression(const std::string& s) {
  if (s.empty() || s == "none") return Compression::kNone;
  if (s == "zstd") return Compression::kZstd;
  if (s == "lz4") return Compression::kLz4;
  throw InvalidArgument("MCAP compression '" + s + "': use none, zstd or lz4");
}

void McapWriterOptions::Validate() const {
  SERDP_CHECK_ARG(chunk_size >= 1024, "McapWriterOptions: chunk_size must be >= 1024 bytes");
  SERDP_CHECK_ARG(zstd_level >= 1 && zstd_level <= 19, "McapWriterOptions: zstd_level must be in 1..19");
}

void McapWriterOptions::Describe(YamlWriter& y) const {
  y.Field("compression", compression == Compression::kNone ? std::string("none") : ToString(compression));
  y.Field("chunk_size", chunk_size);
  y.Field("zstd_level", zstd_level);
  y.Field("profile", profile);
}

McapWriter::McapWriter(const fs::path& path, McapWriterOptions options) : path_(path), options_(std::move(options)) {
  options_.Validate();
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw CantCreateError("cannot create " + path.string());
  Put({std::begin(kMagic), std::end(kMagic)});
  Put(Body().Str(options_.profile).Str("serdp").Record(kHeader));
}

McapWriter::~McapWriter() {
  if (closed_) return;
  try {
    Close();
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", path_.string(), e.what());
  }
}

void McapWriter::Put(const std::vector<uint8_t>& bytes) {
  out_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw WriteError("writing " + path_.string() + " failed at byte " + std::to_string(pos_));
  pos_ += bytes.size();
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding, const std::string& data) {
  McapSchema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};  // 0 = no schema
  Body b;
  b.Int<uint16_t>(s.id).Str(s.name).Str(s.encoding).Str(s.data);
  Put(b.Record(kSchema));  // before the open chunk in the file: readers meet it first
  schemas_.push_back(s);
  return s.id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  SERDP_CHECK_ARG(schema_id <= schemas_.size(), "MCAP channel " + topic + ": unknown schema id");
  McapChannel c{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata};
  Body b;
  b.Int<uint16_t>(c.id).Int<uint16_t>(c.schema_id).Str(c.topic).Str(c.message_encoding).StrMap(c.metadata);
  Put(b.Record(kChannel));
  channels_.push_back(c);
  return c.id;
}

void McapWriter::AddMetadata(const std::string& name, const std::map<std::string, std::string>& metadata) {
  const uint64_t at = pos_;
  auto rec = Body().Str(name).StrMap(metadata).Record(kMetadata);
  Put(rec);
  metadata_index_.push_back({name, {at, rec.size()}});
}

void McapWriter::Write(uint16_t channel_id, uint64_t log_time, uint64_t publish_time, std::span<const uint8_t> data) {
  SERDP_CHECK_ARG(channel_id < channels_.size(), "MCAP: message on unknown channel " + std::to_string(channel_id));
  if (chunk_.empty()) chunk_start_ = log_time, chunk_end_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  chunk_index_[channel_id].push_back({log_time, chunk_.size()});
  Body b;
  b.Int<uint16_t>(channel_id)
      .Int<uint32_t>(sequence_[channel_id]++)
      .Int<uint64_t>(log_time)
      .Int<uint64_t>(publish_time);
  b.Raw(data);
  const auto rec = b.Record(kMessage);
  chunk_.insert(chunk_.end(), rec.begin(), rec.end());
  ++message_count_;
  ++channel_counts_[channel_id];
  first_time_ = std::min(first_time_, log_time);
  last_time_ = std::max(last_time_, log_time);
  if (chunk_.size() >= options_.chunk_size) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  ChunkIndex ci;
  ci.start = chunk_start_;
  ci.end = chunk_end_;
  ci.offset = pos_;
  ci.uncompressed = chunk_.size();
  std::vector<uint8_t> packed;
  const bool compress = options_.compression != Compression::kNone;
  if (compress) packed = Compress(options_.compression, chunk_, options_.zstd_level);
  const auto& records = compress ? packed : chunk_;
  ci.compressed = records.size();
  Body b;
  b.Int<uint64_t>(chunk_start_).Int<uint64_t>(chunk_end_).Int<uint64_t>(chunk_.size()).Int<uint32_t>(Crc(chunk_));
  b.Str(ToString(options_.compression)).Int<uint64_t>(records.size()).Raw(records);
  const auto rec = b.Record(kChunk);
  Put(rec);
  ci.length = rec.size();
  const uint64_t index_start = pos_;
  for (const auto& [channel, entries] : chunk_index_) {
    Body m;
    m.Int<uint16_t>(channel).Int<uint32_t>(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) m.Int<uint64_t>(t).Int<uint64_t>(off);
    ci.index_offsets[channel] = pos_;
    Put(m.Record(kMessageIndex));
  }
  ci.index_length = pos_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_index_.clear();
}

void McapWriter::Close() {
  if (closed_) return;
  closed_ = true;
  FlushChunk();
  Put(Body().Int<uint32_t>(0).Record(kDataEnd));  // data section CRC 0: not computed

  const uint64_t summary_start = pos_;
  std::vector<uint8_t> summary;
  struct Group {
    uint8_t op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto add = [&](uint8_t op, const std::vector<uint8_t>& rec) {
    if (groups.empty() || groups.back().op != op) groups.push_back({op, summary_start + summary.size(), 0});
    groups.back().length += rec.size();
    summary.insert(summary.end(), rec.begin(), rec.end());
  };
  for (const auto& s : schemas_)
    add(kSchema, Body().Int<uint16_t>(s.id).Str(s.name).Str(s.encoding).Str(s.data).Record(kSchema));
  for (const auto& c : channels_)
    add(kChannel, Body()
                      .Int<uint16_t>(c.id)
                      .Int<uint16_t>(c.schema_id)
                      .Str(c.topic)
                      .Str(c.message_encoding)
                      .StrMap(c.metadata)
                      .Record(kChannel));
  Body st;
  st.Int<uint64_t>(message_count_)
      .Int<uint16_t>(static_cast<uint16_t>(schemas_.size()))
      .Int<uint32_t>(static_cast<uint32_t>(channels_.size()))
      .Int<uint32_t>(0)  // attachments
      .Int<uint32_t>(static_cast<uint32_t>(metadata_index_.size()))
      .Int<uint32_t>(static_cast<uint32_t>(chunk_indexes_.size()))
      .Int<uint64_t>(message_count_ ? first_time_ : 0)
      .Int<uint64_t>(message_count_ ? last_time_ : 0)
      .IntMap(channel_counts_);
  add(kStatistics, st.Record(kStatistics));
  for (const auto& ci : chunk_indexes_) {
    Body b;
    b.Int<uint64_t>(ci.start).Int<uint64_t>(ci.end).Int<uint64_t>(ci.offset).Int<uint64_t>(ci.length);
    b.IntMap(ci.index_offsets).Int<uint64_t>(ci.index_length).Str(ToString(options_.compression));
    b.Int<uint64_t>(ci.compressed).Int<uint64_t>(ci.uncompressed);
    add(kChunkIndex, b.Record(kChunkIndex));
  }
  for (const auto& [name, where] : metadata_index_)
    add(kMetadataIndex, Body().Int<uint64_t>(where.first).Int<uint64_t>(where.second).Str(name).Record(kMetadataIndex));
  const uint64_t offsets_start = summary_start + summary.size();
  for (const auto& g : groups) {
    const auto rec = Body().Int<uint8_t>(g.op).Int<uint64_t>(g.start).Int<uint64_t>(g.length).Record(kSummaryOffset);
    summary.insert(summary.end(), rec.begin(), rec.end());
  }
  // Footer: the CRC covers the summary and summary offset sections and the footer up to
  // and including summary_offset_start.
  Body footer_head;
  footer_head.Int<uint8_t>(kFooter).Int<uint64_t>(20).Int<uint64_t>(summary_start).Int<uint64_t>(offsets_start);
  const uint32_t crc = Crc(footer_head.bytes(), Crc(summary));
  Put(summary);
  Body footer = footer_head;
  footer.Int<uint32_t>(crc);
  Put(footer.bytes());
  Put({std::begin(kMagic), std::end(kMagic)});
  out_.close();
  if (!out_) throw WriteError("closing " + path_.string() + " failed");
}

// ---------------------------------------------------------------------------------------

McapReader::McapReader(const fs::path& path) : path_(path) {
  in_.open(path, std::ios::binary);
  if (!in_) throw NoInputError("cannot open " + path.string());
  std::error_code ec;
  size_ = fs::file_size(path, ec);
  uint8_t magic[8] = {};
  in_.read(reinterpret_cast<char*>(magic), 8);
  if (!in_ || std::memcmp(magic, kMagic, 8) != 0) throw FormatError(path.string() + ": not an MCAP file (no magic)");
  pos_ = 8;
  data_end_ = size_;
  ReadSummary();
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(pos_));
  Record h;
  if (!ReadRecord(h) || h.op != kHeader) throw FormatError(path.string() + ": MCAP without a header record");
}

McapReader::~McapReader() = default;

void McapReader::ReadSummary() {
  constexpr uint64_t kFooterBytes = 1 + 8 + 20;
  if (size_ < 8 + kFooterBytes + 8) {
    truncated_ = true;
    return;
  }
  std::vector<uint8_t> tail(kFooterBytes + 8);
  in_.seekg(static_cast<std::streamoff>(size_ - tail.size()));
  in_.read(reinterpret_cast<char*>(tail.data()), static_cast<std::streamsize>(tail.size()));
  if (!in_ || std::memcmp(tail.data() + kFooterBytes, kMagic, 8) != 0 || tail[0] != kFooter) {
    truncated_ = true;
    return;
  }
  Parse f(std::span<const uint8_t>(tail).subspan(9, 20), "footer", size_ - tail.size());
  const uint64_t summary_start = f.Int<uint64_t>();
  const uint64_t offsets_start = f.Int<uint64_t>();
  const uint32_t crc = f.Int<uint32_t>();
  const uint64_t footer_at = size_ - tail.size();
  if (summary_start == 0) return;  // complete, but without a summary
  if (summary_start > footer_at || (offsets_start != 0 && offsets_start > footer_at))
    throw FormatError(path_.string() + ": MCAP footer points outside the file");
  std::vector<uint8_t> summary(footer_at - summary_start);
  in_.seekg(static_cast<std::streamoff>(summary_start));
  in_.read(reinterpret_cast<char*>(summary.data()), static_cast<std::streamsize>(summary.size()));
  if (!in_) throw IoError("reading the summary of " + path_.string() + " failed");
  if (crc != 0 && Crc(std::span<const uint8_t>(tail).first(1 + 8 + 16), Crc(summary)) != crc)
    throw FormatError(path_.string() + ": MCAP summary CRC mismatch (summary at byte " + std::to_string(summary_start) +
                      ")");
  size_t p = 0;
  while (p + 9 <= summary.size()) {
    const uint8_t op = summary[p];
    Parse lp(std::span<const uint8_t>(summary).subspan(p + 1, 8), "summary", summary_start + p);
    const uint64_t len = lp.Int<uint64_t>();
    if (len > summary.size() - p - 9) throw FormatError(path_.string() + ": MCAP summary record overruns the summary");
    Handle(op, std::span<const uint8_t>(summary).subspan(p + 9, len), summary_start + p, false);
    p += 9 + len;
  }
  summary_ = true;
  data_end_ = summary_start;
  for (const auto& [at, len] : metadata_at_) {  // the metadata records the index points to
    if (at < 8 || len < 9 || at + len > summary_start)
      throw FormatError(path_.string() + ": MCAP metadata index outside the data");
    std::vector<uint8_t> rec(len);
    in_.seekg(static_cast<std::streamoff>(at));
    in_.read(reinterpret_cast<char*>(rec.data()), static_cast<std::streamsize>(len));
    if (!in_ || rec[0] != kMetadata)
      throw FormatError(path_.string() + ": MCAP metadata index points to no metadata record");
    Handle(kMetadata, std::span<const uint8_t>(rec).subspan(9), at, false);
  }
}

std::string McapReader::note() const {
  if (!truncated_) return {};
  return path_.string() + ": no summary (the file is cut short): read " + std::to_string(chunks_read_) +
         " complete chunks, up to byte " + std::to_string(last_complete_) + " of " + std::to_string(size_);
}

bool McapReader::ReadRecord(Record& r) {
  if (pos_ + 9 > data_end_) return false;
  uint8_t head[9];
  in_.read(reinterpret_cast<char*>(head), 9);
  if (!in_) return false;
  uint64_t len = 0;
  for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(head[1 + i]) << (8 * i);
  if (len > data_end_ - pos_ - 9) {
    if (!truncated_)
      throw FormatError(path_.string() + ": MCAP record at byte " + std::to_string(pos_) + " overruns the file");
    return false;  // the incomplete record of a file cut short
  }
  r.op = head[0];
  r.offset = pos_;
  r.body.resize(len);
  in_.read(reinterpret_cast<char*>(r.body.data()), static_cast<std::streamsize>(len));
  if (!in_) return false;
  pos_ += 9 + len;
  last_complete_ = pos_;
  return true;
}

const McapSchema* McapReader::SchemaOf(const McapChannel& c) const {
  auto it = schemas_.find(c.schema_id);
  return it == schemas_.end() ? nullptr : &it->second;
}

void McapReader::Handle(uint8_t op, std::span<const uint8_t> body, uint64_t offset, bool in_chunk) {
  switch (op) {
    case kSchema: {
      Parse p(body, "schema", offset);
      McapSchema s;
      s.id = p.Int<uint16_t>();
      s.name = p.Str();
      s.encoding = p.Str();
      s.data = p.Str();
      schemas_[s.id] = std::move(s);
      break;
    }
    case kChannel: {
      Parse p(body, "channel", offset);
      McapChannel c;
      c.id = p.Int<uint16_t>();
      c.schema_id = p.Int<uint16_t>();
      c.topic = p.Str();
      c.message_encoding = p.Str();
      c.metadata = p.StrMap();
      channels_[c.id] = std::move(c);
      break;
    }
    case kMessage: {
      Parse p(body, "message", offset);
      McapMessage m;
      m.channel_id = p.Int<uint16_t>();
      m.sequence = p.Int<uint32_t>();
      m.log_time = p.Int<uint64_t>();
      m.publish_time = p.Int<uint64_t>();
      auto d = p.Rest();
      m.data.assign(d.begin(), d.end());
      pending_ = std::move(m);
      break;
    }
    case kChunk:
      if (in_chunk) throw FormatError(path_.string() + ": MCAP chunk inside a chunk");
      OpenChunk(body, offset);
      break;
    case kMetadata: {
      Parse p(body, "metadata", offset);
      std::string name = p.Str();
      metadata_[name] = p.StrMap();
      break;
    }
    case kStatistics: {
      Parse p(body, "statistics", offset);
      McapStatistics s;
      s.message_count = p.Int<uint64_t>();
      p.Int<uint16_t>();
      p.Int<uint32_t>();
      p.Int<uint32_t>();
      p.Int<uint32_t>();
      s.chunk_count = p.Int<uint32_t>();
      s.message_start_time = p.Int<uint64_t>();
      s.message_end_time = p.Int<uint64_t>();
      s.channel_message_counts = p.IntMap<uint16_t, uint64_t>();
      stats_ = s;
      break;
    }
    case kMetadataIndex:
      if (!in_chunk) {
        Parse p(body, "metadata index", offset);
        const uint64_t at = p.Int<uint64_t>();
        metadata_at_.push_back({at, p.Int<uint64_t>()});
      }
      break;
    case kDataEnd:
    case kFooter:
      if (!in_chunk) done_ = true;
      break;
    default:  // indexes, attachments, summary offsets: not needed to stream messages
      break;
  }
}

void McapReader::OpenChunk(std::span<const uint8_t> body, uint64_t offset) {
  const std::string what =
      path_.string() + ": MCAP chunk " + std::to_string(chunks_read_) + " at byte " + std::to_string(offset);
  Parse p(body, "chunk", offset);
  p.Int<uint64_t>();
  p.Int<uint64_t>();
  const uint64_t size = p.Int<uint64_t>();
  const uint32_t crc = p.Int<uint32_t>();
  const std::string compression = p.Str();
  const uint64_t n = p.Int<uint64_t>();
  auto records = p.Bytes(n);
  if (size > (uint64_t{1} << 34)) throw FormatError(what + ": states an uncompressed size of " + std::to_string(size));
  if (compression.empty()) {
    if (n != size)
      throw FormatError(what + ": uncompressed records of " + std::to_string(n) + " bytes, chunk states " +
                        std::to_string(size));
    chunk_.assign(records.begin(), records.end());
  } else {
    chunk_.assign(size, 0);
    Decompress(compression, records, chunk_, what);
  }
  if (crc != 0 && Crc(chunk_) != crc) throw FormatError(what + ": CRC mismatch (the chunk's records are corrupt)");
  chunk_pos_ = 0;
  chunk_offset_ = offset;
  ++chunks_read_;
}

std::optional<McapMessage> McapReader::Next() {
  while (true) {
    while (chunk_pos_ < chunk_.size()) {
      if (chunk_.size() - chunk_pos_ < 9)
        throw FormatError(path_.string() + ": MCAP chunk at byte " + std::to_string(chunk_offset_) +
                          " ends inside a record");
      Parse lp(std::span<const uint8_t>(chunk_).subspan(chunk_pos_ + 1, 8), "chunk", chunk_offset_);
      const uint64_t len = lp.Int<uint64_t>();
      if (len > chunk_.size() - chunk_pos_ - 9)
        throw FormatError(path_.string() + ": MCAP record in the chunk at byte " + std::to_string(chunk_offset_) +
                          " overruns the chunk");
      const uint8_t op = chunk_[chunk_pos_];
      auto body = std::span<const uint8_t>(chunk_).subspan(chunk_pos_ + 9, len);
      chunk_pos_ += 9 + len;
      Handle(op, body, chunk_offset_, true);
      if (pending_) {
        auto m = std::move(pending_);
        pending_.reset();
        return m;
      }
    }
    chunk_.clear();
    chunk_pos_ = 0;
    if (done_) return std::nullopt;
    Record r;
    if (!ReadRecord(r)) {
      if (truncated_) spdlog::warn("{}", note());
      done_ = true;
      return std::nullopt;
    }
    Handle(r.op, r.body, r.offset, false);
    if (pending_) {
      auto m = std::move(pending_);
      pending_.reset();
      return m;
    }
  }
}

}  // namespace serdp::ros
