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
  o.defer_decode = true;
  return o;
}

StereoSource::StereoSource(std::unique_ptr<Input> input) : input_(std::move(input)) {
  SERDP_CHECK_ARG(input_ != nullptr, "StereoSource: no input");
}

std::optional<StereoInputFrame> StereoSource::Next() {
  while (auto r = NextRecord())
    if (auto f = Decode(*r)) return f;
  return std::nullopt;
}

std::optional<StereoRecord> StereoSource::NextRecord() {
  while (auto s = input_->Next()) {
    auto* f = std::get_if<Frame>(&*s);
    if (!f || !f->stereo) continue;
    return StereoRecord{static_cast<double>(f->t.ns) * 1e-9, std::move(*f)};
  }
  return std::nullopt;
}

std::optional<StereoInputFrame> StereoSource::Decode(const StereoRecord& record) {
  Frame f = record.frame;  // shares the encoded images; the record stays as it was
  if (!input_->Decode(f)) return std::nullopt;
  ++decoded_;
  return StereoInputFrame{record.timestamp, std::move(f.left), std::move(f.right)};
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
