// Harness of the recordings: MovReader on the bytes as a file, GPMF payload decoding.
#include <span>

#include "core/error.h"
#include "harness.h"
#include "scratch_file.h"
#include "videoencoder/gpmf.h"
#include "videoencoder/reader.h"

namespace serdp::fuzz {

int FuzzMov(const uint8_t* data, size_t size) {
  try {
    (void)videoencoder::DecodeGpmfPing(std::span<const uint8_t>(data, size));
  } catch (const serdp::Error&) {
  }
  const auto mov = ScratchFile(data, size, "rec.mov");
  for (const bool decode : {false, true}) {
    try {
      videoencoder::ReaderOptions o;
      o.decode_video = decode;
      o.decoder_threads = 1;
      videoencoder::MovReader r(mov, o);
      (void)r.recovery().ToString();
      // Bounded: a fuzzed index may claim millions of samples.
      for (int i = 0; i < 64; ++i) {
        auto s = r.Next();
        if (!s) break;
        if (auto* p = std::get_if<videoencoder::SonarSample>(&*s)) (void)p->View();
      }
    } catch (const serdp::Error&) {
    }
  }
  return 0;
}

}  // namespace serdp::fuzz
