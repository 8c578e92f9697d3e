#include "oculus/messages.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "oculus/byte_io.h"

namespace serdp::oculus {

using detail::GetLe;
using detail::PutLe;

double PingRateMaxHz(PingRate rate) {
  switch (rate) {
    case PingRate::kNormal:
      return 10;
    case PingRate::kHigh:
      return 15;
    case PingRate::kHighest:
      return 40;
    case PingRate::kLow:
      return 5;
    case PingRate::kLowest:
      return 2;
    case PingRate::kStandby:
      return 0;
  }
  return 0;
}

PingRate ParsePingRate(const std::string& name) {
  for (int i = 0; i <= 5; ++i) {
    const auto r = static_cast<PingRate>(i);
    if (name == PingRateName(r)) return r;
  }
  throw InvalidArgument("unknown ping rate '" + name + "' (expected normal|high|highest|low|lowest|standby)");
}

const char* PingRateName(PingRate rate) {
  switch (rate) {
    case PingRate::kNormal:
      return "normal";
    case PingRate::kHigh:
      return "high";
    case PingRate::kHighest:
      return "highest";
    case PingRate::kLow:
      return "low";
    case PingRate::kLowest:
      return "lowest";
    case PingRate::kStandby:
      return "standby";
  }
  return "unknown";
}

int BytesPerSample(DataSize size) {
  switch (size) {
    case DataSize::k8Bit:
      return 1;
    case DataSize::k16Bit:
      return 2;
    case DataSize::k24Bit:
      return 3;
    case DataSize::k32Bit:
      return 4;
  }
  return 0;
}

// ---- header ------------------------------------------------------------------------------
void EncodeHeader(const MessageHeader& h, std::span<uint8_t> out) {
  SERDP_CHECK_ARG(out.size() >= kHeaderSize, "EncodeHeader: buffer of ", out.size(), " bytes, need 16");
  uint8_t* p = out.data();
  PutLe(p + 0, h.oculus_id);
  PutLe(p + 2, h.src_device_id);
  PutLe(p + 4, h.dst_device_id);
  PutLe(p + 6, h.msg_id);
  PutLe(p + 8, h.msg_version);
  PutLe(p + 10, h.payload_size);
  PutLe(p + 14, h.spare2);
}

MessageHeader DecodeHeader(std::span<const uint8_t> in) {
  SERDP_CHECK_THROW(in.size() >= kHeaderSize, FormatError, "Oculus header: ", in.size(), " bytes, need 16");
  const uint8_t* p = in.data();
  MessageHeader h;
  h.oculus_id = GetLe<uint16_t>(p + 0);
  h.src_device_id = GetLe<uint16_t>(p + 2);
  h.dst_device_id = GetLe<uint16_t>(p + 4);
  h.msg_id = GetLe<uint16_t>(p + 6);
  h.msg_version = GetLe<uint16_t>(p + 8);
  h.payload_size = GetLe<uint32_t>(p + 10);
  h.spare2 = GetLe<uint16_t>(p + 14);
  return h;
}

// ---- fire message ------------------------------------------------------------------------
size_t FireMessageSize(int version) {
  SERDP_CHECK_ARG(version == 1 || version == 2, "fire message version must be 1 or 2, got ", version);
  return version == 2 ? kFireV2Size : kFireV1Size;
}

void EncodeFireMessageInto(const FireMessage& m, int version, std::span<uint8_t> out) {
  const size_t n = FireMessageSize(version);
  SERDP_CHECK_ARG(out.size() >= n, "EncodeFireMessage: buffer of ", out.size(), " bytes, need ", n);
  uint8_t* p = out.data();
  EncodeHeader(m.header, out);
  p[16] = m.master_mode;
  p[17] = m.ping_rate;
  p[18] = m.network_speed;
  p[19] = m.gamma;
  p[20] = m.flags;
  PutLe(p + 21, m.range);
  PutLe(p + 29, m.gain_percent);
  PutLe(p + 37, m.speed_of_sound);
  PutLe(p + 45, m.salinity);
  if (version == 2) {
    PutLe(p + 53, m.ext_flags);
    for (size_t i = 0; i < m.reserved.size(); ++i) PutLe(p + 57 + 4 * i, m.reserved[i]);
  }
}

std::vector<uint8_t> EncodeFireMessage(const FireMessage& m, int version, bool fix_header) {
  std::vector<uint8_t> out(FireMessageSize(version));
  FireMessage copy = m;
  copy.header.msg_id = static_cast<uint16_t>(MessageId::kSimpleFire);
  if (fix_header) {
    copy.header.oculus_id = kOculusId;
    copy.header.msg_version = static_cast<uint16_t>(version);
    copy.header.payload_size = static_cast<uint32_t>(out.size() - kHeaderSize);
  }
  EncodeFireMessageInto(copy, version, out);
  return out;
}

FireMessage DecodeFireMessage(std::span<const uint8_t> in, int version) {
  const size_t n = FireMessageSize(version);
  SERDP_CHECK_THROW(in.size() >= n, FormatError, "fire message v", version, ": ", in.size(), " bytes, need ", n);
  const uint8_t* p = in.data();
  FireMessage m;
  m.header = DecodeHeader(in);
  m.master_mode = p[16];
  m.ping_rate = p[17];
  m.network_speed = p[18];
  m.gamma = p[19];
  m.flags = p[20];
  m.range = GetLe<double>(p + 21);
  m.gain_percent = GetLe<double>(p + 29);
  m.speed_of_sound = GetLe<double>(p + 37);
  m.salinity = GetLe<double>(p + 45);
  if (version == 2) {
    m.ext_flags = GetLe<uint32_t>(p + 53);
    for (size_t i = 0; i < m.reserved.size(); ++i) m.reserved[i] = GetLe<uint32_t>(p + 57 + 4 * i);
  }
  return m;
}

// ---- FireConfig --------------------------------------------------------------------------
void FireConfig::Validate() const {
  SERDP_CHECK_ARG(std::isfinite(range_m) && range_m > 0 && range_m <= 120,
                  "FireConfig.range_m must be in (0, 120], got ", range_m);
  SERDP_CHECK_ARG(std::isfinite(gain_percent) && gain_percent > 0 && gain_percent <= 100,
                  "FireConfig.gain_percent must be in (0, 100], got ", gain_percent);
  SERDP_CHECK_ARG(static_cast<int>(ping_rate) <= 5, "FireConfig.ping_rate must be 0..5, got ",
                  static_cast<int>(ping_rate));
  SERDP_CHECK_ARG(freq == FreqMode::kLowFrequency || freq == FreqMode::kHighFrequency,
                  "FireConfig.freq must be low (1.2 MHz) or high (2.1 MHz), got ", static_cast<int>(freq));
  SERDP_CHECK_ARG(data_bits == 8 || data_bits == 16 || data_bits == 32,
                  "FireConfig.data_bits must be 8, 16 or 32, got ", data_bits);
  SERDP_CHECK_ARG(n_beams == 256 || n_beams == 512, "FireConfig.n_beams must be 256 or 512, got ", n_beams);
  SERDP_CHECK_ARG(version == 1 || version == 2, "FireConfig.version must be 1 or 2, got ", version);
  SERDP_CHECK_ARG(!(data_bits == 32 && version == 1), "FireConfig: 32-bit data needs the v2 fire message");
  SERDP_CHECK_ARG(
      std::isfinite(speed_of_sound) && (speed_of_sound == 0 || (speed_of_sound >= 1300 && speed_of_sound <= 1700)),
      "FireConfig.speed_of_sound must be 0 (auto) or in [1300, 1700] m/s, got ", speed_of_sound);
  SERDP_CHECK_ARG(std::isfinite(salinity) && salinity >= 0 && salinity <= 50,
                  "FireConfig.salinity must be in [0, 50] ppt, got ", salinity);
}

FireMessage FireConfig::ToMessage() const {
  FireMessage m;
  m.header.msg_id = static_cast<uint16_t>(MessageId::kSimpleFire);
  m.header.msg_version = static_cast<uint16_t>(version);
  m.header.payload_size = static_cast<uint32_t>((version == 2 ? kFireV2Size : kFireV1Size) - kHeaderSize);
  m.master_mode = static_cast<uint8_t>(freq);
  m.ping_rate = static_cast<uint8_t>(ping_rate);
  m.network_speed = network_speed;
  m.gamma = gamma;
  uint8_t f = fire_flags::kRangeAsMeters | fire_flags::kSimpleReturn;
  if (data_bits >= 16) f |= fire_flags::kData16Bit;
  if (gain_per_row) f |= fire_flags::kGainPerRow;
  if (gain_assist) f |= fire_flags::kGainAssist;
  if (n_beams == 512) f |= fire_flags::k512Beams;
  m.flags = f;
  m.range = range_m;
  m.gain_percent = gain_percent;
  m.speed_of_sound = speed_of_sound;
  m.salinity = salinity;
  m.ext_flags = data_bits == 32 ? kExtFlag32Bit : 0;
  return m;
}

FireConfig FireConfig::FromMessage(const FireMessage& m) {
  FireConfig c;
  c.version = StructVersion(m.header);
  c.range_m = m.range;
  c.gain_percent = m.gain_percent;
  c.gamma = m.gamma;
  c.ping_rate = m.ping_rate <= 5 ? static_cast<PingRate>(m.ping_rate) : PingRate::kStandby;
  c.freq = static_cast<FreqMode>(m.master_mode);
  if (c.version == 2 && (m.ext_flags & kExtFlag32Bit)) {
    c.data_bits = 32;
  } else {
    c.data_bits = (m.flags & fire_flags::kData16Bit) ? 16 : 8;
  }
  c.n_beams = (m.flags & fire_flags::k512Beams) ? 512 : 256;
  c.gain_per_row = (m.flags & fire_flags::kGainPerRow) != 0;
  c.gain_assist = (m.flags & fire_flags::kGainAssist) != 0;
  c.speed_of_sound = m.speed_of_sound;
  c.salinity = m.salinity;
  c.network_speed = m.network_speed;
  return c;
}

bool FireConfig::SameImaging(const FireConfig& o) const {
  return range_m == o.range_m && gain_percent == o.gain_percent && gamma == o.gamma && freq == o.freq &&
         data_bits == o.data_bits && n_beams == o.n_beams && gain_per_row == o.gain_per_row &&
         gain_assist == o.gain_assist && version == o.version && speed_of_sound == o.speed_of_sound &&
         salinity == o.salinity;
}

std::string ToString(const FireConfig& c) {
  std::ostringstream os;
  os << "v" << c.version << " range " << c.range_m << " m, gain " << c.gain_percent << " %, gamma "
     << static_cast<int>(c.gamma) << ", rate " << PingRateName(c.ping_rate) << ", "
     << (c.freq == FreqMode::kLowFrequency    ? "1.2 MHz"
         : c.freq == FreqMode::kHighFrequency ? "2.1 MHz"
                                              : "flexi")
     << ", " << c.data_bits << "-bit, " << c.n_beams << " beams" << (c.gain_per_row ? ", gains" : "")
     << (c.gain_assist ? ", gain assist" : "") << ", sos " << c.speed_of_sound << ", salinity " << c.salinity;
  return os.str();
}

// ---- ping result fixed part --------------------------------------------------------------
void EncodePingResultInfo(const PingResultInfo& r, int version, std::span<uint8_t> out) {
  const size_t need = PingResultSize(version) - FireMessageSize(version);
  SERDP_CHECK_ARG(out.size() >= need, "EncodePingResultInfo: buffer of ", out.size(), " bytes, need ", need);
  uint8_t* p = out.data();
  if (version == 2) {  // offsets relative to 89
    PutLe(p + 0, r.ping_id);
    PutLe(p + 4, r.status);
    PutLe(p + 8, r.frequency);
    PutLe(p + 16, r.temperature);
    PutLe(p + 24, r.pressure);
    PutLe(p + 32, r.heading);
    PutLe(p + 40, r.pitch);
    PutLe(p + 48, r.roll);
    PutLe(p + 56, r.speed_of_sound_used);
    PutLe(p + 64, r.ping_start_time);
    p[72] = r.data_size;
    PutLe(p + 73, r.range_resolution);
    PutLe(p + 81, r.n_ranges);
    PutLe(p + 83, r.n_beams);
    for (size_t i = 0; i < 4; ++i) PutLe(p + 85 + 4 * i, r.spare[i]);
    PutLe(p + 101, r.image_offset);
    PutLe(p + 105, r.image_size);
    PutLe(p + 109, r.message_size);
  } else {  // offsets relative to 53
    PutLe(p + 0, r.ping_id);
    PutLe(p + 4, r.status);
    PutLe(p + 8, r.frequency);
    PutLe(p + 16, r.temperature);
    PutLe(p + 24, r.pressure);
    PutLe(p + 32, r.speed_of_sound_used);
    const double t = std::clamp(r.ping_start_time, 0.0, 4294967295.0);
    PutLe(p + 40, static_cast<uint32_t>(t));
    p[44] = r.data_size;
    PutLe(p + 45, r.range_resolution);
    PutLe(p + 53, r.n_ranges);
    PutLe(p + 55, r.n_beams);
    PutLe(p + 57, r.image_offset);
    PutLe(p + 61, r.image_size);
    PutLe(p + 65, r.message_size);
  }
}

PingResultInfo DecodePingResultInfo(std::span<const uint8_t> in, int version) {
  const size_t need = PingResultSize(version) - FireMessageSize(version);
  SERDP_CHECK_THROW(in.size() >= need, FormatError, "ping result v", version, " fixed part: ", in.size(),
                    " bytes, need ", need);
  const uint8_t* p = in.data();
  PingResultInfo r;
  if (version == 2) {
    r.ping_id = GetLe<uint32_t>(p + 0);
    r.status = GetLe<uint32_t>(p + 4);
    r.frequency = GetLe<double>(p + 8);
    r.temperature = GetLe<double>(p + 16);
    r.pressure = GetLe<double>(p + 24);
    r.heading = GetLe<double>(p + 32);
    r.pitch = GetLe<double>(p + 40);
    r.roll = GetLe<double>(p + 48);
    r.speed_of_sound_used = GetLe<double>(p + 56);
    r.ping_start_time = GetLe<double>(p + 64);
    r.data_size = p[72];
    r.range_resolution = GetLe<double>(p + 73);
    r.n_ranges = GetLe<uint16_t>(p + 81);
    r.n_beams = GetLe<uint16_t>(p + 83);
    for (size_t i = 0; i < 4; ++i) r.spare[i] = GetLe<uint32_t>(p + 85 + 4 * i);
    r.image_offset = GetLe<uint32_t>(p + 101);
    r.image_size = GetLe<uint32_t>(p + 105);
    r.message_size = GetLe<uint32_t>(p + 109);
  } else {
    r.ping_id = GetLe<uint32_t>(p + 0);
    r.status = GetLe<uint32_t>(p + 4);
    r.frequency = GetLe<double>(p + 8);
    r.temperature = GetLe<double>(p + 16);
    r.pressure = GetLe<double>(p + 24);
    r.speed_of_sound_used = GetLe<double>(p + 32);
    r.ping_start_time = GetLe<uint32_t>(p + 40);
    r.data_size = p[44];
    r.range_resolution = GetLe<double>(p + 45);
    r.n_ranges = GetLe<uint16_t>(p + 53);
    r.n_beams = GetLe<uint16_t>(p + 55);
    r.image_offset = GetLe<uint32_t>(p + 57);
    r.image_size = GetLe<uint32_t>(p + 61);
    r.message_size = GetLe<uint32_t>(p + 65);
  }
  return r;
}

// ---- status ------------------------------------------------------------------------------
std::vector<uint8_t> EncodeStatus(const StatusMessage& s) {
  std::vector<uint8_t> out(kStatusSize);
  uint8_t* p = out.data();
  EncodeHeader(s.header, out);
  PutLe(p + 16, s.device_id);
  PutLe(p + 20, s.device_type);
  PutLe(p + 22, s.part_number);
  PutLe(p + 24, s.status);
  const VersionInfo& v = s.version;
  PutLe(p + 28, v.firmware_version0);
  PutLe(p + 32, v.firmware_date0);
  PutLe(p + 36, v.firmware_version1);
  PutLe(p + 40, v.firmware_date1);
  PutLe(p + 44, v.firmware_version2);
  PutLe(p + 48, v.firmware_date2);
  PutLe(p + 52, s.ip_addr);
  PutLe(p + 56, s.ip_mask);
  PutLe(p + 60, s.connected_ip_addr);
  for (size_t i = 0; i < 6; ++i) p[64 + i] = s.mac[i];
  for (size_t i = 0; i < 8; ++i) PutLe(p + 70 + 8 * i, s.temperature[i]);
  PutLe(p + 134, s.pressure);
  return out;
}

StatusMessage DecodeStatus(std::span<const uint8_t> in) {
  SERDP_CHECK_THROW(in.size() == kStatusSize, FormatError, "status datagram: ", in.size(), " bytes, expected 142");
  StatusMessage s;
  s.header = DecodeHeader(in);
  SERDP_CHECK_THROW(s.header.oculus_id == kOculusId, FormatError, "status datagram: magic 0x", std::hex,
                    s.header.oculus_id, ", expected 0x4f53");
  const uint8_t* p = in.data();
  s.device_id = GetLe<uint32_t>(p + 16);
  s.device_type = GetLe<uint16_t>(p + 20);
  s.part_number = GetLe<uint16_t>(p + 22);
  s.status = GetLe<uint32_t>(p + 24);
  VersionInfo& v = s.version;
  v.firmware_version0 = GetLe<uint32_t>(p + 28);
  v.firmware_date0 = GetLe<uint32_t>(p + 32);
  v.firmware_version1 = GetLe<uint32_t>(p + 36);
  v.firmware_date1 = GetLe<uint32_t>(p + 40);
  v.firmware_version2 = GetLe<uint32_t>(p + 44);
  v.firmware_date2 = GetLe<uint32_t>(p + 48);
  s.ip_addr = GetLe<uint32_t>(p + 52);
  s.ip_mask = GetLe<uint32_t>(p + 56);
  s.connected_ip_addr = GetLe<uint32_t>(p + 60);
  for (size_t i = 0; i < 6; ++i) s.mac[i] = p[64 + i];
  for (size_t i = 0; i < 8; ++i) s.temperature[i] = GetLe<double>(p + 70 + 8 * i);
  s.pressure = GetLe<double>(p + 134);
  return s;
}

std::string ToString(const StatusMessage& s) {
  std::ostringstream os;
  os << "sonar id " << s.header.src_device_id << " part " << s.part_number << " ip " << IpToString(s.ip_addr)
     << " status 0x" << std::hex << s.status << std::dec << " (master " << static_cast<int>(s.master_status())
     << (s.high_temperature() ? ", HIGH TEMPERATURE" : "")
     << (s.over_temperature_shutdown() ? ", OVERTEMP SHUTDOWN" : "") << (s.transmit_error() ? ", TRANSMIT ERROR" : "")
     << ") temp " << s.temperature[0] << " C";
  return os.str();
}

std::string IpToString(uint32_t ip) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%u.%u.%u.%u", ip & 0xff, (ip >> 8) & 0xff, (ip >> 16) & 0xff, (ip >> 24) & 0xff);
  return buf;
}

uint32_t IpFromString(const std::string& dotted) {
  unsigned a[4];
  char tail = 0;
  const int n = std::sscanf(dotted.c_str(), "%u.%u.%u.%u%c", &a[0], &a[1], &a[2], &a[3], &tail);
  SERDP_CHECK_ARG(n == 4 && a[0] < 256 && a[1] < 256 && a[2] < 256 && a[3] < 256, "not a dotted IPv4 address: '",
                  dotted, "'");
  return a[0] | (a[1] << 8) | (a[2] << 16) | (a[3] << 24);
}

// ---- user config -------------------------------------------------------------------------
std::vector<uint8_t> EncodeUserConfig(const UserConfigMessage& m) {
  std::vector<uint8_t> out(kUserConfigMsgSize);
  MessageHeader h = m.header;
  h.msg_id = static_cast<uint16_t>(MessageId::kUserConfig);
  h.payload_size = kUserConfigMsgSize - kHeaderSize;
  EncodeHeader(h, out);
  PutLe(out.data() + 16, m.ip_addr);
  PutLe(out.data() + 20, m.ip_mask);
  PutLe(out.data() + 24, m.dhcp_enable);
  return out;
}

UserConfigMessage DecodeUserConfig(std::span<const uint8_t> in) {
  SERDP_CHECK_THROW(in.size() >= kUserConfigMsgSize, FormatError, "user config message: ", in.size(),
                    " bytes, need 28");
  UserConfigMessage m;
  m.header = DecodeHeader(in);
  m.ip_addr = GetLe<uint32_t>(in.data() + 16);
  m.ip_mask = GetLe<uint32_t>(in.data() + 20);
  m.dhcp_enable = GetLe<uint32_t>(in.data() + 24);
  return m;
}

std::vector<uint8_t> EncodeHeaderOnly(MessageId id, uint16_t src_device_id, uint16_t version) {
  std::vector<uint8_t> out(kHeaderSize);
  MessageHeader h;
  h.src_device_id = src_device_id;
  h.msg_id = static_cast<uint16_t>(id);
  h.msg_version = version;
  EncodeHeader(h, out);
  return out;
}

}  // namespace serdp::oculus
