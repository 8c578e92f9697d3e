#pragma once
// Imaging-sonar rendering with the model of the report's section 4.1 (Guerneve et al. 2018):
//   I(r, theta) = sum over the elevation aperture of beam pattern x albedo x cos(incidence),
// followed by two-way spreading, time-varied gain, speckle, a noise floor and 8-bit mapping.
// Geometry of the Oculus M1200d in both modes; frames as in core/sonar_geometry.h (z forward at
// zero bearing, x starboard, y down; bearing + to starboard, elevation + up).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <vector>

#include "core/time.h"
#include "oculus/sonar_image.h"
#include "sim/scene.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::sim {

enum class SonarMode {
  kLowFrequency,   // 1.2 MHz: 130 deg aperture, 20 deg elevation, 0.6 deg beams (masterMode 1)
  kHighFrequency,  // 2.1 MHz: 60 deg aperture, 12 deg elevation, 0.4 deg beams (masterMode 2)
};

struct SonarOptions {
  SonarMode mode = SonarMode::kHighFrequency;
  int beams = 512;                   // 256 or 512
  double max_range = 2.0;            // requested range [m] (M1200d: <= 10 m HF, <= 40 m LF)
  double range_resolution = 0;       // [m per bin]; 0 = like the sonar: max(min_res, range/1000),
                                     // min_res 2.842 mm (HF) / 4.9 mm (LF)
  double speed_of_sound = 1490.0;    // [m/s], reported in the ping
  double gain_percent = 50;          // scales intensities (linear in gain/50)
  double tvg_exponent = 2.0;         // time-varied gain r^n against the 1/r^2 spreading of area returns
  double absorption_db_per_m = 0.6;  // two-way absorption
  double gamma = 0.5;                // output mapping 255 * (k I)^gamma
  double speckle_looks = 2.0;        // gamma-distributed multiplicative speckle (shape); 0 = off
  double noise_floor = 6.0;          // mean additive noise [8-bit grey levels]; 0 = off
  int elevation_samples = 48;        // rays across the elevation aperture
  double azimuth_step_deg = 0;       // ray spacing in azimuth; 0 = min(beam width / 4, beam spacing)
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml

  oculus::FreqMode FrequencyMode() const {
    return mode == SonarMode::kHighFrequency ? oculus::FreqMode::kHighFrequency : oculus::FreqMode::kLowFrequency;
  }
  // The M1200d table of oculus/sonar_image.h.
  const oculus::ApertureTable& Aperture() const { return oculus::Aperture(FrequencyMode()); }
  double ApertureDeg() const { return Aperture().horizontal_deg; }
  double ElevationApertureDeg() const { return Aperture().elevation_deg; }
  double BeamWidthDeg() const { return Aperture().beam_width_deg; }
  double FrequencyHz() const { return Aperture().frequency_hz; }
  int MasterMode() const { return static_cast<int>(FrequencyMode()); }
  double RangeResolution() const;
  int NumRanges() const;
  // Bearing table in hundredths of a degree, beam 0 most negative: uniform in sin(bearing), as
  // the Oculus beamformer (non-uniform steps, wider at the edges).
  std::vector<int16_t> BearingsCentiDeg() const;
};

struct SonarFrame {
  int64_t ping_id = 0;
  Timestamp t;                             // ping time on the sensor head's clock
  double sim_time = 0;                     // seconds since the start of the motion
  cv::Mat intensity;                       // CV_8UC1, rows = range bins (near first), cols = beams
  cv::Mat level;                           // CV_32FC1, the same before quantization, in [0, 1]
  std::vector<int16_t> bearings_centideg;  // per beam, as sent in the Oculus ping
  std::vector<double> bearings;            // radians (same values)
  double range_resolution = 0;             // m per bin; bin i spans [i, i+1) * range_resolution
  double speed_of_sound = 0;
  double frequency = 0;
  int master_mode = 2;
  double gain_percent = 50;
  double max_range = 0;  // requested range
  Eigen::Isometry3d world_from_sonar = Eigen::Isometry3d::Identity();

  // As the project's polar image (oculus/sonar_image.h): the linear level in [0, 1] (what a
  // simulator PingSource returns), or with eight_bit the 8-bit grey levels 0..255; the elevation
  // aperture of the frame's mode.
  oculus::SonarImage ToSonarImage(bool eight_bit = false) const;
};

class SonarRenderer {
 public:
  SonarRenderer(const Scene& scene, const SonarOptions& options);
  ~SonarRenderer();
  SonarRenderer(const SonarRenderer&) = delete;
  SonarRenderer& operator=(const SonarRenderer&) = delete;

  // Deterministic for (seed, ping_id). parallel = false stays on the calling thread.
  SonarFrame Render(const Eigen::Isometry3d& world_from_sonar, uint64_t seed, int64_t ping_id,
                    bool parallel = true) const;
  // Noise-free linear intensities before gain mapping (rows = bins, cols = beams), CV_32F.
  cv::Mat RenderLinear(const Eigen::Isometry3d& world_from_sonar, bool parallel = true) const;

  const SonarOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::sim
