#include "input/stereo_source.h"

#include <variant>

#include "core/error.h"
#include "input/kinds.h"

namespace serdp::input {
namespace fs = std::filesystem;

InputOptions StereoOptions() {
  InputOptions o;
  o.frames = true;
  o.stereo = true;
  o.pings = false;
  return o;
}

StereoSource::StereoSource(std::unique_ptr<Input> input) : input_(std::move(input)) {
  SERDP_CHECK_ARG(input_ != nullptr, "StereoSource: no input");
}

std::optional<StereoInputFrame> StereoSource::Next() {
  while (auto s = input_->Next()) {
    auto* f = std::get_if<Frame>(&*s);
    if (!f || !f->stereo) continue;
    return StereoInputFrame{static_cast<double>(f->t.ns) * 1e-9, std::move(f->left), std::move(f->right)};
  }
  return std::nullopt;
}

std::unique_ptr<StereoSource> OpenEurocSource(const fs::path& dir) {
  return std::make_unique<StereoSource>(kinds::OpenEuroc(dir, StereoOptions()));
}

std::unique_ptr<StereoSource> OpenFolderPairSource(const fs::path& left_dir, const fs::path& right_dir, double fps) {
  return std::make_unique<StereoSource>(OpenFolderPair(left_dir, right_dir, fps, StereoOptions()));
}

std::unique_ptr<StereoSource> OpenMovSource(const fs::path& path) {
  if (!fs::exists(path)) throw IoError("input not found: " + path.string());
  return std::make_unique<StereoSource>(kinds::OpenMov(path, StereoOptions()));
}

std::unique_ptr<StereoSource> OpenStereoSource(const fs::path& input, const RosTopics& topics) {
  InputOptions o = StereoOptions();
  o.topics = topics;
  return std::make_unique<StereoSource>(Open(input, o));
}

}  // namespace serdp::input
