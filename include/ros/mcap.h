#pragma once
// MCAP (https://mcap.dev/spec, major version 0): a writer producing the full layout (magic,
// header, schemas + channels, zstd/lz4/uncompressed chunks each followed by its message
// indexes, metadata, data end, summary with schemas, channels, statistics, chunk and metadata
// indexes, summary offsets, footer, magic) and a sequential reader that checks chunk and
// summary CRCs and reads a file without a summary (a recording cut short) up to its last
// complete record. Written from the published specification. See docs/ros.md.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace serdp {
class YamlWriter;
}

namespace serdp::ros {

enum class Compression { kNone, kZstd, kLz4 };
std::string ToString(Compression c);                 // "", "zstd", "lz4" (the spec's names)
Compression ParseCompression(const std::string& s);  // "none"/"" | "zstd" | "lz4"; InvalidArgument

struct McapSchema {
  uint16_t id = 0;
  std::string name, encoding;  // e.g. "sensor_msgs/msg/Image", "ros2msg"
  std::string data;            // the definition text
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic, message_encoding;  // e.g. "/stereo/left/image_raw", "cdr"
  std::map<std::string, std::string> metadata;
};

struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;  // ns
  std::vector<uint8_t> data;
};

struct McapWriterOptions {
  Compression compression = Compression::kZstd;
  uint64_t chunk_size = 4u << 20;  // uncompressed bytes per chunk before it is written
  int zstd_level = 3;              // 1..19
  std::string profile = "ros2";
  void Validate() const;
  void Describe(YamlWriter& y) const;
};

// Throws CantCreateError (cannot create), WriteError (write failed). Close() finishes the
// file; the destructor closes without throwing (errors logged) if Close() was not called.
class McapWriter {
 public:
  McapWriter(const std::filesystem::path& path, McapWriterOptions options = {});
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata = {});
  void AddMetadata(const std::string& name, const std::map<std::string, std::string>& metadata);
  // Messages must come in non-decreasing log_time per file for readers that stream.
  void Write(uint16_t channel_id, uint64_t log_time, uint64_t publish_time, std::span<const uint8_t> data);
  void Close();

  uint64_t message_count() const { return message_count_; }
  uint64_t chunk_count() const { return chunk_indexes_.size(); }

 private:
  struct ChunkIndex {
    uint64_t start = 0, end = 0, offset = 0, length = 0;
    std::map<uint16_t, uint64_t> index_offsets;
    uint64_t index_length = 0, compressed = 0, uncompressed = 0;
  };
  void FlushChunk();
  void Put(const std::vector<uint8_t>& bytes);

  std::filesystem::path path_;
  McapWriterOptions options_;
  std::ofstream out_;
  uint64_t pos_ = 0;
  bool closed_ = false;
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::vector<std::pair<std::string, std::pair<uint64_t, uint64_t>>> metadata_index_;  // name, offset, length
  std::vector<uint8_t> chunk_;  // uncompressed records of the open chunk
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;  // channel -> (t, offset)
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<uint16_t, uint64_t> channel_counts_;
  std::map<uint16_t, uint32_t> sequence_;
  uint64_t message_count_ = 0, first_time_ = UINT64_MAX, last_time_ = 0;
};

struct McapStatistics {
  uint64_t message_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0, message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

// Reads records in file order. Schemas and channels are known from the summary when the file
// has one, else as the scan meets them. Throws IoError (cannot open), FormatError (not MCAP,
// malformed record, a chunk or summary CRC mismatch naming the chunk and its offset,
// unsupported compression).
class McapReader {
 public:
  explicit McapReader(const std::filesystem::path& path);
  ~McapReader();

  // Next message in file order; nullopt at the end of the data (or of what is complete).
  std::optional<McapMessage> Next();

  bool has_summary() const { return summary_; }
  // The file does not end in a footer + magic: it is read up to its last complete record.
  bool truncated() const { return truncated_; }
  // One line on what was read without a summary (empty when the file is complete).
  std::string note() const;
  int64_t chunks_read() const { return chunks_read_; }
  const std::map<uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<uint16_t, McapChannel>& channels() const { return channels_; }
  const std::map<std::string, std::map<std::string, std::string>>& metadata() const { return metadata_; }
  std::optional<McapStatistics> statistics() const { return stats_; }
  const McapSchema* SchemaOf(const McapChannel& c) const;
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Record {
    uint8_t op = 0;
    uint64_t offset = 0;
    std::vector<uint8_t> body;
  };
  bool ReadRecord(Record& r);  // false at a clean or truncated end
  void ReadSummary();
  // Handles one record (from the data section or a chunk); a message goes to pending_.
  void Handle(uint8_t op, std::span<const uint8_t> body, uint64_t offset, bool in_chunk);
  void OpenChunk(std::span<const uint8_t> body, uint64_t offset);

  std::filesystem::path path_;
  std::ifstream in_;
  uint64_t size_ = 0, pos_ = 0, data_end_ = 0;
  bool summary_ = false, truncated_ = false, done_ = false;
  int64_t chunks_read_ = 0;
  uint64_t last_complete_ = 0;
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  std::map<std::string, std::map<std::string, std::string>> metadata_;
  std::optional<McapStatistics> stats_;
  std::vector<std::pair<uint64_t, uint64_t>> metadata_at_;  // from the summary's metadata index
  std::vector<uint8_t> chunk_;                              // records of the chunk being read
  size_t chunk_pos_ = 0;
  uint64_t chunk_offset_ = 0;
  std::optional<McapMessage> pending_;
};

}  // namespace serdp::ros
