#include "oculus/fuzz_entry.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "oculus/files.h"
#include "oculus/framer.h"
#include "oculus/ping.h"

namespace serdp::oculus {

namespace {

uint64_t Touch(const SharedBytes& msg) {
  uint64_t acc = 0;
  if (auto v = PingView::TryParse(msg)) {
    acc += v->image_sum() + static_cast<uint64_t>(v->ping_id());
    for (int b = 0; b < v->n_beams(); ++b) acc += static_cast<uint64_t>(v->bearing_raw(b) + 32768);
    for (int r = 0; r < v->n_ranges(); ++r) acc += v->gain(r);
    acc += static_cast<uint64_t>(v->max_range() >= 0);
  }
  const std::span<const uint8_t> s(*msg);
  try {
    acc += DecodeHeader(s).payload_size;
    acc += DecodeFireMessage(s, 2).flags;
  } catch (const FormatError&) {
  }
  try {
    acc += DecodeFireMessage(s, 1).flags;
  } catch (const FormatError&) {
  }
  try {
    acc += DecodeStatus(s).status;
  } catch (const FormatError&) {
  }
  try {
    acc += DecodeUserConfig(s).ip_addr;
  } catch (const FormatError&) {
  }
  return acc;
}

}  // namespace

int FuzzOneInput(const uint8_t* data, size_t size) {
  volatile uint64_t sink = 0;
  const SharedBytes whole = MakeShared(Bytes(data, data + size));
  sink = sink + Touch(whole);

  // Stream framing, fed in two uneven pieces.
  StreamFramer framer(1u << 20);
  const size_t cut = size / 3;
  framer.Push(std::span<const uint8_t>(data, cut));
  while (auto m = framer.Pop()) sink = sink + Touch(*m);
  framer.Push(std::span<const uint8_t>(data + cut, size - cut));
  while (auto m = framer.Pop()) sink = sink + Touch(*m);

  try {
    sink = sink + QUncompress(std::span<const uint8_t>(data, size), 1u << 20).size();
  } catch (const FormatError&) {
  }

  // File readers on the same bytes, as a raw file and as a .oculus log (forced header).
  static const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::filesystem::path raw = dir / ("oculus_fuzz_" + std::to_string(::getpid()) + ".raw");
  const std::filesystem::path log = dir / ("oculus_fuzz_" + std::to_string(::getpid()) + ".oculus");
  {
    std::ofstream out(raw, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  {
    std::ofstream out(log, std::ios::binary | std::ios::trunc);
    uint8_t h[kOculusLogHeaderSize] = {0x44, 0x33, 0x22, 0x11, 48, 0, 0, 0, 'O', 'c', 'u', 'l', 'u', 's'};
    out.write(reinterpret_cast<const char*>(h), sizeof h);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  for (const auto& p : {raw, log}) {
    try {
      SonarFileReader reader(p);
      for (int i = 0; i < 10000; ++i) {
        auto rec = reader.Next();
        if (!rec) break;
        sink = sink + Touch(rec->message);
      }
    } catch (const serdp::Error&) {
    }
    try {
      RawStreamReader reader(p);
      while (auto rec = reader.Next()) sink = sink + Touch(rec->message);
    } catch (const serdp::Error&) {
    }
  }
  std::error_code ec;
  std::filesystem::remove(raw, ec);
  std::filesystem::remove(log, ec);
  return 0;
}

}  // namespace serdp::oculus
