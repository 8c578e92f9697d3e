#include "input/input.h"

#include <set>

#include "core/error.h"
#include "core/error_kinds.h"
#include "input/file_input.h"
#include "input/kinds.h"

namespace serdp::input {
namespace fs = std::filesystem;

void InputOptions::Validate() const {
  SERDP_CHECK_ARG(frames || pings, "InputOptions: neither frames nor pings requested");
}

std::optional<StereoCalibration> Input::Calibration() const {
  if (!files_.calibration.empty() && fs::exists(files_.calibration)) return ReadStereoCalibration(files_.calibration);
  return std::nullopt;
}

std::optional<SonarExtrinsic> Input::Extrinsic() const {
  if (files_.extrinsic.empty() || !fs::exists(files_.extrinsic)) return std::nullopt;
  return ReadSonarExtrinsic(files_.extrinsic);
}

std::optional<Trajectory> Input::GroundTruth() const {
  if (files_.groundtruth.empty() || !fs::exists(files_.groundtruth)) return std::nullopt;
  return ReadTumTrajectory(files_.groundtruth);
}

std::unique_ptr<Input> Open(const fs::path& input, const InputOptions& options) {
  options.Validate();
  if (!fs::exists(input)) throw IoError("input not found: " + input.string());
#define SERDP_INPUT_TRY_KIND(Name) \
  if (kinds::Accepts##Name(input)) return kinds::Open##Name(input, options);
  SERDP_INPUT_KINDS(SERDP_INPUT_TRY_KIND)
#undef SERDP_INPUT_TRY_KIND
  throw InvalidData(
      input.string() +
      ": not an input serdp reads (a .mov/.mp4 recording, an .mcap with ROS 2 messages, a ROS 1 .bag or an EuRoC / serdp_sim "
      "data set folder)");
}

std::unique_ptr<Input> OpenFolderPair(const fs::path& left_dir, const fs::path& right_dir, double fps,
                                      const InputOptions& options) {
  options.Validate();
  SERDP_CHECK_ARG(fps > 0, "frame rate must be > 0");
  for (const auto& d : {left_dir, right_dir})
    if (!fs::is_directory(d)) throw IoError("not a folder: " + d.string());
  const auto ln = detail::ImageNames(left_dir);
  const auto rn = detail::ImageNames(right_dir);
  const std::set<std::string> rs(rn.begin(), rn.end());
  std::vector<detail::FileFrame> frames;
  int64_t unpaired = 0;
  bool ns_names = true;
  for (const auto& n : ln) ns_names = ns_names && detail::AllDigits(fs::path(n).stem().string());
  for (const auto& n : ln) {
    if (!rs.count(n)) {
      ++unpaired;
      continue;
    }
    const int64_t i = static_cast<int64_t>(frames.size());
    const int64_t t = ns_names ? std::stoll(fs::path(n).stem().string())
                               : static_cast<int64_t>(static_cast<double>(i) / fps * 1e9 + 0.5);
    frames.push_back({i, t, left_dir / n, right_dir / n});
  }
  unpaired += static_cast<int64_t>(rn.size()) - static_cast<int64_t>(frames.size());
  if (frames.empty())
    throw IoError("no image pairs with equal names in " + left_dir.string() + " and " + right_dir.string());
  InputFiles files;
  files.root = left_dir;
  return std::make_unique<detail::FileInput>("folders", "folders " + left_dir.string() + " + " + right_dir.string(),
                                             std::move(frames), 2, unpaired, std::nullopt, std::move(files), fs::path(),
                                             options);
}

}  // namespace serdp::input
