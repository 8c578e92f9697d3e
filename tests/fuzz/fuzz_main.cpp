// libFuzzer entry of one target: SERDP_FUZZ_HARNESS names its harness (tests/fuzz/CMakeLists.txt).
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return serdp::fuzz::SERDP_FUZZ_HARNESS(data, size);
}
