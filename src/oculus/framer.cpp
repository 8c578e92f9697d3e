#include "oculus/framer.h"

#include <algorithm>

#include "oculus/byte_io.h"

namespace serdp::oculus {

StreamFramer::StreamFramer(uint32_t max_message_size) : max_message_size_(max_message_size) {}

void StreamFramer::Push(std::span<const uint8_t> data) {
  if (pos_ > 0 && (pos_ >= buf_.size() / 2 || pos_ == buf_.size())) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos_));
    pos_ = 0;
  }
  buf_.insert(buf_.end(), data.begin(), data.end());
}

std::optional<SharedBytes> StreamFramer::Pop() {
  while (true) {
    const size_t avail = buf_.size() - pos_;
    if (avail < 2) {
      // A lone trailing byte other than 0x53 can never start a message.
      if (avail == 1 && buf_[pos_] != 0x53) {
        if (!in_garbage_) ++stats_.resyncs;
        in_garbage_ = true;
        ++stats_.skipped_bytes;
        ++pos_;
      }
      return std::nullopt;
    }
    const uint8_t* p = buf_.data() + pos_;
    if (p[0] != 0x53 || p[1] != 0x4f) {
      // Scan for the next magic; keep a trailing 0x53 that may be its first half.
      const uint8_t* end = buf_.data() + buf_.size();
      const uint8_t* q = p + 1;
      while (q + 1 < end && !(q[0] == 0x53 && q[1] == 0x4f)) ++q;
      if (q + 1 == end && *q != 0x53) ++q;
      if (!in_garbage_) ++stats_.resyncs;
      in_garbage_ = true;
      stats_.skipped_bytes += static_cast<uint64_t>(q - p);
      pos_ += static_cast<size_t>(q - p);
      continue;
    }
    if (avail < kHeaderSize) return std::nullopt;
    const uint32_t payload = detail::GetLe<uint32_t>(p + 10);
    if (payload > max_message_size_ - kHeaderSize) {
      // Implausible size: this "SO" is garbage, skip it and rescan.
      if (!in_garbage_) ++stats_.resyncs;
      in_garbage_ = true;
      stats_.skipped_bytes += 2;
      pos_ += 2;
      continue;
    }
    const size_t total = kHeaderSize + payload;
    if (avail < total) return std::nullopt;
    auto msg = std::make_shared<Bytes>(p, p + total);
    pos_ += total;
    in_garbage_ = false;
    ++stats_.messages;
    return SharedBytes(std::move(msg));
  }
}

std::optional<Bytes> StreamFramer::Take(size_t n) {
  if (pending() < n) return std::nullopt;
  Bytes out(buf_.begin() + static_cast<std::ptrdiff_t>(pos_), buf_.begin() + static_cast<std::ptrdiff_t>(pos_ + n));
  pos_ += n;
  return out;
}

size_t StreamFramer::Reset() {
  const size_t n = buf_.size() - pos_;
  buf_.clear();
  pos_ = 0;
  in_garbage_ = false;
  return n;
}

}  // namespace serdp::oculus
