// libFuzzer target for every liboculus parser (built with SERDP_FUZZ=ON, clang).
// Long run: see docs/oculus.md.
#include <cstddef>
#include <cstdint>

#include "oculus/fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return serdp::oculus::FuzzOneInput(data, size);
}
