#pragma once
// Outputs of the occupancy model: occupied voxels (with the sensor that saw them), a surface
// mesh, and accuracy metrics against a ground-truth surface.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <filesystem>
#include <functional>
#include <unordered_set>
#include <vector>

#include "fusion/voxel_grid.h"

namespace serdp::fusion {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
};

// Iso-surface of the log-odds field at the grid's occupied threshold (unknown space counts as
// log-odds 0), by marching tetrahedra: each cube of 8 voxel centres is split into 6
// tetrahedra, which has no ambiguous cases and needs no 256-entry table.
Mesh ExtractSurface(const VoxelGrid& grid);

// Binary little-endian PLY: x y z (float), red green blue (uchar: sonar red, vision green,
// both yellow), source (uchar 1 sonar, 2 vision, 3 both), log_odds (float).
void WriteOccupiedPly(const std::filesystem::path& path, const VoxelGrid& grid);
void WriteMeshPly(const std::filesystem::path& path, const Mesh& mesh);
// Diagnostics (serdp_fuse --voxels): one CSV row per voxel with any positive evidence or
// occupied: centre, both sensors' log-odds and counters, the vision flags, the fused log-odds,
// and the shadow counts of `shadows` (ShadowLog; 0 without one).
void WriteVoxelsCsv(const std::filesystem::path& path, const VoxelGrid& grid, const ShadowLog* shadows = nullptr);

using VoxelSet = std::unordered_set<VoxelKey, VoxelKeyHash>;
// k or one of its 26 neighbours is in the set (the "within one voxel" of EvaluateSurface).
bool WithinOneVoxel(const VoxelSet& set, const VoxelKey& k);

struct SurfaceMetrics {
  size_t true_positive = 0;   // occupied voxels within one voxel of the true surface
  size_t false_positive = 0;  // occupied voxels farther from it
  size_t false_negative = 0;  // true-surface voxels with no occupied voxel within one voxel
  double iou = 0;             // TP / (TP + FP + FN)
  double precision = 0, recall = 0;
};

// Compares the grid's occupied voxels inside `region` with the voxels of the true surface
// (given as dense surface samples, e.g. the simulator's scene points).
SurfaceMetrics EvaluateSurface(const VoxelGrid& grid, const std::vector<Eigen::Vector3d>& true_surface,
                               const Eigen::AlignedBox3d& region);

// Mesh against the true surface inside `region`: accuracy = distance of each mesh vertex to the
// nearest true-surface sample (capped at max_distance), completeness = fraction of the true
// samples with a mesh vertex within `tolerance`.
struct MeshMetrics {
  size_t vertices = 0;
  double median_m = 0, p90_m = 0;  // vertex-to-surface distance
  double completeness = 0;
};
MeshMetrics EvaluateMesh(const Mesh& mesh, const std::vector<Eigen::Vector3d>& true_surface,
                         const Eigen::AlignedBox3d& region, double tolerance, double max_distance = 0.05);

// Among truly free voxels (is_free(centre)) inside region, the fraction the model now holds as
// free (log-odds < 0). kSeenFree counts the voxels that at least one update saw as free water
// (in front of a first return, or along a camera ray): "the free space the pings saw".
// kAnyEvidence also counts voxels that only ever lay on the ambiguous arc of a return.
enum class CarveDenominator { kSeenFree, kAnyEvidence };
double CarvedFraction(const VoxelGrid& grid, const std::function<bool(const Eigen::Vector3d&)>& is_free,
                      const Eigen::AlignedBox3d& region, CarveDenominator denominator = CarveDenominator::kSeenFree,
                      size_t* considered = nullptr);

}  // namespace serdp::fusion
