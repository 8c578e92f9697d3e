#pragma once
// ROS 1 bag files (format 2.0, rosbag's): a reader of the record stream and the ROS 1
// serialization of the messages serdp reads (ros/messages.h structs). Written from the
// published "Bag Format 2.0" description: "#ROSBAG V2.0\n", then records of
// [header_len][header: (field_len, "name=value")...][data_len][data]; op 0x03 bag header
// (index_pos, conn_count, chunk_count), 0x05 chunk (compression none / bz2 / lz4, size),
// inside chunks 0x07 connection and 0x02 message data (conn, time); after each chunk 0x04
// index data; at index_pos the connections again and 0x06 chunk info (per-connection
// counts). ROS 1 serialization: little endian, no alignment, strings and variable arrays
// uint32 length-prefixed, time = uint32 sec + uint32 nsec, Header = seq, stamp, frame_id.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ros/messages.h"

namespace serdp::ros {

struct BagConnection {
  uint32_t id = 0;
  std::string topic, type, md5sum, message_definition;  // type: "sensor_msgs/Image"
};

struct BagMessage {
  uint32_t conn = 0;
  Time time;                  // the record's receipt time (not the header stamp)
  std::vector<uint8_t> data;  // ROS 1 serialized message
};

// Reads messages in file order (chunk by chunk: rosbag writes in call order). With the
// index (a complete file) it knows the connections and message counts up front; without
// it (cut short, or never closed) it scans the chunks up to the last complete one, and
// truncated() / note() say so. Throws FormatError for what is not a 2.0 bag or a chunk
// that does not decompress (naming its offset), IoError when the file cannot be read.
class BagReader {
 public:
  explicit BagReader(const std::filesystem::path& path);
  std::optional<BagMessage> Next();

  bool indexed() const { return indexed_; }
  bool truncated() const { return truncated_; }
  std::string note() const;
  // All connections seen so far (all of them when indexed(), or after a full pass).
  const std::map<uint32_t, BagConnection>& connections() const { return connections_; }
  // Messages per connection from the chunk infos (indexed() only).
  const std::map<uint32_t, uint64_t>& counts() const { return counts_; }
  uint64_t chunks_read() const { return chunks_read_; }

 private:
  struct Record {
    std::map<std::string, std::string> fields;
    std::vector<uint8_t> data;
    uint64_t offset = 0;
  };
  bool ReadRecord(Record& r);  // false at the end or at an incomplete record (truncated_)
  void ReadIndex(uint64_t index_pos);
  void TakeConnection(const Record& r);
  bool NextChunk();

  std::filesystem::path path_;
  std::ifstream in_;
  uint64_t size_ = 0, pos_ = 0, index_pos_ = 0;
  uint64_t last_complete_chunk_end_ = 0, chunks_read_ = 0;
  bool indexed_ = false, truncated_ = false, done_ = false;
  std::map<uint32_t, BagConnection> connections_;
  std::map<uint32_t, uint64_t> counts_;
  std::vector<uint8_t> chunk_;  // the current chunk, decompressed
  size_t chunk_pos_ = 0;
};

// ROS 1 deserialization; FormatError when the bytes are too short. The header's seq is dropped.
void DeserializeRos1(std::span<const uint8_t> b, Image& m);
void DeserializeRos1(std::span<const uint8_t> b, CompressedImage& m);
void DeserializeRos1(std::span<const uint8_t> b, CameraInfo& m);
void DeserializeRos1(std::span<const uint8_t> b, OculusPing& m);
void DeserializeRos1(std::span<const uint8_t> b, ProjectedSonarImage& m);
void DeserializeRos1(std::span<const uint8_t> b, TFMessage& m);
template <class T>
T DeserializeRos1(std::span<const uint8_t> b) {
  T m;
  DeserializeRos1(b, m);
  return m;
}
// The header stamp of a ROS 1 message that starts with std_msgs/Header.
Time Ros1StampOf(std::span<const uint8_t> b);
Header Ros1HeaderOf(std::span<const uint8_t> b);

}  // namespace serdp::ros
