#include "fusion/visual_fusion.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::fusion {

void DepthObservation::Validate() const {
  SERDP_CHECK_ARG(width > 0 && height > 0, "depth observation has no size");
  SERDP_CHECK_ARG(fx > 0 && fy > 0, "depth observation focal lengths must be positive");
  SERDP_CHECK_ARG(inverse_depth.size() == static_cast<size_t>(width) * height, "inverse depth has ",
                  inverse_depth.size(), " values for ", width, "x", height);
  SERDP_CHECK_ARG(inverse_depth_variance.empty() || inverse_depth_variance.size() == inverse_depth.size(),
                  "inverse depth variance size mismatch");
}

void VisualOptions::Validate() const {
  SERDP_CHECK_ARG(log_odds_occupied > 0 && log_odds_free < 0, "visual log-odds signs");
  SERDP_CHECK_ARG(pixel_stride >= 1, "pixel_stride >= 1");
  SERDP_CHECK_ARG(occlusion_depth >= 0, "occlusion_depth must be >= 0, got ", occlusion_depth);
  SERDP_CHECK_ARG(max_depth > 0 && max_sigma_voxels > 0 && default_variance > 0, "visual limits must be positive");
  SERDP_CHECK_ARG(tsdf_truncation_voxels > 0 && tsdf_truncation_sigmas >= 0, "tsdf truncation must be positive");
  SERDP_CHECK_ARG(local_support_min >= 0 && local_support_radius >= 1 && local_support_depth > 0 &&
                      local_support_quality >= 0 && local_support_quality <= 1,
                  "local support options out of range");
}

void VisualOptions::Describe(YamlWriter& y) const {
  y.Field("log_odds_occupied", log_odds_occupied);
  y.Field("log_odds_free", log_odds_free);
  y.Field("pixel_stride", pixel_stride);
  y.Field("max_depth", max_depth);
  y.Field("max_sigma_voxels", max_sigma_voxels);
  y.Field("default_variance", default_variance);
  y.Field("carve_free", carve_free);
  y.Field("occlusion_depth", occlusion_depth);
  y.Field("occlusion_start_voxels", occlusion_start_voxels);
  y.Field("min_quality_occlusion", min_quality_occlusion);
  y.Field("min_quality_confident", min_quality_confident);
  y.Field("min_quality", min_quality);
  y.Field("local_support_min", local_support_min);
  y.Field("local_support_radius", local_support_radius);
  y.Field("local_support_depth", local_support_depth);
  y.Field("local_support_quality", local_support_quality);
  y.Field("local_support_rays_only", local_support_rays_only);
  y.Field("thin_surface", thin_surface);
  y.Field("tsdf_truncation_voxels", tsdf_truncation_voxels);
  y.Field("tsdf_truncation_sigmas", tsdf_truncation_sigmas);
}

VisualIntegrator::VisualIntegrator(VoxelGrid& grid, const VisualOptions& options, const Eigen::AlignedBox3d& bounds)
    : grid_(grid), options_(options), bounds_(bounds) {
  options_.Validate();
}

VisualUpdateStats VisualIntegrator::Integrate(const DepthObservation& obs) {
  obs.Validate();
  VisualUpdateStats stats;
  const float q = std::clamp(obs.quality, 0.0f, 1.0f);
  if (q < options_.min_quality) {
    stats.skipped = true;
    return stats;
  }
  const double vs = grid_.voxel_size();
  // One update per voxel per observation: a surface hit wins over a ray passing through; the
  // voxel keeps the best pixel quality that reached it.
  struct Update {
    float d = 0.f, q = 0.f;
  };
  std::unordered_map<VoxelKey, Update, VoxelKeyHash> delta;
  delta.reserve(1 << 16);
  std::vector<VoxelKey> occluded;  // with repeats; made unique below
  const Eigen::Vector3d origin = obs.world_from_camera.translation();
  // Pixels of the window around (x, y) whose depth lies within local_support_depth of z.
  const int rad = options_.local_support_radius;
  auto support = [&](int x, int y, double z) {
    int n = 0;
    for (int yy = std::max(0, y - rad); yy <= std::min(obs.height - 1, y + rad); ++yy)
      for (int xx = std::max(0, x - rad); xx <= std::min(obs.width - 1, x + rad); ++xx) {
        const float r = obs.inverse_depth[static_cast<size_t>(yy) * obs.width + xx];
        if ((yy != y || xx != x) && std::isfinite(r) && r > 0 && std::abs(1.0 / r - z) < options_.local_support_depth)
          if (++n >= options_.local_support_min) return n;
      }
    return n;
  };
  for (int y = 0; y < obs.height; y += options_.pixel_stride)
    for (int x = 0; x < obs.width; x += options_.pixel_stride) {
      const size_t i = static_cast<size_t>(y) * obs.width + x;
      const float rho = obs.inverse_depth[i];
      if (!std::isfinite(rho) || rho <= 0) continue;
      const double z = 1.0 / rho;
      if (z > options_.max_depth) continue;
      const double var = obs.inverse_depth_variance.empty() ? options_.default_variance : obs.inverse_depth_variance[i];
      const double sigma_z = std::sqrt(std::max(var, 0.0)) * z * z;
      if (!(sigma_z <= options_.max_sigma_voxels * vs)) continue;
      float qp = q;  // this pixel's quality
      if (options_.local_support_min > 0 && q < options_.local_support_quality &&
          support(x, y, z) >= options_.local_support_min)
        qp = options_.local_support_quality;
      const float qh = options_.local_support_rays_only ? q : qp;  // the hit's and the occlusion's
      const double sharp = std::min(1.0, vs / std::max(sigma_z, 1e-9));  // a voxel over the depth's sigma
      const double w = qp * sharp, wh = qh * sharp;
      const Eigen::Vector3d ray((x - obs.cx) / obs.fx, (y - obs.cy) / obs.fy, 1.0);
      const Eigen::Vector3d pw = obs.world_from_camera * (ray * z);
      ++stats.pixels_used;
      const Eigen::Vector3d dir = (pw - origin).normalized();  // the ray, for every walk below
      if (bounds_.contains(pw)) {
        Update& u = delta[grid_.KeyOf(pw)];
        u.q = u.d > 0 ? std::max(u.q, qh) : qh;  // a hit replaces a ray's update, quality included
        u.d = std::max(u.d, static_cast<float>(options_.log_odds_occupied * wh));
      }
      if (options_.thin_surface) {
        const double mu = std::max(options_.tsdf_truncation_voxels * vs, options_.tsdf_truncation_sigmas * sigma_z);
        const auto wf = static_cast<float>(w);
        for (double s = -mu; s <= mu; s += 0.5 * vs) {
          const Eigen::Vector3d p = pw + s * dir;
          if (!bounds_.contains(p)) continue;
          Tsdf& t = tsdf_[grid_.KeyOf(p)];
          t.sum -= wf * static_cast<float>(s);  // in front of the surface (s < 0): positive
          t.weight += wf;
        }
      }
      if (options_.occlusion_depth > 0 && qh >= options_.min_quality_occlusion) {
        for (double s = options_.occlusion_start_voxels * std::max(vs, sigma_z); s <= options_.occlusion_depth;
             s += 0.5 * vs) {
          const Eigen::Vector3d p = pw + s * dir;
          if (!bounds_.contains(p)) break;  // the working volume is convex: the ray does not come back
          const VoxelKey k = grid_.KeyOf(p);
          if (occluded.empty() || !(occluded.back() == k)) occluded.push_back(k);
        }
      }
      if (!options_.carve_free) continue;
      // Walk the ray in half-voxel steps, stopping two voxels (and 2 sigma) short of the surface.
      const double len = (pw - origin).norm() - std::max(2 * vs, 2 * sigma_z);
      const auto free = static_cast<float>(options_.log_odds_free * w);
      for (double s = 0.5 * vs; s < len; s += 0.5 * vs) {
        const Eigen::Vector3d p = origin + s * dir;
        if (!bounds_.contains(p)) continue;
        auto [it, inserted] = delta.try_emplace(grid_.KeyOf(p), Update{free, qp});
        if (!inserted && it->second.d < 0) {
          it->second.d = std::min(it->second.d, free);
          it->second.q = std::max(it->second.q, qp);
        }
      }
    }
  auto less = [](const VoxelKey& a, const VoxelKey& b) {
    return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z;
  };
  std::sort(occluded.begin(), occluded.end(), less);
  occluded.erase(std::unique(occluded.begin(), occluded.end()), occluded.end());
  for (const auto& k : occluded) {
    if (delta.count(k)) continue;  // observed in this depth map through another pixel
    VoxelGrid::AddVisionOccluded(grid_.At(k));
  }
  if (options_.occlusion_depth > 0 && q >= options_.min_quality_occlusion) ++occluding_maps_;
  // Only the relative occlusion rule reads the views (VoxelGridOptions::sonar_decides_below_occluded_share).
  if (options_.occlusion_depth > 0 && q >= options_.min_quality_occlusion &&
      grid_.options().sonar_decides_below_occluded_share > 0)
    views_.push_back(
        {obs.world_from_camera.inverse(), obs.fx, obs.fy, obs.cx, obs.cy, obs.width, obs.height, obs.inverse_depth});
  for (const auto& [k, u] : delta) {
    Voxel& v = grid_.At(k);
    grid_.AddVision(v, u.d);
    VoxelGrid::NoteVisionQuality(v, u.q);
    if (u.q >= options_.min_quality_confident)
      grid_.MarkVisionConfident(k, u.d > 0 ? Voxel::kConfidentHit : Voxel::kConfidentFree);
    ++(u.d > 0 ? stats.voxels_occupied : stats.voxels_free);
  }
  return stats;
}

bool VisualIntegrator::SignedDistance(const VoxelKey& k, float* d) const {
  const auto it = tsdf_.find(k);
  if (it == tsdf_.end() || !(it->second.weight > 0)) return false;
  *d = it->second.sum / it->second.weight;
  return true;
}

void VisualIntegrator::CountViewsOfOccluded() {
  if (views_.empty()) return;
  const int min_occluded = std::max(1, grid_.options().min_occluding_depth_maps);
  std::vector<std::pair<VoxelKey, int>> counts;
  grid_.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (v.vision_occluded < min_occluded) return;
    const Eigen::Vector3d c = grid_.CenterOf(k);
    int n = 0;
    for (const View& w : views_) {
      const Eigen::Vector3d p = w.camera_from_world * c;
      if (p.z() <= 0 || p.z() > options_.max_depth) continue;
      const int u = static_cast<int>(std::floor(w.fx * p.x() / p.z() + w.cx)),
                r = static_cast<int>(std::floor(w.fy * p.y() / p.z() + w.cy));
      if (u < 0 || u >= w.width || r < 0 || r >= w.height) continue;
      // In view: the map measured a surface in front of the voxel near its line of sight.
      const int st = options_.pixel_stride;
      bool front = false;
      for (int y = std::max(0, r - st); y <= std::min(w.height - 1, r + st) && !front; ++y)
        for (int x = std::max(0, u - st); x <= std::min(w.width - 1, u + st) && !front; ++x) {
          const float rho = w.inverse_depth[static_cast<size_t>(y) * w.width + x];
          front = std::isfinite(rho) && rho > 0 && 1.0 / rho < p.z();
        }
      n += front;
    }
    counts.emplace_back(k, n);
  });
  for (const auto& [k, n] : counts) grid_.SetViewsOfOccluded(k, n);
}

ThinSurfaceStats VisualIntegrator::Finish() {
  ThinSurfaceStats st;
  CountViewsOfOccluded();
  grid_.MarkBehindCandidates(occluding_maps_);
  if (!options_.thin_surface) return st;
  // Both voxels of a 6-neighbour pair whose averaged distances differ in sign hold the surface
  // (one voxel of each pair thins it to holes and loses the one-voxel tolerance's support).
  auto on_surface = [&](const VoxelKey& k, float d) {
    static constexpr int kN[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (const auto& o : kN) {
      float dn = 0;
      if (SignedDistance({k.x + o[0], k.y + o[1], k.z + o[2]}, &dn) && (dn > 0) != (d > 0)) return true;
    }
    return false;
  };
  std::vector<VoxelKey> demote;
  grid_.ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (v.vision_occupied == 0) return;
    ++st.hits;
    float d = 0;
    if (SignedDistance(k, &d) && !on_surface(k, d)) demote.push_back(k);
  });
  for (const auto& k : demote) grid_.FindMutable(k)->vision_log_odds = grid_.options().clamp_min;
  st.demoted = demote.size();
  return st;
}

}  // namespace serdp::fusion
