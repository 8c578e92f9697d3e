// Input kind "euroc" / "sim": an EuRoC MAV folder (mav0, or the folder holding it), which is
// also the layout serdp_sim writes; with sonar/pings.csv + pings.raw beside mav0 it is a sim
// data set and yields its pings too (docs/sim.md).
#include <set>

#include "core/error.h"
#include "core/euroc.h"
#include "input/file_input.h"
#include "input/kinds.h"

namespace serdp::input::kinds {
namespace fs = std::filesystem;

bool AcceptsEuroc(const fs::path& input) { return fs::is_directory(input); }

std::unique_ptr<Input> OpenEuroc(const fs::path& dir, const InputOptions& options) {
  const fs::path mav0 = euroc::Mav0Folder(dir);
  const fs::path root = mav0.parent_path();
  const fs::path c0 = mav0 / "cam0" / "data", c1 = mav0 / "cam1" / "data";
  const bool stereo = options.frames && options.stereo;
  if (!fs::is_directory(c0) || (stereo && !fs::is_directory(c1)))
    throw IoError(dir.string() + ": not an EuRoC mav0 folder (cam0/data" + (stereo ? " and cam1/data" : "") +
                  " expected)");
  std::vector<detail::FileFrame> frames;
  int64_t unpaired = 0;
  if (options.frames) {
    std::vector<euroc::ImageRow> rows;
    if (fs::exists(mav0 / "cam0" / "data.csv")) {
      rows = euroc::ReadImageCsv(mav0 / "cam0" / "data.csv");
    } else {
      for (const auto& n : detail::ImageNames(c0)) {
        const std::string stem = fs::path(n).stem().string();
        if (!detail::AllDigits(stem))
          throw FormatError(c0.string() + ": no data.csv and file names are not ns timestamps");
        rows.push_back({std::stoll(stem), n});
      }
    }
    for (size_t i = 0; i < rows.size(); ++i) {
      detail::FileFrame f{static_cast<int64_t>(i), rows[i].t_ns, c0 / rows[i].file, {}};
      if (stereo) {
        // Same file name in cam1 = same timestamp: the pair's skew is 0.
        if (!fs::exists(f.left) || !fs::exists(c1 / rows[i].file)) {
          ++unpaired;
          continue;
        }
        f.right = c1 / rows[i].file;
      }
      frames.push_back(std::move(f));
    }
    if (stereo && frames.empty()) throw IoError(mav0.string() + ": no image pairs found in cam0/data and cam1/data");
  }
  std::optional<detail::FileInput::Pings> pings;
  if (fs::exists(root / "sonar" / "pings.csv"))
    pings = detail::FileInput::Pings{root / "sonar" / "pings.raw", euroc::ReadPingIndex(root / "sonar" / "pings.csv")};
  InputFiles files;
  files.root = root;
  files.calibration = root / "calibration.yaml";
  files.extrinsic = root / "sonar_extrinsic.yaml";
  files.groundtruth = root / "groundtruth.tum";
  const int cameras = fs::is_directory(c1) ? 2 : 1;
  const std::string kind = pings ? "sim" : "euroc";
  return std::make_unique<detail::FileInput>(kind, "euroc " + mav0.string(), std::move(frames), cameras, unpaired,
                                             std::move(pings), std::move(files), mav0, options);
}

}  // namespace serdp::input::kinds
