#include "bmsdi/vanc.h"

#include <bit>
#include <string>

#include "bmsdi/error.h"
#include "bmsdi/protocol.h"

namespace serdp::bmsdi {
namespace {

constexpr std::uint16_t kAdf[3] = {0x000, 0x3FF, 0x3FF};

// Bit 8 = even parity of bits 0-7 (makes the 9-bit count even), bit 9 = NOT bit 8.
bool ParityOk(std::uint16_t w) { return w <= 0x3FF && ToAncWord(static_cast<std::uint8_t>(w & 0xFF)) == w; }

std::uint16_t ChecksumWord(std::uint32_t sum) {
  const std::uint16_t low9 = sum & 0x1FF;
  return static_cast<std::uint16_t>(low9 | ((~low9 >> 8) & 1) << 9);
}

std::string Hex3(std::uint16_t w) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  return {kDigits[(w >> 8) & 0xF], kDigits[(w >> 4) & 0xF], kDigits[w & 0xF]};
}

}  // namespace

void VancOptions::Validate() const {
  if (line_width < 6 || line_width > 8192)
    throw InvalidArgument("VancOptions.line_width " + std::to_string(line_width) + " outside 6..8192");
  if (did == 0 || sdid == 0) throw InvalidArgument("VancOptions: DID and SDID must be non-zero");
}

std::uint16_t ToAncWord(std::uint8_t value) {
  const std::uint16_t parity = std::popcount(value) & 1;  // 1 when bits 0-7 have an odd count
  return static_cast<std::uint16_t>(value | parity << 8 | (parity ^ 1) << 9);
}

std::vector<std::uint16_t> BuildAncPacket(std::span<const std::uint8_t> payload, const VancOptions& options) {
  options.Validate();
  if (payload.empty() || payload.size() > kMaxGroupBytes)
    throw CapacityError("VANC payload of " + std::to_string(payload.size()) + " bytes (must be 1.." +
                        std::to_string(kMaxGroupBytes) + ")");
  std::vector<std::uint16_t> words(kAdf, kAdf + 3);
  words.push_back(ToAncWord(options.did));
  words.push_back(ToAncWord(options.sdid));
  words.push_back(ToAncWord(static_cast<std::uint8_t>(payload.size())));
  for (auto b : payload) words.push_back(ToAncWord(b));
  std::uint32_t sum = 0;
  for (std::size_t i = 3; i < words.size(); ++i) sum += words[i] & 0x1FF;
  words.push_back(ChecksumWord(sum));
  return words;
}

std::size_t V210WordsPerRow(int width) { return static_cast<std::size_t>((width + 47) / 48) * 32; }

std::vector<std::uint32_t> EncodeVancLine(std::span<const std::uint8_t> payload, const VancOptions& options) {
  const auto luma = BuildAncPacket(payload, options);
  if (luma.size() > static_cast<std::size_t>(options.line_width))
    throw CapacityError("VANC packet needs " + std::to_string(luma.size()) + " luma samples, line has " +
                        std::to_string(options.line_width));
  std::vector<std::uint32_t> words(V210WordsPerRow(options.line_width), 0);
  // 6 pixels per 4 words: Y0 word0 bits 10-19, Y1/Y2 word1 bits 0-9/20-29, Y3 word2 bits 10-19,
  // Y4/Y5 word3 bits 0-9/20-29.
  static constexpr int kWord[6] = {0, 1, 1, 2, 3, 3};
  static constexpr int kShift[6] = {10, 0, 20, 10, 0, 20};
  for (std::size_t i = 0; i < luma.size(); ++i) {
    const std::size_t group = i / 6, k = i % 6;
    words[group * 4 + kWord[k]] |= static_cast<std::uint32_t>(luma[i]) << kShift[k];
  }
  return words;
}

std::vector<std::uint16_t> ExtractLuma(std::span<const std::uint32_t> words) {
  static constexpr int kWord[6] = {0, 1, 1, 2, 3, 3};
  static constexpr int kShift[6] = {10, 0, 20, 10, 0, 20};
  std::vector<std::uint16_t> luma;
  luma.reserve(words.size() / 4 * 6);
  for (std::size_t g = 0; g + 4 <= words.size(); g += 4)
    for (int k = 0; k < 6; ++k) luma.push_back(static_cast<std::uint16_t>((words[g + kWord[k]] >> kShift[k]) & 0x3FF));
  return luma;
}

std::vector<std::uint8_t> DecodeVancLine(std::span<const std::uint32_t> words, const VancOptions& options) {
  if (options.did == 0 || options.sdid == 0) throw InvalidArgument("VancOptions: DID and SDID must be non-zero");
  const auto y = ExtractLuma(words);
  for (std::size_t i = 0; i + 6 <= y.size(); ++i) {
    if (y[i] != kAdf[0] || y[i + 1] != kAdf[1] || y[i + 2] != kAdf[2]) continue;
    const std::size_t did = i + 3;
    for (std::size_t k = did; k < did + 3; ++k)
      if (!ParityOk(y[k]))
        throw FormatError("VANC parity error in " +
                              std::string(k == did       ? "DID"
                                          : k == did + 1 ? "SDID"
                                                         : "DC") +
                              " word " + Hex3(y[k]) + " at luma sample " + std::to_string(k),
                          k);
    const std::size_t dc = y[did + 2] & 0xFF;
    if ((y[did] & 0xFF) != options.did || (y[did + 1] & 0xFF) != options.sdid) {
      i = did + 3 + dc;  // another ancillary packet: skip it (the loop adds the checksum word)
      continue;
    }
    const std::size_t udw = did + 3;
    if (udw + dc + 1 > y.size())
      throw FormatError("VANC packet at luma sample " + std::to_string(i) + " declares " + std::to_string(dc) +
                            " user words but the line ends",
                        did + 2);
    std::vector<std::uint8_t> out;
    out.reserve(dc);
    std::uint32_t sum = (y[did] & 0x1FF) + (y[did + 1] & 0x1FF) + (y[did + 2] & 0x1FF);
    for (std::size_t k = udw; k < udw + dc; ++k) {
      if (!ParityOk(y[k]))
        throw FormatError("VANC parity error in user word " + std::to_string(k - udw) + " (" + Hex3(y[k]) +
                              ") at luma sample " + std::to_string(k),
                          k);
      sum += y[k] & 0x1FF;
      out.push_back(static_cast<std::uint8_t>(y[k] & 0xFF));
    }
    const std::uint16_t expected = ChecksumWord(sum);
    if (y[udw + dc] != expected)
      throw FormatError("VANC checksum mismatch at luma sample " + std::to_string(udw + dc) + ": got " +
                            Hex3(y[udw + dc]) + ", expected " + Hex3(expected),
                        udw + dc);
    return out;
  }
  throw FormatError("no VANC packet with DID " + Hex3(options.did) + " SDID " + Hex3(options.sdid) + " in the line", 0);
}

}  // namespace serdp::bmsdi
