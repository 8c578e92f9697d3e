#pragma once
// GPMF payloads for the sonar data track (`gpmd`): one payload = one ping, holding the raw
// Oculus message under the FourCC OCUS, laid out exactly as the original UW-APL recorder
// (gpmf-write) did for pings up to 262 140 bytes. Larger pings, which gpmf-write silently
// dropped, use a bigger OCUS struct size (4*k bytes, repeat <= 65535) plus an OCSZ key with
// the exact byte count; see docs/container.md.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace serdp::videoencoder {

// Device id / names written by the original recorder.
inline constexpr uint32_t kGpmfSonarDeviceId = 0xAA000001;
inline constexpr const char* kGpmfSonarDeviceName = "OculusSonar";
inline constexpr const char* kGpmfSonarStreamName = "Oculus MB1200d";
// Largest ping we store: 252-byte structs x 65535 repeats is 16.5 MB; the nests need a little
// of that, so the limit is a round 16 000 000 bytes (Oculus pings are < 2 MB).
inline constexpr size_t kGpmfMaxPingBytes = 16'000'000;

struct GpmfPingPayload {
  std::vector<uint8_t> ping;   // exact raw message bytes (padding removed when the size is known)
  uint64_t timestamp_us = 0;   // STMP: microseconds since the Unix epoch
  uint32_t total_samples = 0;  // TSMP: running OCUS sample count
  bool exact_size = false;     // true when OCSZ gave the length (else trimmed by the Oculus header)
};

// Builds GPMF payloads; keeps the running TSMP count across a recording.
class GpmfSonarEncoder {
 public:
  // Throws InvalidArgument when ping is empty or larger than kGpmfMaxPingBytes.
  std::vector<uint8_t> Encode(std::span<const uint8_t> ping, uint64_t timestamp_us);
  uint32_t total_samples() const { return total_samples_; }

 private:
  uint32_t total_samples_ = 0;
};

// Parses one payload (ours or the original recorder's). Throws FormatError with the offset
// when the KLV structure is broken or no OCUS key is present.
GpmfPingPayload DecodeGpmfPing(std::span<const uint8_t> payload);

}  // namespace serdp::videoencoder
