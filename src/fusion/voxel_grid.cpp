#include "fusion/voxel_grid.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace serdp::fusion {

void VoxelGridOptions::Validate() const {
  SERDP_CHECK_ARG(voxel_size > 0 && voxel_size < 1.0, "voxel_size must be in (0, 1) m, got ", voxel_size);
  SERDP_CHECK_ARG(clamp_min < 0 && clamp_max > 0, "log-odds clamp must straddle 0");
  SERDP_CHECK_ARG(occupied_threshold > 0 && occupied_threshold < clamp_max,
                  "occupied_threshold must be in (0, clamp_max)");
  SERDP_CHECK_ARG(sonar_margin_where_occluded >= 0, "sonar_margin_where_occluded must be >= 0, got ",
                  sonar_margin_where_occluded);
  SERDP_CHECK_ARG(sonar_carved_pings >= 0, "sonar_carved_pings must be >= 0");
  SERDP_CHECK_ARG(sonar_weight_where_seen >= 0 && sonar_weight_where_seen <= 1, "sonar_weight_where_seen in [0, 1]");
}

VoxelGrid::VoxelGrid(const VoxelGridOptions& options) : options_(options) { options_.Validate(); }

VoxelKey VoxelGrid::KeyOf(const Eigen::Vector3d& p) const {
  const double s = 1.0 / options_.voxel_size;
  return {static_cast<int32_t>(std::floor(p.x() * s)), static_cast<int32_t>(std::floor(p.y() * s)),
          static_cast<int32_t>(std::floor(p.z() * s))};
}

Eigen::Vector3d VoxelGrid::CenterOf(const VoxelKey& k) const {
  return (Eigen::Vector3d(k.x, k.y, k.z) + Eigen::Vector3d::Constant(0.5)) * options_.voxel_size;
}

static int32_t FloorDiv(int32_t a, int32_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

VoxelKey VoxelGrid::BlockOf(const VoxelKey& k) {
  return {FloorDiv(k.x, kBlockSide), FloorDiv(k.y, kBlockSide), FloorDiv(k.z, kBlockSide)};
}

int VoxelGrid::IndexInBlock(const VoxelKey& k) {
  const int x = k.x - FloorDiv(k.x, kBlockSide) * kBlockSide;
  const int y = k.y - FloorDiv(k.y, kBlockSide) * kBlockSide;
  const int z = k.z - FloorDiv(k.z, kBlockSide) * kBlockSide;
  return (z * kBlockSide + y) * kBlockSide + x;
}

const Voxel* VoxelGrid::Find(const VoxelKey& k) const {
  auto it = blocks_.find(BlockOf(k));
  if (it == blocks_.end()) return nullptr;
  return &(*it->second)[IndexInBlock(k)];
}

Voxel* VoxelGrid::FindMutable(const VoxelKey& k) {
  auto it = blocks_.find(BlockOf(k));
  if (it == blocks_.end()) return nullptr;
  return &(*it->second)[IndexInBlock(k)];
}

Voxel& VoxelGrid::At(const VoxelKey& k) {
  auto& block = blocks_[BlockOf(k)];
  if (!block) block = std::make_unique<Block>();
  return (*block)[IndexInBlock(k)];
}

void VoxelGrid::AddSonar(Voxel& v, float delta) const {
  v.sonar_log_odds = std::clamp(v.sonar_log_odds + delta, options_.clamp_min, options_.clamp_max);
  uint16_t& c = delta > 0 ? v.sonar_occupied : v.sonar_free;
  if (c < UINT16_MAX) ++c;
}

void VoxelGrid::AddVision(Voxel& v, float delta) const {
  v.vision_log_odds = std::clamp(v.vision_log_odds + delta, options_.clamp_min, options_.clamp_max);
  uint8_t& c = delta > 0 ? v.vision_occupied : v.vision_free;
  if (c < UINT8_MAX) ++c;
}

Source VoxelGrid::SourceOf(const Voxel& v) {
  const bool s = v.sonar_occupied > 0, c = v.vision_occupied > 0;
  if (s && c) return Source::kBoth;
  if (s) return Source::kSonar;
  if (c) return Source::kVision;
  return Source::kNone;
}

size_t VoxelGrid::MemoryBytes() const {
  // Block storage plus the hash node (key, pointer, bucket overhead).
  return blocks_.size() * (sizeof(Block) + sizeof(VoxelKey) + 4 * sizeof(void*));
}

void VoxelGrid::ForEach(const std::function<void(const VoxelKey&, const Voxel&)>& f) const {
  for (const auto& [bk, block] : blocks_) {
    for (int z = 0; z < kBlockSide; ++z)
      for (int y = 0; y < kBlockSide; ++y)
        for (int x = 0; x < kBlockSide; ++x) {
          VoxelKey k{bk.x * kBlockSide + x, bk.y * kBlockSide + y, bk.z * kBlockSide + z};
          f(k, (*block)[(z * kBlockSide + y) * kBlockSide + x]);
        }
  }
}

std::vector<VoxelKey> VoxelGrid::OccupiedVoxels() const {
  std::vector<VoxelKey> out;
  ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (IsOccupied(v)) out.push_back(k);
  });
  return out;
}

}  // namespace serdp::fusion
