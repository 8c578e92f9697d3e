#pragma once
// CDR as ROS 2 serializes messages (rmw over Fast DDS / Cyclone: XCDR1, plain CDR,
// little-endian): a 4-byte encapsulation header {0x00, 0x01, 0x00, 0x00}, then the fields in
// declaration order, each primitive aligned to its own size (at most 8) counted from the end
// of the header; strings as uint32 length (with the NUL) + bytes + NUL; sequences as uint32
// count + elements; fixed arrays without a count.
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace serdp::ros {

class CdrWriter {
 public:
  CdrWriter();
  template <class T>
  void Put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    Align(sizeof(T));
    const size_t at = buf_.size();
    buf_.resize(at + sizeof(T));
    std::memcpy(buf_.data() + at, &v, sizeof(T));  // little-endian hosts only (checked in .cpp)
  }
  void Bool(bool v) { Put<uint8_t>(v ? 1 : 0); }
  void String(const std::string& s);
  void Bytes(std::span<const uint8_t> b);  // uint8[]: count + bytes
  template <class T>
  void Sequence(const std::vector<T>& v) {
    Put<uint32_t>(static_cast<uint32_t>(v.size()));
    for (const T& x : v) Put<T>(x);
  }
  template <class T>
  void Array(std::span<const T> v) {  // fixed-size array: no count
    for (const T& x : v) Put<T>(x);
  }
  std::vector<uint8_t> Take() { return std::move(buf_); }
  size_t size() const { return buf_.size(); }

 private:
  void Align(size_t n);
  std::vector<uint8_t> buf_;
};

// Reads what CdrWriter writes (and big-endian CDR, swapping). Throws FormatError (with the
// offset) when the buffer ends early or a count is larger than what is left.
class CdrReader {
 public:
  explicit CdrReader(std::span<const uint8_t> data);
  template <class T>
  T Get() {
    static_assert(std::is_arithmetic_v<T>);
    Align(sizeof(T));
    Need(sizeof(T));
    T v;
    if (swap_ && sizeof(T) > 1) {
      uint8_t tmp[sizeof(T)];
      for (size_t i = 0; i < sizeof(T); ++i) tmp[i] = data_[pos_ + sizeof(T) - 1 - i];
      std::memcpy(&v, tmp, sizeof(T));
    } else {
      std::memcpy(&v, data_.data() + pos_, sizeof(T));
    }
    pos_ += sizeof(T);
    return v;
  }
  bool Bool() { return Get<uint8_t>() != 0; }
  std::string String();
  std::vector<uint8_t> Bytes();
  // A view of a uint8[] inside the buffer (no copy).
  std::span<const uint8_t> BytesView();
  template <class T>
  std::vector<T> Sequence() {
    const uint32_t n = Count();
    std::vector<T> v(n);
    for (auto& x : v) x = Get<T>();
    return v;
  }
  template <class T, size_t N>
  void Array(T (&out)[N]) {
    for (auto& x : out) x = Get<T>();
  }
  uint32_t Count();  // a sequence count, checked against what is left (1 byte per element)
  size_t offset() const { return pos_; }

 private:
  void Align(size_t n);
  void Need(size_t n) const;
  std::span<const uint8_t> data_;
  size_t pos_ = 4;
  bool swap_ = false;
};

}  // namespace serdp::ros
