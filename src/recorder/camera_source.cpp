#include "recorder/camera_source.h"

#include <cctype>

#include "core/error.h"
#include "sim/capture_source.h"

namespace serdp::recorder {

std::unique_ptr<blackmagic::CaptureSource> OpenCameraSource(const std::string& spec,
                                                            const blackmagic::SourceOptions& options) {
  if (spec == "sim" || spec.rfind("sim:", 0) == 0) {
    SERDP_CHECK_ARG(spec == "sim", "camera spec 'sim' takes no argument, got '", spec, "'");
    return sim::OpenDefaultSimCamera(options);
  }
  // A ROS recording, given bare or as video:FILE: read through the input layer, not FFmpeg.
  const std::string file = spec.rfind("video:", 0) == 0 ? spec.substr(6) : spec;
  auto ends_with = [&](const char* ext) {
    std::string lower = file;
    for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return lower.ends_with(ext);
  };
  if (ends_with(".mcap") || ends_with(".bag")) return OpenRecordingSource(file, options);
  return blackmagic::OpenSource(spec, options);
}

}  // namespace serdp::recorder
