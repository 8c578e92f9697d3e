#include "blackmagic/camera_keys.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "bmsdi/parameters.h"
#include "bmsdi/protocol.h"
#include "bmsdi/video_mode.h"

namespace serdp::blackmagic {

namespace {
constexpr int kGains[] = {1, 2, 4, 8, 16};
constexpr int kMaxOrdinal = 39;
}  // namespace

CameraKeyController::CameraKeyController(CameraControlOutput& output, uint8_t destination)
    : output_(output), destination_(destination) {}

int CameraKeyController::sensor_gain() const { return kGains[gain_index_]; }

std::vector<uint8_t> CameraKeyController::Build(int key, State* s) const {
  namespace b = serdp::bmsdi;
  const uint8_t d = destination_;
  std::vector<b::Message> msgs;
  switch (key) {
    case 'f':
      msgs.push_back(b::InstantaneousAutofocus(d));
      break;
    case '[':
      msgs.push_back(b::FocusOffset(d, 0.05));
      break;
    case ']':
      msgs.push_back(b::FocusOffset(d, -0.05));
      break;
    case '\'':
    case ';':
      s->aperture = std::clamp(s->aperture + (key == '\'' ? 1 : -1), 0, kMaxOrdinal);
      msgs.push_back(b::ApertureOrdinal(d, s->aperture));
      break;
    case '.':
    case '/':
      s->exposure = std::clamp(s->exposure + (key == '.' ? 1 : -1), 0, kMaxOrdinal);
      msgs.push_back(b::ExposureOrdinal(d, s->exposure));
      break;
    case 'z':
    case 'x':
      s->gain_index = std::clamp(s->gain_index + (key == 'z' ? 1 : -1), 0, 4);
      msgs.push_back(b::SensorGain(d, kGains[s->gain_index]));
      break;
    case 'w':
      msgs.push_back(b::AutoWhiteBalance(d));
      break;
    case 'e':
      msgs.push_back(b::RestoreAutoWhiteBalance(d));
      break;
    case 'r':
    case 't':
      msgs.push_back(b::WhiteBalanceOffset(d, key == 'r' ? -500 : 500));
      break;
    case '1':
    case '2':
    case '3':
      msgs.push_back(b::VideoMode(d, key == '1' ? "Hp29" : key == '2' ? "Hp30" : "Hp60"));
      msgs.push_back(b::SetReferenceSource(d, b::ReferenceSource::kProgram));
      msgs.push_back(b::SetAutoExposureMode(d, b::AutoExposureMode::kShutter));
      break;
    case '`':
      msgs.push_back(b::ApertureOrdinal(d, s->aperture));
      msgs.push_back(b::ExposureOrdinal(d, s->exposure));
      msgs.push_back(b::SensorGain(d, kGains[s->gain_index]));
      msgs.push_back(b::SetAutoExposureMode(d, b::AutoExposureMode::kManual));
      break;
    case '9':
      msgs.push_back(b::OverlayEnables(d, 0x3));
      break;
    case '0':
      msgs.push_back(b::OverlayEnables(d, 0));
      break;
    default:
      return {};
  }
  b::PacketGroup group;
  for (const auto& m : msgs) group.Add(m);
  return group.bytes();
}

std::vector<uint8_t> CameraKeyController::Preview(int key) const {
  State s{aperture_, exposure_, gain_index_};
  return Build(key, &s);
}

bool CameraKeyController::HandleKey(int key) {
  if (key == 'c') {
    destination_ = destination_ == kCameraAll ? kCameraLeft : destination_ == kCameraLeft ? kCameraRight : kCameraAll;
    spdlog::info("camera control: destination now {}",
                 destination_ == kCameraAll ? std::string("all") : std::to_string(destination_));
    return true;
  }
  State s{aperture_, exposure_, gain_index_};
  auto bytes = Build(key, &s);
  if (bytes.empty()) return false;
  output_.Send(bytes);
  aperture_ = s.aperture;
  exposure_ = s.exposure;
  gain_index_ = s.gain_index;
  return true;
}

std::string CameraKeyController::Help() {
  return "camera keys: f autofocus | [ ] focus +/-0.05 | ' ; aperture +/-1 | . / exposure +/-1 | z x gain up/down |\n"
         "  w auto WB | e restore WB | r t WB -/+500K | 1 2 3 mode 1080p29.97/30/60 | ` push manual settings |\n"
         "  9 0 overlays on/off | c cycle destination (all, 1, 2) | \\ start/stop recording | q quit";
}

}  // namespace serdp::blackmagic
