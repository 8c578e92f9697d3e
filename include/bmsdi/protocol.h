#pragma once
// Blackmagic SDI Camera Control Protocol: message layout, encoding and decoding.
//
// One message = 4-byte header {destination, command length, command id, reserved} followed by
// `command length` bytes of command data and zero padding to a 4-byte boundary. Command 0
// ("change configuration") data = {category, parameter, data type, operation} + values
// (little-endian). A message is at most 64 bytes; a packet group (one VANC packet) at most 255.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace serdp::bmsdi {

struct ParameterInfo;  // parameters.h

constexpr std::uint8_t kBroadcast = 255;                                   // destination "all cameras"
constexpr std::size_t kHeaderBytes = 4;                                    // destination, length, command id, reserved
constexpr std::size_t kConfigHeaderBytes = 4;                              // category, parameter, data type, operation
constexpr std::size_t kMaxMessageBytes = 64;                               // header + data + padding
constexpr std::size_t kMaxCommandBytes = kMaxMessageBytes - kHeaderBytes;  // 60
constexpr std::size_t kMaxValueBytes = kMaxCommandBytes - kConfigHeaderBytes;  // 56
constexpr std::size_t kMaxGroupBytes = 255;                                    // one VANC packet (DC is 8 bits)
constexpr std::uint8_t kCommandChangeConfiguration = 0;

// Wire data types. Void and bool share code 0: void carries no element, bool one byte.
enum class DataType : std::uint8_t {
  kVoidOrBool = 0,
  kInt8 = 1,
  kInt16 = 2,
  kInt32 = 3,
  kInt64 = 4,
  kString = 5,     // UTF-8, no terminator
  kFixed16 = 128,  // signed 5.11 fixed point: value * 2^11 in an int16
};

enum class Operation : std::uint8_t {
  kAssign = 0,  // set values (camera clamps); assigning a void triggers the action
  kOffset = 1,  // add signed offsets; a non-zero offset toggles a bool; invalid for void
};

// Bytes per element; 0 for types whose size is unknown (reserved / device specific).
std::size_t ElementSize(DataType type);
// True for the type codes the protocol defines (0-5, 128).
bool IsKnownType(std::uint8_t code);
const char* TypeName(DataType type);
const char* OperationName(std::uint8_t op);  // "assign", "offset", "reserved", "device-specific"

// fixed16 (signed 5.11). Range -16.0 ... 32767/2048 (~15.9995).
constexpr double kFixed16Min = -16.0;
constexpr double kFixed16Max = 32767.0 / 2048.0;
// Rounds to the nearest 1/2048. Throws InvalidArgument when v is not finite or out of range.
std::int16_t ToFixed16(double v);
constexpr double FromFixed16(std::int16_t raw) { return raw / 2048.0; }

// One "change configuration" message, values in their exact wire form.
struct Message {
  std::uint8_t destination = kBroadcast;
  std::uint8_t category = 0;
  std::uint8_t parameter = 0;
  DataType type = DataType::kVoidOrBool;
  std::uint8_t operation = static_cast<std::uint8_t>(Operation::kAssign);
  // Integer elements (int8..int64), bools (0/1) and fixed16 raw counts. Empty for void/string.
  std::vector<std::int64_t> ints;
  std::string text;  // kString only

  // fixed16 elements as reals (raw / 2048); throws InvalidArgument for other types.
  std::vector<double> Reals() const;
  // Bytes of value data (elements * size, or text length).
  std::size_t ValueBytes() const;
  // Total encoded size including header and padding.
  std::size_t EncodedSize() const;
  bool operator==(const Message&) const = default;
};

// Checks the message is encodable (element ranges fit the type, <= 64 bytes); throws
// InvalidArgument / CapacityError.
void ValidateMessage(const Message& m);
// Appends the encoded message (with padding) to out. Throws (out unchanged) when invalid.
void AppendMessage(const Message& m, std::vector<std::uint8_t>& out);
std::vector<std::uint8_t> EncodeMessage(const Message& m);

// A packet group under construction: at most kMaxGroupBytes. Add() refuses a message that would
// not fit with CapacityError and leaves the buffer unchanged.
class PacketGroup {
 public:
  explicit PacketGroup(std::size_t capacity = kMaxGroupBytes);
  void Add(const Message& m);
  // Like Add but returns false instead of throwing when the group is full (invalid messages
  // still throw).
  bool TryAdd(const Message& m);
  bool Fits(const Message& m) const;
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }
  std::size_t size() const { return bytes_.size(); }
  std::size_t capacity() const { return capacity_; }
  std::size_t message_count() const { return count_; }
  bool empty() const { return bytes_.empty(); }
  void Clear();

 private:
  std::size_t capacity_;
  std::size_t count_ = 0;
  std::vector<std::uint8_t> bytes_;
};

// A decoded message and where it started in the buffer.
struct DecodedMessage {
  std::size_t offset = 0;
  Message message;
  const ParameterInfo* parameter = nullptr;  // table entry (name, kind, range); nullptr if unknown
};

// A message with a command id other than 0, skipped by its length as the protocol requires.
struct SkippedCommand {
  std::size_t offset = 0;
  std::uint8_t destination = 0;
  std::uint8_t command_id = 0;
  std::uint8_t length = 0;
};

struct DecodeResult {
  std::vector<DecodedMessage> messages;
  std::vector<SkippedCommand> skipped;
};

// Decodes a packet group (or any concatenation of messages). Throws FormatError (with the byte
// offset) on a truncated header, a length beyond the buffer or above 60, a config command shorter
// than 4 bytes, a reserved data type, or values not a whole number of elements. The padding of
// the last message may be missing. Unknown categories/parameters decode normally.
DecodeResult Decode(std::span<const std::uint8_t> bytes);

// "04 04 00 00" (uppercase, space separated).
std::string ToHex(std::span<const std::uint8_t> bytes);
// Parses hex bytes: pairs of hex digits, optionally separated by spaces, commas, colons or
// "0x" prefixes. Throws FormatError (offset = character index) on anything else.
std::vector<std::uint8_t> ParseHex(std::string_view text);

}  // namespace serdp::bmsdi
