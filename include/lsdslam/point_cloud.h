#pragma once
// Fused global point cloud: keyframe inverse-depth maps -> world points, filtered by depth
// variance and neighbour support, merged in a voxel grid (inverse-variance weighted mean per
// voxel) so overlapping keyframes yield one surface instead of stacked copies.
#include <filesystem>
#include <vector>

#include "lsdslam/frame.h"
#include "lsdslam/lie.h"

namespace serdp::lsdslam {

struct PointXYZI {
  float x, y, z, intensity;
};
using PointCloud = std::vector<PointXYZI>;

struct CloudOptions {
  float scaled_depth_var_th = -3.f;  // log10 of max depth variance relative to depth^2 (keyframe units)
  float abs_depth_var_th = -1.f;     // log10 of max depth variance in world units
  int min_near_support = 7;          // consistent 8-neighbours required
  float voxel_size = 0.005f;         // world units; 0 = no downsampling
};

struct KeyframeCloudInput {
  const Frame* frame = nullptr;
  const DepthLevels* depth = nullptr;
  Sim3 world_from_kf;
};

PointCloud FuseKeyframeClouds(const std::vector<KeyframeCloudInput>& keyframes, const CloudOptions& options);

// Binary little-endian PLY: `element vertex N` with float x, y, z, intensity.
void WritePly(const std::filesystem::path& path, const PointCloud& cloud);
PointCloud ReadPly(const std::filesystem::path& path);

}  // namespace serdp::lsdslam
