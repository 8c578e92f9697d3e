#pragma once
// Visual update: a (stereo SLAM keyframe) inverse-depth map with its variance enters the same
// occupancy grid as surface evidence, so where the optics see they resolve the sonar's
// elevation ambiguity; rays carve the water in front of the surface.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <unordered_map>
#include <vector>

#include "fusion/voxel_grid.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::fusion {

struct DepthObservation {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // rectified pinhole
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::vector<float> inverse_depth;           // width * height, <= 0 or non-finite = no depth
  std::vector<float> inverse_depth_variance;  // same size; empty = use VisualOptions::default_variance
  // 0..1: how much to trust the optics now (tracking quality x stereo density); turbidity
  // drives it down, and 0 disables the visual update.
  float quality = 1.0f;
  void Validate() const;
};

struct VisualOptions {
  float log_odds_occupied = 0.85f;
  float log_odds_free = -0.4f;
  int pixel_stride = 2;           // use every n-th pixel in x and y
  double max_depth = 4.0;         // m
  double max_sigma_voxels = 4.0;  // depth std-dev above this many voxels: no update
  double default_variance = 1e-4;
  bool carve_free = true;
  // Voxels from occlusion_start_voxels voxels (and as many sigma) to occlusion_depth behind a surface hit along the
  // camera ray are marked occluded (see Voxel::vision_occluded); 0 = off.
  double occlusion_depth = 0.10;       // m
  double occlusion_start_voxels = 3;   // inside the surface's one-voxel tolerance the sonar confirms it
  float min_quality_occlusion = 0.5f;  // only depth maps this good mark occlusion
  float min_quality_confident = 0.7f;  // ... and count their hits in Voxel::vision_confident
  float min_quality = 0.05f;           // below this the observation is skipped
  // Per-pixel quality from the depth map itself: a pixel whose depth agrees (within
  // local_support_depth) with at least local_support_min other pixels of the
  // (2 local_support_radius + 1)^2 window around it lies on a surface the stereo resolved, and
  // counts at least local_support_quality (hit, ray and occlusion), whatever the frame's
  // quality; isolated depths keep the frame's. In turbid water (1 /m) such pixels are ~100 % on
  // a true surface while the frame's hits as a whole are ~45 %, and at 2.5 /m there are none.
  // 0 = off, the default: the sonar already covers what they see, and as rule-4 anchors they
  // are too sparse (cinderblock -0.2; docs/fusion.md, fifth pass).
  int local_support_min = 0;
  int local_support_radius = 3;
  double local_support_depth = 0.02;  // m
  float local_support_quality = 0.7f;
  // Only the supported pixel's ray takes local_support_quality (its hit and occlusion keep the
  // frame's): its water is trusted, its hit neither anchors rule 4 nor casts acoustic shadows.
  bool local_support_rays_only = false;
  // Thin surface (TSDF-like): every ray also averages its signed distance to the measured
  // surface (in front > 0) over the voxels within the truncation of it; Finish() then keeps a
  // camera hit only where that average crosses zero (a 6-neighbour has the other sign). Hits the averaged surface lies
  // in front of or behind -- the depth noise smear of a floor seen at grazing angles -- stop counting as camera
  // surface.
  bool thin_surface = false;
  double tsdf_truncation_voxels = 3.0;  // truncation = max(this x voxel, tsdf_truncation_sigmas x sigma_z)
  double tsdf_truncation_sigmas = 1.0;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct VisualUpdateStats {
  size_t pixels_used = 0;
  size_t voxels_occupied = 0;
  size_t voxels_free = 0;
  bool skipped = false;
};

struct ThinSurfaceStats {
  size_t hits = 0;     // voxels with camera hits
  size_t demoted = 0;  // of those, not on the averaged surface
};

class VisualIntegrator {
 public:
  VisualIntegrator(VoxelGrid& grid, const VisualOptions& options, const Eigen::AlignedBox3d& bounds);
  VisualUpdateStats Integrate(const DepthObservation& obs);
  // After the last depth map (before the sonar, whose shadows read the camera surfaces):
  // counts, for every camera-occluded voxel, the occlusion-marking depth maps that had it in
  // view (VoxelGrid::SetViewsOfOccluded), and with VisualOptions::thin_surface demotes the
  // camera hits off the averaged surface to water (vision log-odds clamp_min).
  ThinSurfaceStats Finish();
  // The averaged signed distance (m, in front > 0) of a voxel; false when no ray reached it.
  bool SignedDistance(const VoxelKey& k, float* d) const;

 private:
  struct Tsdf {
    float sum = 0, weight = 0;
  };
  struct View {  // an occlusion-marking depth map's camera
    Eigen::Isometry3d camera_from_world;
    double fx, fy, cx, cy;
    int width, height;
    std::vector<float> inverse_depth;
  };
  void CountViewsOfOccluded();
  std::vector<View> views_;
  int occluding_maps_ = 0;  // depth maps fused at quality >= min_quality_occlusion
  VoxelGrid& grid_;
  VisualOptions options_;
  Eigen::AlignedBox3d bounds_;
  std::unordered_map<VoxelKey, Tsdf, VoxelKeyHash> tsdf_;
};

}  // namespace serdp::fusion
