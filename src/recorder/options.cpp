#include "recorder/options.h"

#include <cmath>

#include "core/error.h"
#include "core/time.h"
#include "oculus/client.h"

namespace serdp::recorder {

namespace fs = std::filesystem;

void RecorderOptions::Validate() const {
  SERDP_CHECK_ARG(!camera.empty(), "--camera is empty");
  SERDP_CHECK_ARG(duration_s >= 0, "--duration must be >= 0, got ", duration_s);
  SERDP_CHECK_ARG(max_frames >= 0, "--frames must be >= 0, got ", max_frames);
  SERDP_CHECK_ARG(output.empty() || output_dir.empty(), "give either -o FILE or --output-dir DIR, not both");
  SERDP_CHECK_ARG(fps >= 0, "--fps must be >= 0, got ", fps);
  SERDP_CHECK_ARG(size.width >= 0 && size.height >= 0 && (size.width == 0) == (size.height == 0),
                  "--size must be WxH with positive numbers");
  SERDP_CHECK_ARG(size.width % 2 == 0, "--size: width must be even for ProRes 4:2:2, got ", size.width);
  SERDP_CHECK_ARG(codec == "prores_aw" || codec == "prores_ks", "--codec must be prores_aw or prores_ks, got '", codec,
                  "'");
  SERDP_CHECK_ARG(profile == "proxy" || profile == "lt" || profile == "standard" || profile == "hq",
                  "--profile must be proxy, lt, standard or hq, got '", profile, "'");
  SERDP_CHECK_ARG(min_free_mb >= 0, "--min-free-mb must be >= 0");
  SERDP_CHECK_ARG(queue_depth >= 1, "--queue must be >= 1");
  SERDP_CHECK_ARG(status_interval_s > 0, "status interval must be > 0");
  SERDP_CHECK_ARG(camera_address == 1 || camera_address == 2 || camera_address == 255,
                  "--camera-address must be 1, 2 or 255 (all), got ", static_cast<int>(camera_address));
  SERDP_CHECK_ARG(sonar_gap_s > 0, "--sonar-gap must be > 0");
  SERDP_CHECK_ARG(std::isfinite(sonar_connect_wait_s) && sonar_connect_wait_s > 0 && sonar_connect_wait_s <= 3600,
                  "sonar connect wait must be in (0, 3600] s");
  oculus::ParsePingRate(ping_rate);  // throws InvalidArgument for an unknown name
  SERDP_CHECK_ARG(!sim || camera == "sim", "--sim uses the simulated cameras; --camera ", camera,
                  " cannot be combined with it");
  SERDP_CHECK_ARG(sim_trajectory == "orbit" || sim_trajectory == "static" || fs::exists(sim_trajectory),
                  "--sim-trajectory must be orbit, static or an existing TUM file, got '", sim_trajectory, "'");
  SERDP_CHECK_ARG(!sim || sonar == "none" || sonar == "auto",
                  "--sim provides its own sonar: use --sonar auto or none, not '", sonar, "'");
}

namespace {
fs::path Beside(const fs::path& mov, const std::string& suffix) {
  fs::path p = mov;
  p.replace_extension();
  return p.string() + suffix;
}
}  // namespace

fs::path GroundTruthPath(const fs::path& mov) { return Beside(mov, ".groundtruth.tum"); }
fs::path CalibrationPath(const fs::path& mov) { return Beside(mov, ".calibration.yaml"); }
fs::path SonarExtrinsicPath(const fs::path& mov) { return Beside(mov, ".sonar_extrinsic.yaml"); }

fs::path TimestampedOutput(const fs::path& dir) {
  const std::string stamp = LocalTimeStamp();
  fs::path p = dir / ("vid_" + stamp + ".mov");
  for (int k = 2; fs::exists(p); ++k) p = dir / ("vid_" + stamp + "_" + std::to_string(k) + ".mov");
  return p;
}

}  // namespace serdp::recorder
