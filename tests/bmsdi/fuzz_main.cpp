// libFuzzer entry: every bmsdi parser must either succeed or throw a bmsdi::Error.
// Build: cmake --preset fuzz && cmake --build build/fuzz --target fuzz_bmsdi_parsers
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

#include "bmsdi/bmsdi.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace bmsdi = serdp::bmsdi;
  try {
    const auto r = bmsdi::Decode({data, size});
    for (const auto& d : r.messages) (void)bmsdi::FormatMessage(d.message);
  } catch (const bmsdi::Error&) {
  }
  try {
    (void)bmsdi::ParseCommand(std::string_view(reinterpret_cast<const char*>(data), size), 4);
  } catch (const bmsdi::Error&) {
  }
  try {
    (void)bmsdi::ParseHex(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const bmsdi::Error&) {
  }
  std::vector<std::uint32_t> words(size / 4);
  if (!words.empty()) std::memcpy(words.data(), data, words.size() * 4);
  try {
    (void)bmsdi::DecodeVancLine(words);
  } catch (const bmsdi::Error&) {
  }
  return 0;
}
