#include "videoencoder/gpmf.h"

#include <algorithm>
#include <cstring>
#include <optional>

#include "core/error.h"

namespace serdp::videoencoder {
namespace {

constexpr uint32_t kMaxRepeat = 65535;

void PutU32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}
void PutU64(std::vector<uint8_t>& out, uint64_t v) {
  for (int s = 56; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}
void PutKey(std::vector<uint8_t>& out, const char* fourcc, char type, uint32_t struct_size, uint32_t repeat) {
  out.insert(out.end(), fourcc, fourcc + 4);
  out.push_back(static_cast<uint8_t>(type));
  out.push_back(static_cast<uint8_t>(struct_size));
  out.push_back(static_cast<uint8_t>(repeat >> 8));
  out.push_back(static_cast<uint8_t>(repeat));
}
void Pad4(std::vector<uint8_t>& out) {
  while (out.size() % 4) out.push_back(0);
}

// Struct size/repeat for a nest holding `bytes` (a multiple of 4): gpmf-write's choice (1, then
// 4) while it fits, else the smallest multiple of 4 that keeps repeat <= 65535. The caller pads
// the nest with zero words (GPMF_KEY_END, skipped by gpmf-parser) up to struct*repeat.
std::pair<uint32_t, uint32_t> NestShape(size_t bytes) {
  if (bytes <= kMaxRepeat) return {1, static_cast<uint32_t>(bytes)};
  if (bytes / 4 <= kMaxRepeat) return {4, static_cast<uint32_t>(bytes / 4)};
  uint32_t s = 4 * static_cast<uint32_t>((bytes + 4ull * kMaxRepeat - 1) / (4ull * kMaxRepeat));
  SERDP_CHECK_ARG(s <= 252, "GPMF nest too large: ", bytes, " bytes");
  return {s, static_cast<uint32_t>((bytes + s - 1) / s)};
}

void WriteNest(std::vector<uint8_t>& out, const char* fourcc, const std::vector<uint8_t>& content) {
  auto [s, r] = NestShape(content.size());
  PutKey(out, fourcc, 0, s, r);
  out.insert(out.end(), content.begin(), content.end());
  out.resize(out.size() + (static_cast<size_t>(s) * r - content.size()), 0);
}

uint32_t GetU32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}
uint64_t GetU64(const uint8_t* p) { return (uint64_t{GetU32(p)} << 32) | GetU32(p + 4); }

struct Klv {
  char key[5] = {};
  char type = 0;
  uint32_t struct_size = 0, repeat = 0;
  size_t data_offset = 0, data_size = 0;  // data_size = struct*repeat (unpadded)
  size_t next = 0;                        // offset after the padded data
};

// Reads the KLV at `pos` within [begin, end). Returns nullopt for a zero padding word.
std::optional<Klv> ReadKlv(std::span<const uint8_t> buf, size_t pos, size_t end) {
  if (pos + 4 <= end && GetU32(&buf[pos]) == 0) return std::nullopt;
  SERDP_CHECK_THROW(pos + 8 <= end, FormatError, "GPMF: truncated key header at offset ", pos);
  Klv k;
  std::memcpy(k.key, &buf[pos], 4);
  for (int i = 0; i < 4; ++i) {
    char c = k.key[i];
    SERDP_CHECK_THROW((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == ' ',
                      FormatError, "GPMF: invalid FourCC at offset ", pos);
  }
  k.type = static_cast<char>(buf[pos + 4]);
  k.struct_size = buf[pos + 5];
  k.repeat = (uint32_t{buf[pos + 6]} << 8) | buf[pos + 7];
  k.data_offset = pos + 8;
  k.data_size = static_cast<size_t>(k.struct_size) * k.repeat;
  k.next = k.data_offset + ((k.data_size + 3) & ~size_t{3});
  SERDP_CHECK_THROW(k.next <= end, FormatError, "GPMF: key ", k.key, " at offset ", pos, " needs ", k.data_size,
                    " bytes, only ", end - k.data_offset, " left");
  return k;
}

}  // namespace

std::vector<uint8_t> GpmfSonarEncoder::Encode(std::span<const uint8_t> ping, uint64_t timestamp_us) {
  SERDP_CHECK_ARG(!ping.empty(), "GPMF: empty ping");
  SERDP_CHECK_ARG(ping.size() <= kGpmfMaxPingBytes, "GPMF: ping of ", ping.size(), " bytes exceeds the ",
                  kGpmfMaxPingBytes, "-byte limit");
  const size_t words = (ping.size() + 3) / 4;
  const uint32_t k = static_cast<uint32_t>(std::max<size_t>(1, (words + kMaxRepeat - 1) / kMaxRepeat));
  const uint32_t ocus_struct = 4 * k;
  const uint32_t ocus_repeat = static_cast<uint32_t>((ping.size() + ocus_struct - 1) / ocus_struct);
  const size_t padded = static_cast<size_t>(ocus_struct) * ocus_repeat;
  total_samples_ += ocus_repeat;

  std::vector<uint8_t> strm;
  strm.reserve(padded + 128);
  PutKey(strm, "STMP", 'J', 8, 1);
  PutU64(strm, timestamp_us);
  PutKey(strm, "TSMP", 'L', 4, 1);
  PutU32(strm, total_samples_);
  const std::string stnm = kGpmfSonarStreamName;
  PutKey(strm, "STNM", 'c', static_cast<uint32_t>(stnm.size()), 1);
  strm.insert(strm.end(), stnm.begin(), stnm.end());
  Pad4(strm);
  PutKey(strm, "STPS", 'J', 8, 1);
  PutU64(strm, timestamp_us);
  if (padded != ping.size()) {  // only where the original layout cannot say the exact length
    PutKey(strm, "OCSZ", 'L', 4, 1);
    PutU32(strm, static_cast<uint32_t>(ping.size()));
  }
  PutKey(strm, "OCUS", 'L', ocus_struct, ocus_repeat);
  strm.insert(strm.end(), ping.begin(), ping.end());  // verbatim: little-endian Oculus bytes
  strm.resize(strm.size() + (padded - ping.size()), 0);

  std::vector<uint8_t> devc;
  devc.reserve(strm.size() + 64);
  PutKey(devc, "DVID", 'L', 4, 1);
  PutU32(devc, kGpmfSonarDeviceId);
  const std::string dvnm = kGpmfSonarDeviceName;
  PutKey(devc, "DVNM", 'c', 1, static_cast<uint32_t>(dvnm.size()));
  devc.insert(devc.end(), dvnm.begin(), dvnm.end());
  Pad4(devc);
  WriteNest(devc, "STRM", strm);
  strm = {};

  std::vector<uint8_t> out;
  out.reserve(devc.size() + 16);
  WriteNest(out, "DEVC", devc);
  return out;
}

GpmfPingPayload DecodeGpmfPing(std::span<const uint8_t> buf) {
  GpmfPingPayload out;
  auto devc = ReadKlv(buf, 0, buf.size());
  SERDP_CHECK_THROW(devc && std::string(devc->key) == "DEVC" && devc->type == 0, FormatError, "GPMF: payload of ",
                    buf.size(), " bytes does not start with a DEVC nest");
  // Walk nests depth-first; OCUS may sit in any STRM.
  std::optional<uint32_t> exact;
  const uint8_t* ocus = nullptr;
  size_t ocus_size = 0;
  uint32_t ocus_struct = 4;
  struct Range {
    size_t pos, end;
  };
  std::vector<Range> stack{{devc->data_offset, devc->data_offset + devc->data_size}};
  while (!stack.empty()) {
    Range& r = stack.back();
    if (r.pos + 4 > r.end) {
      stack.pop_back();
      continue;
    }
    auto k = ReadKlv(buf, r.pos, r.end);
    if (!k) {
      r.pos += 4;
      continue;
    }
    r.pos = k->next;
    const std::string key = k->key;
    if (k->type == 0) {
      SERDP_CHECK_THROW(stack.size() < 8, FormatError, "GPMF: nests too deep at offset ", k->data_offset);
      stack.push_back({k->data_offset, k->data_offset + k->data_size});
    } else if (key == "STMP" && k->type == 'J' && k->data_size == 8) {
      out.timestamp_us = GetU64(&buf[k->data_offset]);
    } else if (key == "TSMP" && k->data_size == 4) {
      out.total_samples = GetU32(&buf[k->data_offset]);
    } else if (key == "OCSZ" && k->data_size == 4) {
      exact = GetU32(&buf[k->data_offset]);
    } else if (key == "OCUS" && !ocus) {
      ocus = &buf[k->data_offset];
      ocus_size = k->data_size;
      ocus_struct = std::max<uint32_t>(4, k->struct_size);
    }
  }
  SERDP_CHECK_THROW(ocus != nullptr, FormatError, "GPMF: payload of ", buf.size(), " bytes holds no OCUS key");
  size_t n = ocus_size;
  if (exact) {
    SERDP_CHECK_THROW(*exact <= ocus_size, FormatError, "GPMF: OCSZ ", *exact, " larger than OCUS data ", ocus_size);
    n = *exact;
    out.exact_size = true;
  } else if (ocus_size >= 16 && ocus[0] == 0x53 && ocus[1] == 0x4F) {
    // Original files padded the message to 4 bytes; the Oculus header knows the true size.
    const size_t msg =
        16 + (uint32_t{ocus[10]} | (uint32_t{ocus[11]} << 8) | (uint32_t{ocus[12]} << 16) | (uint32_t{ocus[13]} << 24));
    if (msg <= ocus_size && ocus_size - msg < ocus_struct) n = msg;
  }
  out.ping.assign(ocus, ocus + n);
  return out;
}

}  // namespace serdp::videoencoder
