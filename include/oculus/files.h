#pragma once
// Sonar files:
//  * raw stream: Oculus messages back to back exactly as received on TCP (liboculus
//    oc_client -o); read with resynchronization on garbage.
//  * Oculus ViewPoint .oculus v1 logs: 48-byte file header (0x11223344), then 40-byte item
//    headers (0xaabbccdd) each followed by its payload; type 10 items hold one raw network
//    message, optionally qCompress'ed (4-byte big-endian length + zlib stream).
// Layouts in docs/oculus.md. Readers throw IoError (cannot open/read) or FormatError (bad
// file header); damaged items in the middle are skipped and counted.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "oculus/framer.h"
#include "oculus/ping.h"

namespace serdp::oculus {

enum class SonarFileType { kRaw, kOculusV1, kOculusV2Sqlite, kUnknown };
// From the first bytes: 0x53 0x4f -> raw, 0x11223344 LE -> .oculus v1, "SQLite format 3"
// -> .oculus v2 (not supported); otherwise raw if FindFirstMessage finds a message further
// on (a capture that starts mid-stream), else unknown. IoError if the file cannot be read.
SonarFileType DetectSonarFileType(const std::filesystem::path& path);
const char* SonarFileTypeName(SonarFileType t);

// Offset of the first valid Oculus message anywhere in the file: the "SO" magic, a known
// message id, a payload that ends inside the file and, for a simple ping result, a ping that
// passes ValidatePing. nullopt when there is none. IoError if the file cannot be read.
std::optional<uint64_t> FindFirstMessage(const std::filesystem::path& path);

inline constexpr uint32_t kOculusLogMagic = 0x11223344;
inline constexpr uint32_t kOculusItemMagic = 0xaabbccdd;
inline constexpr size_t kOculusLogHeaderSize = 48;
inline constexpr size_t kOculusItemHeaderSize = 40;
inline constexpr uint16_t kOculusRecordSonar = 10;         // rt_oculusSonar: one raw message
inline constexpr uint16_t kOculusRecordSonarStamp = 1010;  // ENSTA: {u64 s, u64 ns}

struct SonarRecord {
  SharedBytes message;              // one complete Oculus message (header + payload)
  std::optional<double> unix_time;  // .oculus item time (Unix seconds); none for raw
  uint64_t file_offset = 0;         // where the message (or its item header) starts
};

struct SonarReaderStats {
  uint64_t messages = 0;
  uint64_t resyncs = 0;        // raw: garbage runs skipped
  uint64_t skipped_bytes = 0;  // raw: garbage bytes
  uint64_t skipped_items = 0;  // .oculus: items of other types
  uint64_t bad_items = 0;      // .oculus: damaged items (bad magic/size, failed inflate)
  bool truncated = false;      // file ended inside a message/item
};

// Raw stream reader (messages back to back). Reads in chunks; memory stays bounded. Starts at
// byte `start` (SonarFileReader: FindFirstMessage); the bytes before it count as one resync.
class RawStreamReader {
 public:
  explicit RawStreamReader(const std::filesystem::path& path, uint64_t start = 0);
  std::optional<SonarRecord> Next();
  SonarReaderStats stats() const;

 private:
  std::filesystem::path path_;
  std::ifstream in_;
  StreamFramer framer_;
  uint64_t start_ = 0;     // garbage skipped before the first message
  uint64_t consumed_ = 0;  // bytes handed to the framer, from the file's start
  bool eof_ = false;
  SonarReaderStats stats_;
};

class RawStreamWriter {
 public:
  // IoError if the file cannot be created.
  explicit RawStreamWriter(const std::filesystem::path& path);
  void Write(std::span<const uint8_t> message);  // IoError on failure (disk full)
  void Close();
  uint64_t bytes_written() const { return bytes_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  uint64_t bytes_ = 0;
};

struct OculusLogHeader {
  std::string source = "Oculus";
  uint16_t version = 1;
  uint16_t encryption = 0;
  int64_t key = 0;
  double time = 0;  // file creation, Unix seconds
};

class OculusLogReader {
 public:
  // FormatError if the file header is not a .oculus v1 header (or encrypted).
  explicit OculusLogReader(const std::filesystem::path& path);
  // Next type-10 item (decompressed); other item types are skipped.
  std::optional<SonarRecord> Next();
  const OculusLogHeader& header() const { return header_; }
  SonarReaderStats stats() const { return stats_; }

 private:
  std::filesystem::path path_;
  std::ifstream in_;
  OculusLogHeader header_;
  uint64_t offset_ = 0;
  SonarReaderStats stats_;
};

class OculusLogWriter {
 public:
  // compress: store payloads as qCompress (zlib level 1) items.
  OculusLogWriter(const std::filesystem::path& path, double creation_unix_time, bool compress = false);
  // One type-10 item holding `message`, stamped with unix_time.
  void Write(std::span<const uint8_t> message, double unix_time);
  // Any item type (e.g. 1010 stamps); payload written verbatim, uncompressed.
  void WriteItem(uint16_t type, uint16_t version, double unix_time, std::span<const uint8_t> payload);
  void Close();

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  bool compress_;
};

// Opens a raw or .oculus v1 file by content. FormatError for unknown/unsupported types.
class SonarFileReader {
 public:
  explicit SonarFileReader(const std::filesystem::path& path);
  ~SonarFileReader();
  SonarFileReader(SonarFileReader&&) noexcept;
  std::optional<SonarRecord> Next();
  SonarFileType type() const { return type_; }
  SonarReaderStats stats() const;

 private:
  SonarFileType type_;
  std::unique_ptr<RawStreamReader> raw_;
  std::unique_ptr<OculusLogReader> log_;
};

// zlib helpers (qCompress framing: 4-byte big-endian length + zlib stream).
Bytes QCompress(std::span<const uint8_t> data, int level = 1);
// FormatError on a corrupt stream or if the result exceeds max_size.
Bytes QUncompress(std::span<const uint8_t> data, size_t max_size = kMaxMessageSize);

}  // namespace serdp::oculus
