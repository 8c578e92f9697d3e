// Sonar-like geometry helpers and the built-in synthetic scene source.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "oculus/files.h"
#include "oculus/simulator.h"

namespace serdp::oculus {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMinResHf = 0.0028421889710794315;  // real M1200d at 2.1 MHz
constexpr double kMinResLf = 0.0049;
}  // namespace

std::vector<int16_t> DefaultBearings(FreqMode freq, int n_beams) {
  SERDP_CHECK_ARG(n_beams >= 2, "DefaultBearings: n_beams must be >= 2, got ", n_beams);
  const double half = Aperture(freq).horizontal_deg / 2 * kDeg;
  const double s = std::sin(half);
  std::vector<int16_t> out(static_cast<size_t>(n_beams));
  for (int b = 0; b < n_beams; ++b) {
    const double u = -s + 2.0 * s * b / (n_beams - 1);
    out[static_cast<size_t>(b)] = static_cast<int16_t>(std::lround(std::asin(u) / kDeg * 100.0));
  }
  return out;
}

void DefaultRangeGeometry(const FireConfig& cfg, int* n_ranges, double* range_resolution) {
  const double min_res = cfg.freq == FreqMode::kLowFrequency ? kMinResLf : kMinResHf;
  const double res = std::max(min_res, cfg.range_m / 1000.0);
  *range_resolution = res;
  *n_ranges = std::max(1, static_cast<int>(std::floor(cfg.range_m / res + 1e-9)));
}

double SimulatedSpeedOfSound(const FireConfig& cfg) {
  if (cfg.speed_of_sound > 0) return cfg.speed_of_sound;
  const double t = 20.0, s = cfg.salinity;  // Medwin (1975), depth 0
  return 1449.2 + 4.6 * t - 0.055 * t * t + 0.00029 * t * t * t + (1.34 - 0.010 * t) * (s - 35.0);
}

PingContent ToPingContent(const SonarImage& image, const FireConfig& cfg) {
  image.Validate();
  PingContent c;
  c.n_ranges = image.n_ranges;
  c.n_beams = image.n_beams;
  c.bearings = image.BearingsCentiDeg();
  c.range_resolution = image.range_resolution;
  c.frequency = image.frequency;
  c.speed_of_sound_used = image.speed_of_sound;
  c.gains = image.gains;
  const double maxv = cfg.data_bits == 32 ? 4294967295.0 : std::ldexp(1.0, cfg.data_bits) - 1.0;
  c.samples.resize(image.intensity.size());
  for (size_t i = 0; i < image.intensity.size(); ++i) {
    const double v = std::clamp(static_cast<double>(image.intensity[i]), 0.0, 1.0);
    c.samples[i] = static_cast<uint32_t>(std::lround(v * maxv));
  }
  return c;
}

void SyntheticSceneOptions::Validate() const {
  SERDP_CHECK_ARG(sonar_height_m > 0, "SyntheticSceneOptions.sonar_height_m must be > 0");
  SERDP_CHECK_ARG(tilt_down_deg >= -45 && tilt_down_deg <= 89, "SyntheticSceneOptions.tilt_down_deg out of [-45, 89]");
  SERDP_CHECK_ARG(elevation_samples >= 2 && elevation_samples <= 1024,
                  "SyntheticSceneOptions.elevation_samples must be in [2, 1024]");
  SERDP_CHECK_ARG(noise_sigma >= 0 && noise_sigma <= 1, "SyntheticSceneOptions.noise_sigma must be in [0, 1]");
  for (const auto& s : spheres) SERDP_CHECK_ARG(s.radius > 0, "SyntheticSceneOptions: sphere radius must be > 0");
}

namespace {

// xorshift64*: fast deterministic noise.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
  uint64_t Next() {
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    return s * 2685821657736338717ull;
  }
  double Uniform() { return (static_cast<double>(Next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
};

class SyntheticSource final : public PingSource {
 public:
  explicit SyntheticSource(SyntheticSceneOptions o) : o_(std::move(o)) {
    o_.Validate();
    Rng r(o_.seed);
    rayleigh_.resize(4096);
    for (auto& v : rayleigh_)
      v = static_cast<float>(std::sqrt(-2.0 * std::log(r.Uniform())) / std::sqrt(std::numbers::pi / 2));
  }

  SonarImage Render(const FireConfig& cfg, int n_beams, Timestamp /*t*/) override {
    SonarImage img;
    DefaultRangeGeometry(cfg, &img.n_ranges, &img.range_resolution);
    img.n_beams = n_beams;
    const std::vector<int16_t> centideg = DefaultBearings(cfg.freq, n_beams);
    img.bearings = BearingsFromCentiDeg(centideg);
    img.speed_of_sound = SimulatedSpeedOfSound(cfg);
    img.frequency = Aperture(cfg.freq).frequency_hz;
    const int nr = img.n_ranges;
    const double res = img.range_resolution;
    img.intensity.assign(static_cast<size_t>(nr) * n_beams, 0.0f);

    const double aperture = ElevationAperture(cfg.freq);
    const int K = o_.elevation_samples;
    const double dphi = aperture / (K - 1);
    const double tilt = o_.tilt_down_deg * kDeg, ct = std::cos(tilt), st = std::sin(tilt);
    // Beam pattern across the aperture: raised cosine, -6 dB near the edges.
    std::vector<double> w(static_cast<size_t>(K));
    double wsum = 0;
    for (int k = 0; k < K; ++k) {
      const double phi = -aperture / 2 + k * dphi;
      w[static_cast<size_t>(k)] = 0.5 + 0.5 * std::cos(std::numbers::pi * phi / aperture);
      wsum += w[static_cast<size_t>(k)] * dphi;
    }
    std::vector<double> energy(static_cast<size_t>(nr));
    std::vector<Hit> hits(static_cast<size_t>(K));
    for (int b = 0; b < n_beams; ++b) {
      const double th = centideg[static_cast<size_t>(b)] * 0.01 * kDeg;
      std::fill(energy.begin(), energy.end(), 0.0);
      for (int k = 0; k < K; ++k) {
        const double phi = -aperture / 2 + k * dphi;
        // Sonar frame (x starboard, y down, z forward), phi positive up.
        const double dx = std::cos(phi) * std::sin(th), dy = -std::sin(phi), dz = std::cos(phi) * std::cos(th);
        // Level scene frame: sonar pitched down by tilt.
        const double ex = dx, ey = dy * ct + dz * st, ez = -dy * st + dz * ct;
        hits[static_cast<size_t>(k)] = Trace(ex, ey, ez);
        hits[static_cast<size_t>(k)].e *= w[static_cast<size_t>(k)] / wsum;
      }
      // Integrate over elevation: consecutive samples on one surface spread their energy
      // over the range bins between them; isolated samples deposit into their own bin.
      for (int k = 0; k + 1 < K; ++k) {
        const Hit& a = hits[static_cast<size_t>(k)];
        const Hit& c = hits[static_cast<size_t>(k + 1)];
        if (a.surface < 0 && c.surface < 0) continue;
        const double e = 0.5 * (a.e + c.e) * dphi;
        if (a.surface == c.surface) {
          Spread(energy, std::min(a.t, c.t), std::max(a.t, c.t), e, res);
        } else {
          if (a.surface >= 0) Spread(energy, a.t, a.t, 0.5 * a.e * dphi, res);
          if (c.surface >= 0) Spread(energy, c.t, c.t, 0.5 * c.e * dphi, res);
        }
      }
      for (int r = 0; r < nr; ++r) img.at(r, b) = static_cast<float>(energy[static_cast<size_t>(r)]);
    }
    // Energy fraction per bin -> dB -> 0..1 with gain, speckle and gamma.
    const double gain_db = (cfg.gain_percent - 50.0) * 0.3;  // +-15 dB over the gain range
    const double gamma = (cfg.gamma == 0 || cfg.gamma == 255) ? 1.0 : cfg.gamma / 255.0;
    const double floor_db = -50.0, span_db = 48.0;
    Rng rng(o_.seed ^ (++renders_ * 0x2545F4914F6CDD1Dull));
    for (auto& v : img.intensity) {
      const float speckle = rayleigh_[rng.Next() & 4095];
      const double db = 10.0 * std::log10(v * speckle + 1e-12) + gain_db;
      const double signal = std::clamp((db - floor_db) / span_db, 0.0, 1.0);
      const double lin = std::min(1.0, signal + o_.noise_sigma * rayleigh_[rng.Next() & 4095]);
      v = static_cast<float>(std::pow(lin, gamma));
    }
    if (cfg.gain_per_row) {
      img.gains.resize(static_cast<size_t>(nr));
      for (int r = 0; r < nr; ++r) img.gains[static_cast<size_t>(r)] = static_cast<uint32_t>(1 + r);
    }
    return img;
  }

 private:
  struct Hit {
    double t = 0;
    int surface = -1;
    double e = 0;  // albedo * cos(incidence)
  };

  Hit Trace(double ex, double ey, double ez) const {
    Hit best;
    best.t = 1e30;
    auto consider = [&](double t, int id, double albedo, double cosi) {
      if (t > 1e-6 && t < best.t) {
        best.t = t;
        best.surface = id;
        best.e = albedo * std::abs(cosi);
      }
    };
    if (ey > 1e-9) consider(o_.sonar_height_m / ey, 0, o_.seabed_albedo, ey);  // seabed y = h, normal -y
    if (o_.wall_distance_m > 0 && ez > 1e-9) consider(o_.wall_distance_m / ez, 1, o_.wall_albedo, ez);
    for (size_t i = 0; i < o_.spheres.size(); ++i) {
      const auto& s = o_.spheres[i];
      const double bq = ex * s.x + ey * s.y + ez * s.z;
      const double cq = s.x * s.x + s.y * s.y + s.z * s.z - s.radius * s.radius;
      const double disc = bq * bq - cq;
      if (disc < 0) continue;
      const double t = bq - std::sqrt(disc);
      if (t <= 1e-6) continue;
      const double nx = (t * ex - s.x) / s.radius, ny = (t * ey - s.y) / s.radius, nz = (t * ez - s.z) / s.radius;
      consider(t, 2 + static_cast<int>(i), s.albedo, ex * nx + ey * ny + ez * nz);
    }
    if (best.surface < 0) best.t = 0;
    return best;
  }

  // Adds energy e spread uniformly over ranges [t0, t1] (a point when equal).
  static void Spread(std::vector<double>& bins, double t0, double t1, double e, double res) {
    const int n = static_cast<int>(bins.size());
    const double max_r = n * res;
    if (t0 >= max_r) return;
    if (t1 - t0 < 1e-9) {
      bins[static_cast<size_t>(std::clamp(static_cast<int>(t0 / res), 0, n - 1))] += e;
      return;
    }
    const double density = e / (t1 - t0);
    const double hi = std::min(t1, max_r);
    for (int i = static_cast<int>(t0 / res); i < n && i * res < hi; ++i) {
      const double lo = std::max(t0, i * res), up = std::min(hi, (i + 1) * res);
      if (up > lo) bins[static_cast<size_t>(i)] += density * (up - lo);
    }
  }

  SyntheticSceneOptions o_;
  std::vector<float> rayleigh_;
  uint64_t renders_ = 0;
};

}  // namespace

std::unique_ptr<PingSource> MakeSyntheticSource(const SyntheticSceneOptions& options) {
  return std::make_unique<SyntheticSource>(options);
}

namespace {

// Loops over the recorded pings; Render is never needed but answers with the geometry of
// the recording (all zeros) in case a caller asks.
class ReplaySource final : public PingSource {
 public:
  explicit ReplaySource(std::vector<SharedBytes> pings) : pings_(std::move(pings)) {}
  SonarImage Render(const FireConfig& cfg, int n_beams, Timestamp) override {
    SonarImage img;
    DefaultRangeGeometry(cfg, &img.n_ranges, &img.range_resolution);
    img.n_beams = n_beams;
    const std::vector<int16_t> centideg = DefaultBearings(cfg.freq, n_beams);
    img.bearings = BearingsFromCentiDeg(centideg);
    img.intensity.assign(static_cast<size_t>(img.n_ranges) * n_beams, 0.0f);
    return img;
  }
  SharedBytes NextRecorded(const FireConfig&, Timestamp) override {
    SharedBytes p = pings_[next_];
    next_ = (next_ + 1) % pings_.size();
    return p;
  }

 private:
  std::vector<SharedBytes> pings_;
  size_t next_ = 0;
};

}  // namespace

std::unique_ptr<PingSource> MakeReplaySource(const std::string& path) {
  SonarFileReader reader(path);
  std::vector<SharedBytes> pings;
  size_t bytes = 0;
  while (auto rec = reader.Next()) {
    if (!ValidatePing(*rec->message).empty()) continue;
    bytes += rec->message->size();
    SERDP_CHECK_THROW(bytes <= (size_t{2} << 30), FormatError, path, ": more than 2 GiB of pings; replay loads all");
    pings.push_back(std::move(rec->message));
  }
  SERDP_CHECK_THROW(!pings.empty(), FormatError, path, ": no valid simple ping result to replay");
  return std::make_unique<ReplaySource>(std::move(pings));
}

}  // namespace serdp::oculus
