#pragma once
// Splits a byte stream (TCP data, raw files) into Oculus messages, resynchronizing on
// garbage by scanning for the "SO" (0x53 0x4f) magic. Used by the client, the simulator
// and the raw-file reader, so all three recover from corruption the same way.
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "oculus/ping.h"

namespace serdp::oculus {

struct FramerStats {
  uint64_t messages = 0;       // complete messages emitted
  uint64_t resyncs = 0;        // times the stream lost sync and scanned for the magic
  uint64_t skipped_bytes = 0;  // bytes discarded while resynchronizing
};

class StreamFramer {
 public:
  // Messages whose payloadSize would exceed max_message_size are treated as garbage.
  explicit StreamFramer(uint32_t max_message_size = kMaxMessageSize);

  // Appends bytes. The internal buffer holds at most one partial message plus `data`.
  void Push(std::span<const uint8_t> data);
  // Next complete message (header + payload), or nullopt if more bytes are needed.
  std::optional<SharedBytes> Pop();
  // Removes exactly n raw bytes from the front if that many are buffered (for peers whose
  // header understates the message, e.g. Blueprint's zeroed v1 fire message), else nullopt.
  std::optional<Bytes> Take(size_t n);
  // Drops a partial message (after a disconnect). Returns the number of bytes dropped.
  size_t Reset();
  // Bytes buffered but not yet emitted.
  size_t pending() const { return buf_.size() - pos_; }
  const FramerStats& stats() const { return stats_; }

 private:
  std::vector<uint8_t> buf_;
  size_t pos_ = 0;
  bool in_garbage_ = false;
  uint32_t max_message_size_;
  FramerStats stats_;
};

}  // namespace serdp::oculus
