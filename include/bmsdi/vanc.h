#pragma once
// VANC embedding of a camera-control packet group, as the DeckLink output sends it: a SMPTE 291M
// ancillary packet (DID 0x51, SDID 0x53) in the luma samples of VANC line 16, packed as v210.
//
// Each 8-bit value becomes a 10-bit word: bits 0-7 data, bit 8 even parity of bits 0-7, bit 9 =
// NOT bit 8. Luma sequence: ADF 000 3FF 3FF, DID, SDID, DC, user words, checksum (sum of the low
// 9 bits of DID..last user word, mod 512, bit 9 = NOT bit 8). Chroma and unused luma stay 0.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace serdp::bmsdi {

constexpr std::uint8_t kVancDid = 0x51;
constexpr std::uint8_t kVancSdid = 0x53;
constexpr int kVancLine = 16;

struct VancOptions {
  int line_width = 1920;  // pixels; the v210 row is padded to 48-pixel groups (1920 -> 1280 words)
  std::uint8_t did = kVancDid;
  std::uint8_t sdid = kVancSdid;
  void Validate() const;  // throws InvalidArgument: width 6..8192, DID/SDID != 0
};

// 8-bit value -> 10-bit word with parity bits.
std::uint16_t ToAncWord(std::uint8_t value);
// The 10-bit luma sequence ADF, DID, SDID, DC, UDW..., CS. Throws CapacityError when payload is
// empty or longer than 255 bytes.
std::vector<std::uint16_t> BuildAncPacket(std::span<const std::uint8_t> payload, const VancOptions& options = {});
// v210 words per row for a width (row padded to 48-pixel groups).
std::size_t V210WordsPerRow(int width);
// One v210 row carrying the packet in its luma samples.
std::vector<std::uint32_t> EncodeVancLine(std::span<const std::uint8_t> payload, const VancOptions& options = {});

// Luma samples of a v210 row, in pixel order.
std::vector<std::uint16_t> ExtractLuma(std::span<const std::uint32_t> words);
// Finds the first packet with options.did/sdid in the row, verifies the parity of every word and
// the checksum, returns the user data (the packet group). Throws FormatError (offset = luma
// sample index) when no packet is found, a parity bit or the checksum is wrong, or the packet is
// truncated.
std::vector<std::uint8_t> DecodeVancLine(std::span<const std::uint32_t> words, const VancOptions& options = {});

}  // namespace serdp::bmsdi
