#pragma once
// The bytes under test as a file, for readers that take a path: one per process and name in
// /dev/shm (RAM) when it exists, rewritten for every input.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace serdp::fuzz {

inline std::filesystem::path ScratchFile(const uint8_t* data, size_t size, const std::string& name) {
  static const std::filesystem::path dir = std::filesystem::is_directory("/dev/shm")
                                               ? std::filesystem::path("/dev/shm")
                                               : std::filesystem::temp_directory_path();
  const auto path = dir / ("serdp_fuzz_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace serdp::fuzz
