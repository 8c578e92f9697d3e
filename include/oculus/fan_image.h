#pragma once
// Polar -> Cartesian "fan" rendering of a ping (the look Oculus users expect): the
// range x beam image is resampled with a cached cv::remap (rebuilt only when the ping
// geometry or the output size changes), coloured with the perceptual inferno map, and
// overlaid with range rings and labels. Apex at the bottom centre, range upwards, port on
// the left. Kept in its own header so the rest of liboculus does not expose OpenCV.
#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>

#include "oculus/ping.h"

namespace serdp::oculus {

struct FanImageOptions {
  int width = 800;       // output width in pixels (>= 64)
  int height = 0;        // 0 = derived from the fan's aspect ratio
  int range_rings = 4;   // rings at "nice" steps, about this many (0 = none)
  bool labels = true;    // range labels (metres) on the rings, bearing labels (degrees) on the lines
  bool bearings = true;  // bearing lines at "nice" angles and the fan's edges
  // Sample scaling: false = 0..max value of the data size; true = 0..max of this ping.
  bool auto_contrast = false;
  void Validate() const;  // InvalidArgument
};

// Draws the overlay of `options` (range rings with metre labels, bearing lines with degree
// labels) onto a fan image of `ping` whose apex is at `apex` with `px_per_m` pixels per metre,
// range up, port on the left. Shared by every fan renderer so they read the same.
void DrawFanOverlay(cv::Mat& image, const PingView& ping, cv::Point2d apex, double px_per_m,
                    const FanImageOptions& options);

class FanImageRenderer {
 public:
  explicit FanImageRenderer(FanImageOptions options = {});
  ~FanImageRenderer();
  // BGR 8-bit image of the ping.
  cv::Mat Render(const PingView& ping);
  // Render + PNG. IoError if the file cannot be written.
  void WritePng(const PingView& ping, const std::filesystem::path& path);
  // Times the remap tables were (re)built (for tests of the cache).
  int map_builds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::oculus
