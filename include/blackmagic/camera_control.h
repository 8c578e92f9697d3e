#pragma once
// Camera-control output: where Blackmagic SDI camera-control command groups (bmsdi
// messages, at most 255 bytes, each message addressed to camera 1, 2, ... or 255 = all) are
// sent. The DeckLink backend inserts them into VANC on its SDI output; other sources log
// and collect them (and the simulator may apply them to its cameras).
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace serdp::blackmagic {

// Camera addresses of the SDI camera-control protocol (destination byte).
inline constexpr uint8_t kCameraLeft = 1;
inline constexpr uint8_t kCameraRight = 2;
inline constexpr uint8_t kCameraAll = 255;

class CameraControlOutput {
 public:
  virtual ~CameraControlOutput() = default;
  // Queues one command group (1..255 bytes of concatenated, padded bmsdi messages) for
  // transmission. Thread-safe. Throws InvalidArgument for an empty or oversize group.
  virtual void Send(const std::vector<uint8_t>& command_group) = 0;
  virtual std::string name() const = 0;
};

// Logs every command group (hex, at info level) and keeps the most recent ones.
class CollectingCameraControl : public CameraControlOutput {
 public:
  // Keeps at most `keep` groups (oldest forgotten; total() still counts them).
  explicit CollectingCameraControl(size_t keep = 1024) : keep_(keep) {}

  void Send(const std::vector<uint8_t>& command_group) override;
  std::string name() const override { return "log"; }

  std::vector<std::vector<uint8_t>> packets() const;
  int64_t total() const;

 private:
  size_t keep_;
  mutable std::mutex mutex_;
  std::deque<std::vector<uint8_t>> packets_;
  int64_t total_ = 0;
};

// "04 04 00 00 ..." (lower-case hex, space separated).
std::string HexBytes(const std::vector<uint8_t>& bytes);

// Checks the size rule of one VANC command group (1..255 bytes).
void CheckCommandGroup(const std::vector<uint8_t>& command_group);

}  // namespace serdp::blackmagic
