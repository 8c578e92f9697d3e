#include "blackmagic/camera_control.h"

#include <spdlog/spdlog.h>

#include "core/error.h"

namespace serdp::blackmagic {

std::string HexBytes(const std::vector<uint8_t>& bytes) {
  static const char* kHex = "0123456789abcdef";
  std::string s;
  s.reserve(bytes.size() * 3);
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (i) s.push_back(' ');
    s.push_back(kHex[bytes[i] >> 4]);
    s.push_back(kHex[bytes[i] & 15]);
  }
  return s;
}

void CheckCommandGroup(const std::vector<uint8_t>& command_group) {
  SERDP_CHECK_ARG(!command_group.empty() && command_group.size() <= 255,
                  "camera control: a command group must be 1..255 bytes, got ", command_group.size());
}

void CollectingCameraControl::Send(const std::vector<uint8_t>& command_group) {
  CheckCommandGroup(command_group);
  spdlog::info("camera control -> camera {}: {}",
               command_group[0] == 255 ? std::string("all") : std::to_string(command_group[0]),
               HexBytes(command_group));
  std::lock_guard lock(mutex_);
  packets_.push_back(command_group);
  while (packets_.size() > keep_) packets_.pop_front();
  ++total_;
}

std::vector<std::vector<uint8_t>> CollectingCameraControl::packets() const {
  std::lock_guard lock(mutex_);
  return {packets_.begin(), packets_.end()};
}

int64_t CollectingCameraControl::total() const {
  std::lock_guard lock(mutex_);
  return total_;
}

}  // namespace serdp::blackmagic
