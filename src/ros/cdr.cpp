#include "ros/cdr.h"

#include <bit>

#include "core/error.h"

namespace serdp::ros {

static_assert(std::endian::native == std::endian::little, "CdrWriter writes host order: little-endian hosts only");

CdrWriter::CdrWriter() : buf_{0x00, 0x01, 0x00, 0x00} {}

void CdrWriter::Align(size_t n) {
  const size_t body = buf_.size() - 4;  // alignment counts from the end of the header
  if (const size_t r = body % n) buf_.resize(buf_.size() + (n - r), 0);
}

void CdrWriter::String(const std::string& s) {
  Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
  buf_.insert(buf_.end(), s.begin(), s.end());
  buf_.push_back(0);
}

void CdrWriter::Bytes(std::span<const uint8_t> b) {
  Put<uint32_t>(static_cast<uint32_t>(b.size()));
  buf_.insert(buf_.end(), b.begin(), b.end());
}

CdrReader::CdrReader(std::span<const uint8_t> data) : data_(data) {
  if (data.size() < 4) throw FormatError("CDR: message shorter than its 4-byte encapsulation header");
  // Representation id: 0x0000 CDR_BE, 0x0001 CDR_LE (XCDR1); 0x0002/0x0003 are PL_CDR.
  if (data[0] != 0 || (data[1] != 0 && data[1] != 1))
    throw FormatError("CDR: unsupported encapsulation " + std::to_string(data[0]) + "," + std::to_string(data[1]) +
                      " (plain CDR, big- or little-endian, expected)");
  swap_ = data[1] == 0;
}

void CdrReader::Align(size_t n) {
  const size_t body = pos_ - 4;
  if (const size_t r = body % n) pos_ += n - r;
}

void CdrReader::Need(size_t n) const {
  if (pos_ > data_.size() || data_.size() - pos_ < n)
    throw FormatError("CDR: message ends at byte " + std::to_string(data_.size()) + ", needed " + std::to_string(n) +
                      " more at byte " + std::to_string(pos_));
}

uint32_t CdrReader::Count() {
  const uint32_t n = Get<uint32_t>();
  Need(n);
  return n;
}

std::string CdrReader::String() {
  const uint32_t n = Count();
  if (n == 0) return {};
  std::string s(reinterpret_cast<const char*>(data_.data() + pos_), n - 1);  // drop the NUL
  pos_ += n;
  return s;
}

std::span<const uint8_t> CdrReader::BytesView() {
  const uint32_t n = Count();
  auto v = data_.subspan(pos_, n);
  pos_ += n;
  return v;
}

std::vector<uint8_t> CdrReader::Bytes() {
  auto v = BytesView();
  return {v.begin(), v.end()};
}

}  // namespace serdp::ros
