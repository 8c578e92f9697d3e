#pragma once
// One entry point for fuzzing every parser in liboculus: the libFuzzer target
// (fuzz_oculus: tests/fuzz, SERDP_FUZZ=ON) and the in-suite gtest both call it.
#include <cstddef>
#include <cstdint>

namespace serdp::oculus {

// Feeds `data` to the ping validator/view, the stream framer, the message decoders, the
// zlib inflater and the raw/.oculus file readers. Returns 0; any crash, hang or sanitizer
// report is a bug. Touches every sample of each valid ping so out-of-bounds reads show up.
int FuzzOneInput(const uint8_t* data, size_t size);

}  // namespace serdp::oculus
