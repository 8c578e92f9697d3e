#include "recorder/camera_source.h"

#include "core/error.h"
#include "sim/capture_source.h"

namespace serdp::recorder {

std::unique_ptr<blackmagic::CaptureSource> OpenCameraSource(const std::string& spec,
                                                            const blackmagic::SourceOptions& options) {
  if (spec == "sim" || spec.rfind("sim:", 0) == 0) {
    SERDP_CHECK_ARG(spec == "sim", "camera spec 'sim' takes no argument, got '", spec, "'");
    return sim::OpenDefaultSimCamera(options);
  }
  return blackmagic::OpenSource(spec, options);
}

}  // namespace serdp::recorder
