#include "sim/sonar_renderer.h"

#include <tbb/blocked_range.h>

#include <cmath>

#include "core/error.h"
#include "core/sonar_geometry.h"
#include "core/yaml.h"
#include "parallel.h"

namespace serdp::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kHfResolution = 0.0028421889710794315;  // as in real M1200d HF pings at 2 m
constexpr double kLfResolution = 0.0049;
constexpr double kPointScale = 0.02;  // point-scatterer strength -> intensity

uint64_t SplitMix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double U01(uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

// Elevation beam pattern: raised cosine, 0.5 at the aperture edge, zero outside.
double ElevationPattern(double phi, double aperture) {
  if (std::abs(phi) > aperture / 2) return 0;
  return 0.5 + 0.5 * std::cos(3.14159265358979323846 * phi / aperture);
}

// Azimuth beam pattern: Gaussian main lobe with the given -3 dB width.
double AzimuthPattern(double dtheta, double width) {
  const double u = dtheta / width;
  return std::exp(-4 * 0.6931471805599453 * u * u);
}

}  // namespace

double SonarOptions::RangeResolution() const {
  if (range_resolution > 0) return range_resolution;
  return std::max(mode == SonarMode::kHighFrequency ? kHfResolution : kLfResolution, max_range / 1000.0);
}

int SonarOptions::NumRanges() const { return std::max(1, static_cast<int>(std::floor(max_range / RangeResolution()))); }

void SonarOptions::Validate() const {
  SERDP_CHECK_ARG(beams == 256 || beams == 512, "sonar beams must be 256 or 512, got ", beams);
  const double limit = mode == SonarMode::kHighFrequency ? 10.0 : 40.0;
  SERDP_CHECK_ARG(max_range > 0.1 && max_range <= limit, "sonar max_range must be in (0.1, ", limit, "] m, got ",
                  max_range);
  SERDP_CHECK_ARG(range_resolution >= 0 && range_resolution < 0.1, "sonar range_resolution must be in [0, 0.1) m");
  SERDP_CHECK_ARG(NumRanges() <= 65535, "sonar has too many range bins (", NumRanges(), ")");
  SERDP_CHECK_ARG(speed_of_sound > 1300 && speed_of_sound < 1700, "speed_of_sound must be in (1300, 1700) m/s, got ",
                  speed_of_sound);
  SERDP_CHECK_ARG(gain_percent > 0 && gain_percent <= 100, "sonar gain_percent must be in (0, 100], got ",
                  gain_percent);
  SERDP_CHECK_ARG(gamma > 0 && gamma <= 2, "sonar gamma must be in (0, 2]");
  SERDP_CHECK_ARG(speckle_looks >= 0 && noise_floor >= 0, "speckle_looks and noise_floor must be >= 0");
  SERDP_CHECK_ARG(elevation_samples >= 4 && elevation_samples <= 1024, "elevation_samples must be in [4, 1024]");
  SERDP_CHECK_ARG(azimuth_step_deg >= 0 && azimuth_step_deg < 2, "azimuth_step_deg must be in [0, 2)");
}

void SonarOptions::Describe(YamlWriter& y) const {
  y.Field("mode", mode == SonarMode::kHighFrequency ? "high_frequency" : "low_frequency");
  y.Field("beams", beams);
  y.Field("max_range", max_range);
  y.Field("range_resolution", range_resolution);
  y.Field("speed_of_sound", speed_of_sound);
  y.Field("gain_percent", gain_percent);
  y.Field("tvg_exponent", tvg_exponent);
  y.Field("absorption_db_per_m", absorption_db_per_m);
  y.Field("gamma", gamma);
  y.Field("speckle_looks", speckle_looks);
  y.Field("noise_floor", noise_floor);
  y.Field("elevation_samples", elevation_samples);
  y.Field("azimuth_step_deg", azimuth_step_deg);
}

std::vector<int16_t> SonarOptions::BearingsCentiDeg() const {
  const double s_max = std::sin(ApertureDeg() / 2 * kDeg);
  std::vector<int16_t> out(beams);
  for (int i = 0; i < beams; ++i) {
    const double s = s_max * (2.0 * i / (beams - 1) - 1.0);
    out[i] = static_cast<int16_t>(std::lround(std::asin(s) / kDeg * 100.0));
  }
  return out;
}

struct SonarRenderer::Impl {
  const Scene& scene;
  SonarOptions opt;
  std::vector<int16_t> centideg;
  std::vector<double> bearings;
  std::vector<double> ray_az;  // azimuth of each ray column [rad]
  // Per beam: taps into ray columns (normalized to sum 1).
  std::vector<std::vector<std::pair<int, float>>> taps;
  double res = 0;
  int n_ranges = 0;

  Impl(const Scene& s, const SonarOptions& o) : scene(s), opt(o) {
    opt.Validate();
    res = opt.RangeResolution();
    n_ranges = opt.NumRanges();
    centideg = opt.BearingsCentiDeg();
    for (int16_t c : centideg) bearings.push_back(c * 0.01 * kDeg);
    const double w = opt.BeamWidthDeg() * kDeg;
    double min_spacing = 1e9;
    for (size_t i = 1; i < bearings.size(); ++i) min_spacing = std::min(min_spacing, bearings[i] - bearings[i - 1]);
    const double step = opt.azimuth_step_deg > 0 ? opt.azimuth_step_deg * kDeg : std::min(w / 4, min_spacing);
    const double lo = bearings.front() - 1.5 * w, hi = bearings.back() + 1.5 * w;
    const int n = static_cast<int>(std::ceil((hi - lo) / step)) + 1;
    for (int j = 0; j < n; ++j) ray_az.push_back(lo + j * (hi - lo) / (n - 1));
    taps.resize(bearings.size());
    for (size_t b = 0; b < bearings.size(); ++b) {
      double sum = 0;
      for (int j = 0; j < n; ++j) {
        const double d = ray_az[j] - bearings[b];
        if (std::abs(d) > 1.5 * w) continue;
        const double v = AzimuthPattern(d, w);
        taps[b].emplace_back(j, static_cast<float>(v));
        sum += v;
      }
      for (auto& t : taps[b]) t.second = static_cast<float>(t.second / sum);
    }
  }

  cv::Mat Linear(const Eigen::Isometry3d& world_from_sonar, bool parallel) const {
    const int n_az = static_cast<int>(ray_az.size());
    const int n_el = opt.elevation_samples;
    const double el_ap = opt.ElevationApertureDeg() * kDeg;
    const double dphi = el_ap / n_el;
    const double max_r = n_ranges * res;
    std::vector<float> acc(static_cast<size_t>(n_az) * n_ranges, 0.0f);
    const Eigen::Matrix3d R = world_from_sonar.linear();
    const Eigen::Vector3d o = world_from_sonar.translation();
    auto columns = [&](int j0, int j1) {
      for (int j = j0; j < j1; ++j) {
        float* col = &acc[static_cast<size_t>(j) * n_ranges];
        for (int k = 0; k < n_el; ++k) {
          const double phi = -el_ap / 2 + (k + 0.5) * dphi;
          const Eigen::Vector3d dir_s = SonarPolarToCartesian({1.0, ray_az[j], phi});
          Ray ray{o, R * dir_s};
          Hit hit;
          if (!scene.Intersect(ray, max_r, &hit)) continue;
          const int bin = static_cast<int>(hit.t / res);
          if (bin < 0 || bin >= n_ranges) continue;
          const double cosine = std::abs(hit.n.dot(ray.d));
          col[bin] += static_cast<float>(ElevationPattern(phi, el_ap) * scene.Acoustic(ray, hit) * cosine * dphi);
        }
      }
    };
    if (parallel) {
      detail::ParallelFor(tbb::blocked_range<int>(0, n_az, 16),
                          [&](const tbb::blocked_range<int>& r) { columns(r.begin(), r.end()); });
    } else {
      columns(0, n_az);
    }
    // Beamforming: each beam is a weighted sum over ray columns.
    const int nb = static_cast<int>(bearings.size());
    // Beam-major (contiguous per beam, so the inner loop vectorizes), transposed once after: the
    // column walk of the range x beam image was a quarter of the recorder's CPU time.
    cv::Mat by_beam(nb, n_ranges, CV_32F, cv::Scalar(0));
    auto beams = [&](int b0, int b1) {
      for (int b = b0; b < b1; ++b) {
        float* dst = by_beam.ptr<float>(b);
        for (const auto& [j, wgt] : taps[b]) {
          const float* col = &acc[static_cast<size_t>(j) * n_ranges];
          for (int r = 0; r < n_ranges; ++r) dst[r] += wgt * col[r];
        }
      }
    };
    if (parallel) {
      detail::ParallelFor(tbb::blocked_range<int>(0, nb, 32),
                          [&](const tbb::blocked_range<int>& r) { beams(r.begin(), r.end()); });
    } else {
      beams(0, nb);
    }
    cv::Mat out;
    cv::transpose(by_beam, out);
    // Point scatterers (fiducial weights, calibration reflector), with an occlusion check.
    const Eigen::Isometry3d sonar_from_world = world_from_sonar.inverse();
    const double w = opt.BeamWidthDeg() * kDeg;
    for (const PointReflector& pr : scene.PointReflectors()) {
      const SonarPolar pol = SonarCartesianToPolar(sonar_from_world * pr.p);
      if (pol.range <= 0 || pol.range >= max_r) continue;
      const double el = ElevationPattern(pol.elevation, el_ap);
      if (el <= 0) continue;
      Ray ray{o, (pr.p - o).normalized()};
      Hit hit;
      if (scene.Intersect(ray, pol.range - 0.005, &hit)) continue;  // shadowed
      const int bin = static_cast<int>(pol.range / res);
      for (int b = 0; b < nb; ++b) {
        const double d = bearings[b] - pol.bearing;
        if (std::abs(d) > 1.5 * w) continue;
        out.at<float>(bin, b) += static_cast<float>(pr.strength * kPointScale * el * AzimuthPattern(d, w));
      }
    }
    return out;
  }

  SonarFrame Render(const Eigen::Isometry3d& world_from_sonar, uint64_t seed, int64_t ping_id, bool parallel) const {
    SonarFrame img;
    img.ping_id = ping_id;
    img.bearings_centideg = centideg;
    img.bearings = bearings;
    img.range_resolution = res;
    img.speed_of_sound = opt.speed_of_sound;
    img.frequency = opt.FrequencyHz();
    img.master_mode = opt.MasterMode();
    img.gain_percent = opt.gain_percent;
    img.max_range = opt.max_range;
    img.world_from_sonar = world_from_sonar;
    const cv::Mat lin = Linear(world_from_sonar, parallel);
    // Range blur from the pulse length (3-tap), then spreading, absorption and TVG.
    const double k = 150.0 * (opt.gain_percent / 50.0);
    const double alpha = opt.absorption_db_per_m / 8.685889638;  // nepers per metre, two-way
    const double noise_i = opt.noise_floor > 0 ? std::pow(opt.noise_floor / 255.0, 1.0 / opt.gamma) / k : 0.0;
    const uint64_t key = SplitMix(seed * 0x2545F4914F6CDD1Dull + static_cast<uint64_t>(ping_id) * 0x9E37ull + 0x50ull);
    const auto gammaf = static_cast<float>(opt.gamma);
    img.intensity.create(lin.rows, lin.cols, CV_8U);
    img.level.create(lin.rows, lin.cols, CV_32F);
    auto rows = [&](int r0, int r1) {
      for (int r = r0; r < r1; ++r) {
        const double range = (r + 0.5) * res;
        const double g = std::pow(range, opt.tvg_exponent - 2.0) * std::exp(-alpha * range);
        const float* prev = lin.ptr<float>(std::max(r - 1, 0));
        const float* cur = lin.ptr<float>(r);
        const float* next = lin.ptr<float>(std::min(r + 1, lin.rows - 1));
        uint8_t* o = img.intensity.ptr<uint8_t>(r);
        float* lv = img.level.ptr<float>(r);
        for (int b = 0; b < lin.cols; ++b) {
          double v = (0.25 * prev[b] + 0.5 * cur[b] + 0.25 * next[b]) * g;
          uint64_t h = SplitMix(key ^ (static_cast<uint64_t>(r) << 24) ^ static_cast<uint64_t>(b));
          if (opt.speckle_looks > 0) {
            // Gamma(L, 1/L) via the sum of L exponentials (L rounded), mean 1.
            const int looks = std::max(1, static_cast<int>(std::lround(opt.speckle_looks)));
            double s = 0;
            for (int l = 0; l < looks; ++l) {
              h = SplitMix(h);
              s -= std::log(U01(h));
            }
            v *= s / looks;
          }
          if (noise_i > 0) {
            h = SplitMix(h + 1);
            v += -noise_i * std::log(U01(h));
          }
          // Single precision: the level is stored as a float and quantized to 8 bits anyway, and
          // the double pow was the sonar's largest cost in the recorder.
          const double out =
              std::min(1.0, static_cast<double>(std::pow(static_cast<float>(std::max(0.0, k * v)), gammaf)));
          lv[b] = static_cast<float>(out);
          o[b] = static_cast<uint8_t>(255.0 * out + 0.5);
        }
      }
    };
    if (parallel) {
      detail::ParallelFor(tbb::blocked_range<int>(0, lin.rows, 32),
                          [&](const tbb::blocked_range<int>& r) { rows(r.begin(), r.end()); });
    } else {
      rows(0, lin.rows);
    }
    return img;
  }
};

oculus::SonarImage SonarFrame::ToSonarImage(bool eight_bit) const {
  oculus::SonarImage img;
  img.n_ranges = level.rows;
  img.n_beams = level.cols;
  img.bearings = bearings;
  img.range_resolution = range_resolution;
  img.speed_of_sound = speed_of_sound;
  img.frequency = frequency;
  img.elevation_aperture = oculus::ApertureOfFrequency(frequency).ElevationRad();
  if (eight_bit) {
    cv::Mat f;
    intensity.convertTo(f, CV_32F);
    img.intensity.assign(f.begin<float>(), f.end<float>());
  } else {
    img.intensity.assign(level.begin<float>(), level.end<float>());
  }
  return img;
}

SonarRenderer::SonarRenderer(const Scene& scene, const SonarOptions& options)
    : impl_(std::make_unique<Impl>(scene, options)) {}
SonarRenderer::~SonarRenderer() = default;

SonarFrame SonarRenderer::Render(const Eigen::Isometry3d& world_from_sonar, uint64_t seed, int64_t ping_id,
                                 bool parallel) const {
  return impl_->Render(world_from_sonar, seed, ping_id, parallel);
}

cv::Mat SonarRenderer::RenderLinear(const Eigen::Isometry3d& world_from_sonar, bool parallel) const {
  return impl_->Linear(world_from_sonar, parallel);
}

const SonarOptions& SonarRenderer::options() const { return impl_->opt; }

}  // namespace serdp::sim
