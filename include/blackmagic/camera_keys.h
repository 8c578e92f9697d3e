#pragma once
// The original recorder's keyboard camera control, addressed to any camera (1, 2 or 255 =
// all; the original hard-coded camera 1). Each handled key builds one bmsdi command group
// and sends it through a CameraControlOutput.
//
//   f autofocus · [ / ] focus offset +0.05 / -0.05 · ' / ; aperture ordinal +1 / -1 (0..39)
//   . / / exposure ordinal +1 / -1 (starts 10, 0..39) · z / x sensor gain step up / down
//   (1, 2, 4, 8, 16; starts 4 = 0 dB) · w auto white balance · e restore auto WB ·
//   r / t white balance offset -500 K / +500 K · 1 / 2 / 3 video mode 1080p29.97 / 30 / 60
//   (+ reference source = program, auto exposure = shutter) · ` push aperture, exposure,
//   gain and auto exposure = manual · 9 / 0 overlay enables 0x3 / 0 ·
//   c cycle the destination all -> 1 -> 2 -> all (new).
// q (quit) and \ (start/stop recording) belong to the recorder, not to this class.
#include <cstdint>
#include <string>
#include <vector>

#include "blackmagic/camera_control.h"

namespace serdp::blackmagic {

class CameraKeyController {
 public:
  explicit CameraKeyController(CameraControlOutput& output, uint8_t destination = kCameraAll);

  // Handles one key code (as from cv::waitKey). Returns true when the key is a camera key
  // (a command group was sent, or the destination changed).
  bool HandleKey(int key);

  // The command group a key would send with the current state, without sending it or
  // changing state; empty for non-camera keys.
  std::vector<uint8_t> Preview(int key) const;

  uint8_t destination() const { return destination_; }
  void set_destination(uint8_t d) { destination_ = d; }
  int aperture_ordinal() const { return aperture_; }
  int exposure_ordinal() const { return exposure_; }
  int sensor_gain() const;

  // One line per key for --help / the preview window.
  static std::string Help();

 private:
  // Applies the key to a copy of the state and returns the group; `next` gets the new state.
  struct State {
    int aperture = 0;
    int exposure = 10;
    int gain_index = 2;
  };
  std::vector<uint8_t> Build(int key, State* next) const;

  CameraControlOutput& output_;
  uint8_t destination_;
  int aperture_ = 0;
  int exposure_ = 10;
  int gain_index_ = 2;
};

}  // namespace serdp::blackmagic
