#pragma once
// Oculus M-series wire format: message header, simple fire v1/v2, simple ping result v1/v2
// fixed parts, status datagram, user config, version info, enums and flag bits.
//
// Written from the byte tables in docs/oculus.md (not from Blueprint's GPL Oculus.h). All
// fields are little-endian; encoding and decoding go field by field at explicit offsets,
// never through struct packing, so the in-memory structs below are ordinary C++ structs.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace serdp::oculus {

// ---- constants -------------------------------------------------------------------------
inline constexpr uint16_t kOculusId = 0x4f53;          // bytes "SO" (0x53 0x4f) on the wire
inline constexpr uint16_t kDefaultDataPort = 52100;    // TCP: fire messages in, pings out
inline constexpr uint16_t kDefaultStatusPort = 52102;  // UDP: status broadcasts

inline constexpr size_t kHeaderSize = 16;
inline constexpr size_t kFireV1Size = 53;  // header included
inline constexpr size_t kFireV2Size = 89;
inline constexpr size_t kPingV1Size = 122;  // fixed part of a v1 simple ping result
inline constexpr size_t kPingV2Size = 202;
inline constexpr size_t kVersionInfoSize = 24;
inline constexpr size_t kStatusSize = 142;  // the whole UDP datagram
inline constexpr size_t kUserConfigMsgSize = 28;
// Largest message the parsers accept (a 512x4096 32-bit ping with gains is ~8.4 MB).
inline constexpr uint32_t kMaxMessageSize = 32u << 20;

enum class MessageId : uint16_t {
  kSimpleFire = 0x15,
  kPingResult = 0x22,  // "full" return, undocumented sub-structs
  kSimplePingResult = 0x23,
  kUserConfig = 0x55,
  kLogs = 0x80,   // text payload (liboculus only)
  kDummy = 0xff,  // header-only message the sonar sends while in standby
};

// Maximum ping rate requested in the fire message (the sonar may ping slower).
enum class PingRate : uint8_t { kNormal = 0, kHigh = 1, kHighest = 2, kLow = 3, kLowest = 4, kStandby = 5 };
// Upper bound in Hz from the protocol table: 10, 15, 40, 5, 2, 0 (standby).
double PingRateMaxHz(PingRate rate);
// "normal", "high", "highest", "low", "lowest", "standby"; throws InvalidArgument otherwise.
PingRate ParsePingRate(const std::string& name);
const char* PingRateName(PingRate rate);

enum class DataSize : uint8_t { k8Bit = 0, k16Bit = 1, k24Bit = 2, k32Bit = 3 };
// 1, 2, 3 or 4; 0 for an unknown code.
int BytesPerSample(DataSize size);

// masterMode. On the M1200d: 1 = 1.2 MHz (wide, navigation), 2 = 2.1 MHz (narrow).
enum class FreqMode : uint8_t { kFlexi = 0, kLowFrequency = 1, kHighFrequency = 2 };

// Bits of the fire message `flags` byte.
namespace fire_flags {
inline constexpr uint8_t kRangeAsMeters = 0x01;  // range in metres (else percent of max)
inline constexpr uint8_t kData16Bit = 0x02;      // 16-bit samples (also set for 32-bit)
inline constexpr uint8_t kGainPerRow = 0x04;     // 4-byte gain prefix on each image row
inline constexpr uint8_t kSimpleReturn = 0x08;   // reply 0x23 instead of the full 0x22
inline constexpr uint8_t kGainAssist = 0x10;
inline constexpr uint8_t k512Beams = 0x40;
}  // namespace fire_flags
// extFlags bit that enables 32-bit samples (v2 fire message only).
inline constexpr uint32_t kExtFlag32Bit = 0x00000200;

// Bits of the status word (status message and ping result).
namespace status_bits {
inline constexpr uint32_t kMasterStatusMask = 0x07;  // bits 0-2: OculusMasterStatusType
inline constexpr uint32_t kPauseReasonShift = 3;     // bits 3-5
inline constexpr uint32_t kPauseReasonMask = 0x38;
inline constexpr uint32_t kMainConnected = 1u << 7;
inline constexpr uint32_t kHighTemperature = 1u << 14;   // warning
inline constexpr uint32_t kOverTempShutdown = 1u << 15;  // pings stopped
inline constexpr uint32_t kTransmitError = 1u << 16;     // transmit circuit failure
}  // namespace status_bits
enum class MasterStatus : uint8_t { kSsblBoot = 0, kSsblRun = 1, kMainBoot = 2, kMainRun = 3 };
enum class PauseReason : uint8_t {
  kMagSwitch = 0,
  kBootFromMain = 1,
  kFlashError = 2,
  kJtagLoad = 3,
  kFirmwareError = 4,
  kCompatibilityError = 5,
  kBrownout = 6,
};
enum class DeviceType : uint16_t { kUndefined = 0, kImagingSonar = 1 };
inline constexpr uint16_t kPartNumberM1200d = 1042;

// ---- message header (16 bytes) ---------------------------------------------------------
struct MessageHeader {
  uint16_t oculus_id = kOculusId;  // @0
  uint16_t src_device_id = 0;      // @2
  uint16_t dst_device_id = 0;      // @4
  uint16_t msg_id = 0;             // @6  (MessageId)
  uint16_t msg_version = 0;        // @8  0/1 = v1 structs, 2 = v2 structs
  uint32_t payload_size = 0;       // @10 bytes after the header
  uint16_t spare2 = 0;             // @14 (partNumber in newer firmware)

  size_t PacketSize() const { return kHeaderSize + payload_size; }
  bool operator==(const MessageHeader&) const = default;
};
// Writes 16 bytes at out (out.size() >= 16, else InvalidArgument).
void EncodeHeader(const MessageHeader& h, std::span<uint8_t> out);
// Reads the first 16 bytes; FormatError if fewer. Does not check the magic.
MessageHeader DecodeHeader(std::span<const uint8_t> in);

// ---- simple fire message (v1 53 bytes, v2 89 bytes) -------------------------------------
struct FireMessage {
  MessageHeader header;
  uint8_t master_mode = 2;       // @16 FreqMode
  uint8_t ping_rate = 0;         // @17 PingRate (echo in pings is garbage: firmware quirk)
  uint8_t network_speed = 0xff;  // @18 Mbit/s cap, 0 or 0xff = link speed
  uint8_t gamma = 127;           // @19 0/0xff = 1.0, 127 = 0.5
  uint8_t flags = 0;             // @20 fire_flags
  double range = 0;              // @21 metres or percent (flags bit 0)
  double gain_percent = 0;       // @29
  double speed_of_sound = 0;     // @37 m/s; 0 = sonar computes from salinity
  double salinity = 0;           // @45 ppt
  // v2 only:
  uint32_t ext_flags = 0;              // @53
  std::array<uint32_t, 8> reserved{};  // @57

  bool operator==(const FireMessage&) const = default;
};
// Fixed size for the version: 1 -> 53, 2 -> 89.
size_t FireMessageSize(int version);
// Serializes as version 1 or 2. The header is written as given except msg_id (forced to
// kSimpleFire); if fix_header, msg_version and payload_size are set to the conventional
// values (1/37 or 2/73).
std::vector<uint8_t> EncodeFireMessage(const FireMessage& m, int version, bool fix_header = true);
// Writes into out (size >= FireMessageSize(version)); used by the ping builder.
void EncodeFireMessageInto(const FireMessage& m, int version, std::span<uint8_t> out);
// Decodes a v1 (>= 53 bytes) or v2 (>= 89 bytes) fire message; FormatError when short.
FireMessage DecodeFireMessage(std::span<const uint8_t> in, int version);
// Message version of a fire/ping header: msgVersion 2 -> 2, anything else -> 1.
inline int StructVersion(const MessageHeader& h) { return h.msg_version == 2 ? 2 : 1; }

// User-level fire configuration: what the client asks for and the simulator honours.
// Maps to/from FireMessage with the correct flag bits (range always sent in metres).
struct FireConfig {
  double range_m = 4.0;        // (0, 120] metres
  double gain_percent = 50.0;  // (0, 100]
  uint8_t gamma = 127;         // 127 = gamma 0.5, 0/255 = 1.0
  PingRate ping_rate = PingRate::kNormal;
  FreqMode freq = FreqMode::kHighFrequency;  // 2.1 MHz on the M1200d
  int data_bits = 8;                         // 8, 16 or 32 (32 needs version 2)
  int n_beams = 256;                         // 256 or 512
  bool gain_per_row = false;                 // 4-byte gain prefix per image row
  bool gain_assist = false;
  int version = 2;               // fire and ping struct version: 1 or 2
  double speed_of_sound = 0.0;   // m/s, 0 = sonar computes from salinity
  double salinity = 0.0;         // ppt, 0 = fresh, 35 = sea water
  uint8_t network_speed = 0xff;  // Mbit/s cap, 0xff = link speed

  // Throws InvalidArgument naming the offending field.
  void Validate() const;
  // Flags: metres | simple return | 16-bit (16/32) | gains | gain assist | 512 beams;
  // ext_flags 0x200 for 32-bit. Header: msgId 0x15, version/payload set for `version`.
  FireMessage ToMessage() const;
  std::vector<uint8_t> Encode() const { return EncodeFireMessage(ToMessage(), version); }
  // Inverse of ToMessage (range is taken as metres whatever the flag says; the version
  // comes from the header). ping_rate is copied as is, clamped to standby if > 5.
  static FireConfig FromMessage(const FireMessage& m);
  // Ping rate and network speed are not echoed reliably, so pings are compared on the rest.
  bool SameImaging(const FireConfig& o) const;
  bool operator==(const FireConfig&) const = default;
};
std::string ToString(const FireConfig& c);

// ---- ping result fixed part (after the echoed fire message) ------------------------------
// Fields of OculusSimplePingResult (v1) and OculusSimplePingResult2 (v2). Fields a version
// does not have stay 0. v1 pingStartTime is a u32 of unknown units, stored here as double.
struct PingResultInfo {
  uint32_t ping_id = 0;
  uint32_t status = 0;
  double frequency = 0;                     // Hz
  double temperature = 0;                   // deg C (garbage on real v1 pings)
  double pressure = 0;                      // bar
  double heading = 0, pitch = 0, roll = 0;  // v2 only, degrees
  double speed_of_sound_used = 0;
  double ping_start_time = 0;   // v1: raw u32; v2: seconds since power-up
  uint8_t data_size = 0;        // DataSize code
  double range_resolution = 0;  // metres per range line
  uint16_t n_ranges = 0;
  uint16_t n_beams = 0;
  std::array<uint32_t, 4> spare{};  // v2 only
  uint32_t image_offset = 0;        // from the start of the message, header included
  uint32_t image_size = 0;
  uint32_t message_size = 0;  // 16 + payloadSize

  bool operator==(const PingResultInfo&) const = default;
};
// Fixed struct size of a ping result: 122 (v1) or 202 (v2).
inline size_t PingResultSize(int version) { return version == 2 ? kPingV2Size : kPingV1Size; }
// Encodes the part after the fire message into out (size >= PingResultSize - FireSize).
void EncodePingResultInfo(const PingResultInfo& p, int version, std::span<uint8_t> out);
PingResultInfo DecodePingResultInfo(std::span<const uint8_t> in, int version);

// ---- version info (24 bytes) and status datagram (142 bytes) ----------------------------
struct VersionInfo {
  uint32_t firmware_version0 = 0, firmware_date0 = 0;  // arm0: major 8 | minor 8 | build 16
  uint32_t firmware_version1 = 0, firmware_date1 = 0;  // arm1
  uint32_t firmware_version2 = 0, firmware_date2 = 0;  // bitfile
  bool operator==(const VersionInfo&) const = default;
};

struct StatusMessage {
  MessageHeader header;                 // msg_id is not meaningful; src_device_id = sonar id
  uint32_t device_id = 0;               // @16
  uint16_t device_type = 1;             // @20 DeviceType
  uint16_t part_number = 0;             // @22 e.g. 1042 = M1200d
  uint32_t status = 0;                  // @24 status_bits
  VersionInfo version;                  // @28
  uint32_t ip_addr = 0;                 // @52 first octet in the low byte
  uint32_t ip_mask = 0;                 // @56
  uint32_t connected_ip_addr = 0;       // @60
  std::array<uint8_t, 6> mac{};         // @64
  std::array<double, 8> temperature{};  // @70
  double pressure = 0;                  // @134

  MasterStatus master_status() const { return static_cast<MasterStatus>(status & status_bits::kMasterStatusMask); }
  PauseReason pause_reason() const {
    return static_cast<PauseReason>((status & status_bits::kPauseReasonMask) >> status_bits::kPauseReasonShift);
  }
  bool high_temperature() const { return (status & status_bits::kHighTemperature) != 0; }
  bool over_temperature_shutdown() const { return (status & status_bits::kOverTempShutdown) != 0; }
  bool transmit_error() const { return (status & status_bits::kTransmitError) != 0; }
  // Healthy = main firmware running, no over-temperature shutdown, no transmit error.
  bool healthy() const {
    return master_status() == MasterStatus::kMainRun && !over_temperature_shutdown() && !transmit_error();
  }
  bool operator==(const StatusMessage&) const = default;
};
std::vector<uint8_t> EncodeStatus(const StatusMessage& s);  // exactly 142 bytes
// FormatError unless in.size() == 142 and the magic is 0x4f53.
StatusMessage DecodeStatus(std::span<const uint8_t> in);
std::string ToString(const StatusMessage& s);  // one line: part, ip, status, temperature

// "a.b.c.d" from the Oculus encoding (first octet in the low byte) and back.
std::string IpToString(uint32_t ip);
uint32_t IpFromString(const std::string& dotted);  // InvalidArgument if not dotted quad

// ---- user config (28-byte message) -------------------------------------------------------
struct UserConfigMessage {
  MessageHeader header;  // msg_id 0x55, payload 12
  uint32_t ip_addr = 0;  // 0 = request the current config
  uint32_t ip_mask = 0;
  uint32_t dhcp_enable = 0;
  bool operator==(const UserConfigMessage&) const = default;
};
std::vector<uint8_t> EncodeUserConfig(const UserConfigMessage& m);  // fixes msg_id/payload
UserConfigMessage DecodeUserConfig(std::span<const uint8_t> in);    // FormatError if < 28

// A header-only message (e.g. the standby dummy 0xff).
std::vector<uint8_t> EncodeHeaderOnly(MessageId id, uint16_t src_device_id, uint16_t version = 0);

}  // namespace serdp::oculus
