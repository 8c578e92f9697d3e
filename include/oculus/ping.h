#pragma once
// Zero-copy view of a simple ping result (msgId 0x23, v1 or v2) over a shared buffer, the
// Ping sample type (raw bytes + receive time), and a builder that serializes pings.
//
// Payload layout:  [fixed struct 122/202 B][int16 bearings x nBeams][device data]
//                  [imageOffset .. +imageSize) image, range-major: row r = range bin r
//                  (nearest first), nBeams samples per row, beam 0 = most negative bearing.
// With the gain flag each row starts with a 4-byte LE gain (uint32; meaning undocumented).
// Range convention (serdp): range of bin i = i * rangeResolution (bin start, 0 at the
// transducer), so the last bin starts at (nRanges-1)*res and the image covers
// nRanges*res metres. See docs/oculus.md for the other drivers' conventions.
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/time.h"
#include "oculus/messages.h"

namespace serdp::oculus {

using Bytes = std::vector<uint8_t>;
using SharedBytes = std::shared_ptr<const Bytes>;

inline SharedBytes MakeShared(Bytes b) { return std::make_shared<const Bytes>(std::move(b)); }

// Checks a whole message buffer (header + payload) as a simple ping result. Returns an
// empty string when valid, otherwise what is wrong (sizes, offsets, counts) in one line.
// Never reads outside `msg`.
std::string ValidatePing(std::span<const uint8_t> msg);

class PingView {
 public:
  PingView() = default;
  // Throws FormatError with ValidatePing's message when the buffer is not a valid ping.
  explicit PingView(SharedBytes buffer);
  // nullopt (and *error set) instead of throwing.
  static std::optional<PingView> TryParse(SharedBytes buffer, std::string* error = nullptr);

  bool valid() const { return buffer_ != nullptr; }
  const SharedBytes& buffer() const { return buffer_; }
  std::span<const uint8_t> bytes() const { return *buffer_; }

  const MessageHeader& header() const { return fire_.header; }
  const FireMessage& fire() const { return fire_; }  // echoed fire message
  const PingResultInfo& info() const { return info_; }
  int version() const { return version_; }  // struct version, 1 or 2
  FireConfig fire_config() const { return FireConfig::FromMessage(fire_); }

  uint32_t ping_id() const { return info_.ping_id; }
  int n_beams() const { return info_.n_beams; }
  int n_ranges() const { return info_.n_ranges; }
  int bytes_per_sample() const { return bytes_per_sample_; }
  int data_size_bits() const { return 8 * bytes_per_sample_; }
  bool has_gains() const { return has_gains_; }
  double range_resolution() const { return info_.range_resolution; }
  double frequency() const { return info_.frequency; }
  double speed_of_sound() const { return info_.speed_of_sound_used; }

  // Bearing of beam b (0 <= b < n_beams; unchecked): raw 0.01 degree units, degrees, radians.
  int16_t bearing_raw(int b) const;
  double bearing_deg(int b) const { return bearing_raw(b) * 0.01; }
  double bearing_rad(int b) const;
  std::vector<int16_t> bearings_raw() const;

  // Range of bin i in metres: i * rangeResolution (see the header comment).
  double range_of_bin(int i) const { return i * info_.range_resolution; }
  // Total covered range: n_ranges * rangeResolution.
  double max_range() const { return info_.n_ranges * info_.range_resolution; }

  // Sample at (range bin r, beam b), LE unsigned, any data size. Unchecked indices.
  uint32_t sample(int r, int b) const;
  // Bounds-checked variant: InvalidArgument when out of range.
  uint32_t at(int r, int b) const;
  // The raw sample bytes of row r (without the gain prefix): n_beams * bytes_per_sample.
  std::span<const uint8_t> row(int r) const;
  // Gain prefix of row r as uint32 (0 when the ping has no gains).
  uint32_t gain(int r) const;
  // Largest possible sample value: 255, 65535, 2^24-1 or 2^32-1.
  uint32_t max_sample_value() const;
  // Sum of all samples (gains excluded).
  uint64_t image_sum() const;
  // Row stride in bytes (n_beams*S, + 4 with gains).
  size_t row_stride() const { return stride_; }

 private:
  SharedBytes buffer_;
  FireMessage fire_;
  PingResultInfo info_;
  int version_ = 0;
  int bytes_per_sample_ = 0;
  bool has_gains_ = false;
  size_t stride_ = 0;
  const uint8_t* bearings_ = nullptr;
  const uint8_t* image_ = nullptr;
};

// One received (or replayed) Oculus message: immutable raw bytes + receive time on the
// shared monotonic clock. Usually a simple ping result; View() parses it.
struct Ping {
  SharedBytes data;
  Timestamp t;

  // Throws FormatError if data is not a valid simple ping result.
  PingView View() const { return PingView(data); }
};

// Everything the builder needs besides the fire configuration.
struct PingContent {
  int n_ranges = 0;
  int n_beams = 0;
  std::vector<int16_t> bearings;   // n_beams, 0.01 degree, ascending
  std::vector<uint32_t> samples;   // n_ranges * n_beams, row-major (rows = ranges)
  std::vector<uint32_t> gains;     // n_ranges if the config has gain_per_row (else ignored;
                                   // empty = all rows get gain 1)
  double range_resolution = 0;     // metres per range line
  double frequency = 0;            // Hz
  double speed_of_sound_used = 0;  // m/s
  uint32_t ping_id = 0;
  uint32_t status = 0;
  double ping_start_time = 0;  // v2: seconds since power-up; v1: truncated to u32
  double temperature = 0, pressure = 0, heading = 0, pitch = 0, roll = 0;
  uint16_t src_device_id = 0;
  // Where the image starts; 0 = right after the bearing table rounded up to 8 bytes. The
  // bytes between the bearings and the image are filled with 0xff (like the real sonar).
  uint32_t image_offset = 0;
};

// Serializes a simple ping result (msgId 0x23) with the struct version, data size, beam
// flag and gain flag of `config`. Samples are written as given and must fit the data size
// (InvalidArgument otherwise, also for inconsistent counts). The echoed fire message is
// config.ToMessage() with the ping's src_device_id.
Bytes BuildPing(const FireConfig& config, const PingContent& content);

}  // namespace serdp::oculus
