// Harnesses of the two wire protocols: Oculus (its library entry point) and bmsdi.
#include <cstring>
#include <string_view>
#include <vector>

#include "bmsdi/bmsdi.h"
#include "harness.h"
#include "oculus/fuzz_entry.h"

namespace serdp::fuzz {

int FuzzOculus(const uint8_t* data, size_t size) { return oculus::FuzzOneInput(data, size); }

int FuzzBmsdi(const uint8_t* data, size_t size) {
  try {
    const auto r = bmsdi::Decode({data, size});
    for (const auto& d : r.messages) (void)bmsdi::FormatMessage(d.message);
  } catch (const bmsdi::Error&) {
  }
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    (void)bmsdi::ParseCommand(text, 4);
  } catch (const bmsdi::Error&) {
  }
  try {
    (void)bmsdi::ParseHex(text);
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

}  // namespace serdp::fuzz
