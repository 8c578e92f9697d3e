#pragma once
// Procedural textures (private to sim): hashed value noise, fBm, Worley cells, and box-filtered
// printed patterns. All are pure functions of position and seed, hence deterministic.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace serdp::sim::detail {

inline uint32_t Mix32(uint32_t h) {
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

// One finalizer round over a linear combination: cheap enough for per-pixel noise.
inline uint32_t Hash3(int x, int y, int z, uint32_t seed) {
  return Mix32(seed * 0x9E3779B1u + static_cast<uint32_t>(x) * 0x85EBCA77u + static_cast<uint32_t>(y) * 0xC2B2AE3Du +
               static_cast<uint32_t>(z) * 0x27D4EB2Fu);
}

inline double Unit(uint32_t h) { return static_cast<double>(h >> 8) * (1.0 / 16777216.0); }

inline double Smooth(double t) { return t * t * (3 - 2 * t); }

// Value noise in [0,1].
inline double ValueNoise3(const Eigen::Vector3d& p, uint32_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  const double tx = Smooth(p.x() - fx), ty = Smooth(p.y() - fy), tz = Smooth(p.z() - fz);
  double c[2][2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) c[dz][dy][dx] = Unit(Hash3(ix + dx, iy + dy, iz + dz, seed));
  const double x00 = c[0][0][0] + tx * (c[0][0][1] - c[0][0][0]);
  const double x10 = c[0][1][0] + tx * (c[0][1][1] - c[0][1][0]);
  const double x01 = c[1][0][0] + tx * (c[1][0][1] - c[1][0][0]);
  const double x11 = c[1][1][0] + tx * (c[1][1][1] - c[1][1][0]);
  const double y0 = x00 + ty * (x10 - x00);
  const double y1 = x01 + ty * (x11 - x01);
  return y0 + tz * (y1 - y0);
}

// Fractal sum of value noise, normalized to [0,1].
inline double Fbm3(const Eigen::Vector3d& p, int octaves, uint32_t seed) {
  double sum = 0, amp = 1, norm = 0, freq = 1;
  for (int i = 0; i < octaves; ++i) {
    sum += amp * ValueNoise3(p * freq, seed + 101u * static_cast<uint32_t>(i));
    norm += amp;
    amp *= 0.5;
    freq *= 2.03;
  }
  return sum / norm;
}

struct WorleyResult {
  double d1 = 1e9, d2 = 1e9;  // nearest and second-nearest feature distance (cell units)
  uint32_t id = 0;            // hash of the nearest cell
};

// 2D Worley (cellular) noise, one jittered feature per unit cell.
inline WorleyResult Worley2(double x, double y, uint32_t seed) {
  const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  WorleyResult r;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const uint32_t h = Hash3(ix + dx, iy + dy, 7, seed);
      const double fx = ix + dx + 0.1 + 0.8 * Unit(h);
      const double fy = iy + dy + 0.1 + 0.8 * Unit(Mix32(h + 1));
      const double d = std::hypot(x - fx, y - fy);
      if (d < r.d1) {
        r.d2 = r.d1;
        r.d1 = d;
        r.id = h;
      } else if (d < r.d2) {
        r.d2 = d;
      }
    }
  return r;
}

// Box-filtered sign(x) for a filter half-width w: exact for a single edge.
inline double FilteredSign(double x, double w) { return std::clamp(x / std::max(w, 1e-9), -1.0, 1.0); }

// Box-filtered square wave sign(sin(pi x / s)).
inline double FilteredSquare(double x, double s, double w) {
  const double u = x / s;
  const double k = std::floor(u);
  const double frac = u - k;  // [0,1)
  const double sign = (static_cast<int64_t>(k) % 2 == 0) ? 1.0 : -1.0;
  const double edge = std::min(frac, 1.0 - frac) * s;  // distance to nearest grid line
  return sign * std::clamp(edge / std::max(w, 1e-9), 0.0, 1.0);
}

}  // namespace serdp::sim::detail
