#include "bmsdi/protocol.h"

#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>

#include "bmsdi/error.h"
#include "bmsdi/parameters.h"

namespace serdp::bmsdi {
namespace {

std::size_t Align4(std::size_t n) { return (n + 3) & ~std::size_t{3}; }

std::string Str(std::size_t v) { return std::to_string(v); }

// Inclusive limits of one element of a wire type.
void TypeLimits(DataType type, std::int64_t* lo, std::int64_t* hi) {
  switch (type) {
    case DataType::kVoidOrBool:
      *lo = 0, *hi = 1;
      return;
    case DataType::kInt8:
      *lo = -128, *hi = 127;
      return;
    case DataType::kInt16:
    case DataType::kFixed16:
      *lo = std::numeric_limits<std::int16_t>::min(), *hi = std::numeric_limits<std::int16_t>::max();
      return;
    case DataType::kInt32:
      *lo = std::numeric_limits<std::int32_t>::min(), *hi = std::numeric_limits<std::int32_t>::max();
      return;
    default:
      *lo = std::numeric_limits<std::int64_t>::min(), *hi = std::numeric_limits<std::int64_t>::max();
      return;
  }
}

}  // namespace

std::size_t ElementSize(DataType type) {
  switch (type) {
    case DataType::kVoidOrBool:
    case DataType::kInt8:
    case DataType::kString:
      return 1;
    case DataType::kInt16:
    case DataType::kFixed16:
      return 2;
    case DataType::kInt32:
      return 4;
    case DataType::kInt64:
      return 8;
  }
  return 0;
}

bool IsKnownType(std::uint8_t code) { return code <= 5 || code == 128; }

const char* TypeName(DataType type) {
  switch (type) {
    case DataType::kVoidOrBool:
      return "void/bool";
    case DataType::kInt8:
      return "int8";
    case DataType::kInt16:
      return "int16";
    case DataType::kInt32:
      return "int32";
    case DataType::kInt64:
      return "int64";
    case DataType::kString:
      return "string";
    case DataType::kFixed16:
      return "fixed16";
  }
  return "device-specific";
}

const char* OperationName(std::uint8_t op) {
  if (op == 0) return "assign";
  if (op == 1) return "offset";
  if (op < 128) return "reserved";
  return "device-specific";
}

std::int16_t ToFixed16(double v) {
  if (!std::isfinite(v) || v < kFixed16Min || v > kFixed16Max) {
    std::ostringstream os;
    os << "fixed16 value " << v << " outside [" << kFixed16Min << ", " << kFixed16Max << "]";
    throw InvalidArgument(os.str());
  }
  return static_cast<std::int16_t>(std::lround(v * 2048.0));
}

std::vector<double> Message::Reals() const {
  if (type != DataType::kFixed16) throw InvalidArgument(std::string("Reals() on a ") + TypeName(type) + " message");
  std::vector<double> out;
  out.reserve(ints.size());
  for (auto raw : ints) out.push_back(FromFixed16(static_cast<std::int16_t>(raw)));
  return out;
}

std::size_t Message::ValueBytes() const {
  if (type == DataType::kString) return text.size();
  return ints.size() * ElementSize(type);
}

std::size_t Message::EncodedSize() const { return Align4(kHeaderBytes + kConfigHeaderBytes + ValueBytes()); }

void ValidateMessage(const Message& m) {
  if (!IsKnownType(static_cast<std::uint8_t>(m.type)))
    throw InvalidArgument("data type " + Str(static_cast<unsigned>(m.type)) + " has no known element size");
  if (m.type == DataType::kString) {
    if (!m.ints.empty()) throw InvalidArgument("string message carries integer elements");
  } else {
    if (!m.text.empty()) throw InvalidArgument("non-string message carries text");
    if (m.type == DataType::kVoidOrBool && m.ints.size() > 1)
      throw InvalidArgument("void/bool message with " + Str(m.ints.size()) + " elements (at most 1)");
    std::int64_t lo = 0, hi = 0;
    TypeLimits(m.type, &lo, &hi);
    for (std::size_t i = 0; i < m.ints.size(); ++i) {
      if (m.ints[i] < lo || m.ints[i] > hi)
        throw InvalidArgument("element " + Str(i) + " = " + std::to_string(m.ints[i]) + " does not fit " +
                              TypeName(m.type));
    }
  }
  if (kConfigHeaderBytes + m.ValueBytes() > kMaxCommandBytes)
    throw CapacityError("message " + Str(m.category) + "." + Str(m.parameter) + " needs " +
                        Str(kHeaderBytes + kConfigHeaderBytes + m.ValueBytes()) + " bytes, more than the " +
                        Str(kMaxMessageBytes) + "-byte maximum");
}

void AppendMessage(const Message& m, std::vector<std::uint8_t>& out) {
  ValidateMessage(m);
  const std::size_t cmd_len = kConfigHeaderBytes + m.ValueBytes();
  const std::size_t total = Align4(kHeaderBytes + cmd_len);
  out.reserve(out.size() + total);
  const std::size_t start = out.size();
  out.push_back(m.destination);
  out.push_back(static_cast<std::uint8_t>(cmd_len));
  out.push_back(kCommandChangeConfiguration);
  out.push_back(0);
  out.push_back(m.category);
  out.push_back(m.parameter);
  out.push_back(static_cast<std::uint8_t>(m.type));
  out.push_back(m.operation);
  if (m.type == DataType::kString) {
    out.insert(out.end(), m.text.begin(), m.text.end());
  } else {
    const std::size_t size = ElementSize(m.type);
    for (auto v : m.ints) {
      auto u = static_cast<std::uint64_t>(v);
      for (std::size_t b = 0; b < size; ++b) out.push_back(static_cast<std::uint8_t>(u >> (8 * b)));
    }
  }
  out.resize(start + total, 0);
}

std::vector<std::uint8_t> EncodeMessage(const Message& m) {
  std::vector<std::uint8_t> out;
  AppendMessage(m, out);
  return out;
}

PacketGroup::PacketGroup(std::size_t capacity) : capacity_(capacity) {
  if (capacity == 0 || capacity > kMaxGroupBytes)
    throw InvalidArgument("packet group capacity " + Str(capacity) + " outside 1.." + Str(kMaxGroupBytes));
}

bool PacketGroup::Fits(const Message& m) const { return bytes_.size() + m.EncodedSize() <= capacity_; }

bool PacketGroup::TryAdd(const Message& m) {
  ValidateMessage(m);
  if (!Fits(m)) return false;
  AppendMessage(m, bytes_);
  ++count_;
  return true;
}

void PacketGroup::Add(const Message& m) {
  if (!TryAdd(m))
    throw CapacityError("message " + Str(m.category) + "." + Str(m.parameter) + " (" + Str(m.EncodedSize()) +
                        " bytes) does not fit: packet group holds " + Str(bytes_.size()) + " of " + Str(capacity_) +
                        " bytes");
}

void PacketGroup::Clear() {
  bytes_.clear();
  count_ = 0;
}

DecodeResult Decode(std::span<const std::uint8_t> bytes) {
  DecodeResult result;
  std::size_t pos = 0;
  while (pos < bytes.size()) {
    const std::size_t remaining = bytes.size() - pos;
    if (remaining < kHeaderBytes)
      throw FormatError("truncated message header at byte " + Str(pos) + ": " + Str(remaining) + " of 4 bytes", pos);
    const std::uint8_t dest = bytes[pos];
    const std::uint8_t len = bytes[pos + 1];
    const std::uint8_t cmd = bytes[pos + 2];
    if (len > kMaxCommandBytes)
      throw FormatError("message at byte " + Str(pos) + " declares command length " + Str(len) + " (max " +
                            Str(kMaxCommandBytes) + ")",
                        pos + 1);
    if (kHeaderBytes + len > remaining)
      throw FormatError("message at byte " + Str(pos) + " declares " + Str(len) + " command bytes but only " +
                            Str(remaining - kHeaderBytes) + " follow",
                        pos + 1);
    const std::size_t data = pos + kHeaderBytes;
    // The padding of the final message may be cut off; everything else must be complete.
    const std::size_t next = std::min(bytes.size(), pos + Align4(kHeaderBytes + len));
    if (cmd != kCommandChangeConfiguration) {
      result.skipped.push_back({pos, dest, cmd, len});
      pos = next;
      continue;
    }
    if (len < kConfigHeaderBytes)
      throw FormatError(
          "change-configuration message at byte " + Str(pos) + " has length " + Str(len) + " (needs at least 4)",
          pos + 1);
    Message m;
    m.destination = dest;
    m.category = bytes[data];
    m.parameter = bytes[data + 1];
    const std::uint8_t type_code = bytes[data + 2];
    m.operation = bytes[data + 3];
    const std::size_t value_bytes = len - kConfigHeaderBytes;
    const std::size_t values = data + kConfigHeaderBytes;
    if (!IsKnownType(type_code))
      throw FormatError("message at byte " + Str(pos) + " uses reserved/device-specific data type " + Str(type_code),
                        data + 2);
    m.type = static_cast<DataType>(type_code);
    if (m.type == DataType::kString) {
      m.text.assign(reinterpret_cast<const char*>(bytes.data() + values), value_bytes);
    } else {
      const std::size_t size = ElementSize(m.type);
      if (value_bytes % size != 0)
        throw FormatError("message at byte " + Str(pos) + ": " + Str(value_bytes) +
                              " value bytes are not a whole number of " + TypeName(m.type) + " elements",
                          values);
      if (m.type == DataType::kVoidOrBool && value_bytes > 1)
        throw FormatError("message at byte " + Str(pos) + ": void/bool with " + Str(value_bytes) + " value bytes",
                          values);
      for (std::size_t off = values; off < values + value_bytes; off += size) {
        std::uint64_t u = 0;
        for (std::size_t b = 0; b < size; ++b) u |= static_cast<std::uint64_t>(bytes[off + b]) << (8 * b);
        std::int64_t v = 0;
        switch (size) {
          case 1:
            v = m.type == DataType::kVoidOrBool ? (u != 0 ? 1 : 0) : static_cast<std::int8_t>(u);
            break;
          case 2:
            v = static_cast<std::int16_t>(u);
            break;
          case 4:
            v = static_cast<std::int32_t>(u);
            break;
          default:
            v = static_cast<std::int64_t>(u);
        }
        m.ints.push_back(v);
      }
    }
    const ParameterInfo* info = FindParameter(m.category, m.parameter);
    result.messages.push_back({pos, std::move(m), info});
    pos = next;
  }
  return result;
}

std::string ToHex(std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string out;
  out.reserve(bytes.size() * 3);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i) out.push_back(' ');
    out.push_back(kDigits[bytes[i] >> 4]);
    out.push_back(kDigits[bytes[i] & 0xF]);
  }
  return out;
}

std::vector<std::uint8_t> ParseHex(std::string_view text) {
  auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::vector<std::uint8_t> out;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',' || c == ':') {
      ++i;
      continue;
    }
    if (c == '0' && i + 1 < text.size() && (text[i + 1] == 'x' || text[i + 1] == 'X')) {
      i += 2;
      continue;
    }
    const int hi = nibble(c);
    if (hi < 0) throw FormatError("not a hex digit '" + std::string(1, c) + "' at character " + Str(i), i);
    if (i + 1 >= text.size() || nibble(text[i + 1]) < 0)
      throw FormatError("odd hex digit at character " + Str(i) + " (bytes are two hex digits)", i);
    out.push_back(static_cast<std::uint8_t>(hi << 4 | nibble(text[i + 1])));
    i += 2;
  }
  return out;
}

}  // namespace serdp::bmsdi
