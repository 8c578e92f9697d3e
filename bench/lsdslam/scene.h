#pragma once
// serdp_bench_lsdslam's renderer: a textured room (walls 1.5 m from the centre) with a textured
// box in the middle, ray-cast analytically with 2x2 supersampling. Gives images, ground-truth
// inverse depth and poses. The tests use the sim library (tests/lsdslam/sim_sequence.h); this
// renderer stays for the benchmark (no sim dependency, speed-independent of the sim's renderer,
// and the scene docs/lsdslam.md's numbers were measured on).
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "lsdslam/camera.h"
#include "lsdslam/frame.h"
#include "lsdslam/lie.h"

namespace serdp::lsdslam::bench {

inline float Hash(int64_t x, int64_t y, uint32_t seed) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
               (static_cast<uint64_t>(y) + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
               seed * 0x94D049BB133111EBull;
  h ^= h >> 31;
  h *= 0xD6E8FEB86659FD93ull;
  h ^= h >> 32;
  return static_cast<float>(h & 0xFFFFFF) / static_cast<float>(0xFFFFFF);
}

// Smooth value noise at lattice spacing 1.
inline float ValueNoise(double u, double v, uint32_t seed) {
  const double fu = std::floor(u), fv = std::floor(v);
  const int64_t iu = static_cast<int64_t>(fu), iv = static_cast<int64_t>(fv);
  double a = u - fu, b = v - fv;
  a = a * a * (3 - 2 * a);
  b = b * b * (3 - 2 * b);
  const double h00 = Hash(iu, iv, seed), h10 = Hash(iu + 1, iv, seed), h01 = Hash(iu, iv + 1, seed),
               h11 = Hash(iu + 1, iv + 1, seed);
  return static_cast<float>((1 - b) * ((1 - a) * h00 + a * h10) + b * ((1 - a) * h01 + a * h11));
}

// Texture in [0, 255]: flat patches (~3 cm) with soft edges and a weaker finer pattern, so only
// part of the image has strong gradients, as in real semi-dense scenes.
inline float Texture(double u, double v, uint32_t seed) {
  const double n = ValueNoise(u / 0.03, v / 0.03, seed);
  double e = std::clamp((n - 0.4) / 0.2, 0.0, 1.0);
  e = e * e * (3 - 2 * e);
  const double fine = ValueNoise(u / 0.012, v / 0.012, seed + 7);
  return static_cast<float>(50.0 + 150.0 * e + 12.0 * fine);
}

struct Scene {
  double room = 1.5;  // half size of the room
  Eigen::Vector3d box_min{-0.2, -0.2, -0.2}, box_max{0.2, 0.2, 0.2};
  bool with_box = true;

  // Returns the distance along the (unit) ray and the intensity; false when nothing is hit.
  bool Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t_hit, float* intensity) const {
    double best = 1e30;
    float inten = 0;
    // Room walls (seen from inside): for each axis the wall the ray heads to.
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) continue;
      const double wall = d[a] > 0 ? room : -room;
      const double t = (wall - o[a]) / d[a];
      if (t > 0 && t < best) {
        const Eigen::Vector3d p = o + t * d;
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        best = t;
        inten = Texture(p[b], p[c], static_cast<uint32_t>(a * 2 + (d[a] > 0)));
      }
    }
    if (with_box) {
      // Slab test.
      double t0 = -1e30, t1 = 1e30;
      int axis = -1;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-12) {
          if (o[a] < box_min[a] || o[a] > box_max[a]) t0 = 1e30;
          continue;
        }
        double ta = (box_min[a] - o[a]) / d[a], tb = (box_max[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        if (ta > t0) {
          t0 = ta;
          axis = a;
        }
        t1 = std::min(t1, tb);
      }
      if (axis >= 0 && t0 <= t1 && t0 > 0 && t0 < best) {
        const Eigen::Vector3d p = o + t0 * d;
        const int b = (axis + 1) % 3, c = (axis + 2) % 3;
        best = t0;
        inten = Texture(p[b] * 1.3, p[c] * 1.3, static_cast<uint32_t>(10 + axis * 2 + (d[axis] > 0)));
      }
    }
    if (best >= 1e29) return false;
    *t_hit = best;
    *intensity = inten;
    return true;
  }

  // Renders a CV_32FC1 image (0..255) and ground-truth inverse depth (z-buffer) for the pose.
  void Render(const PinholeCamera& cam, const SE3& world_from_cam, cv::Mat* image, ImageF* idepth = nullptr) const {
    *image = cv::Mat(cam.height, cam.width, CV_32FC1);
    if (idepth) *idepth = ImageF(cam.width, cam.height);
    const Eigen::Matrix3d R = world_from_cam.rotationMatrix();
    const Eigen::Vector3d o = world_from_cam.translation();
    for (int y = 0; y < cam.height; ++y) {
      float* row = image->ptr<float>(y);
      for (int x = 0; x < cam.width; ++x) {
        float sum = 0;
        for (int s = 0; s < 4; ++s) {
          const double sx = x - 0.25 + 0.5 * (s & 1), sy = y - 0.25 + 0.5 * (s >> 1);
          const Eigen::Vector3d dc = cam.Ray(sx, sy);
          const Eigen::Vector3d d = (R * dc).normalized();
          double t;
          float inten = 0;
          if (Cast(o, d, &t, &inten)) sum += inten;
        }
        row[x] = 0.25f * sum;
        if (idepth) {
          const Eigen::Vector3d dc = cam.Ray(x, y);
          double t;
          float inten;
          if (Cast(o, (R * dc).normalized(), &t, &inten)) (*idepth)(x, y) = static_cast<float>(dc.norm() / t);
        }
      }
    }
  }
};

// Camera looking at `target` from `eye` (camera z forward, y roughly along `down`).
inline SE3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                  const Eigen::Vector3d& down = Eigen::Vector3d(0, 1, 0)) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = down.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return SE3(R, eye);
}

inline PinholeCamera TestCamera(int w = 320, int h = 240) {
  return PinholeCamera{w, h, 0.8 * w, 0.8 * w, 0.5 * w - 0.5, 0.5 * h - 0.5};
}

}  // namespace serdp::lsdslam::bench
