#include "fusion/voxel_grid.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::fusion {

void VoxelGridOptions::Validate() const {
  SERDP_CHECK_ARG(voxel_size > 0 && voxel_size < 1.0, "voxel_size must be in (0, 1) m, got ", voxel_size);
  SERDP_CHECK_ARG(clamp_min < 0 && clamp_max > 0, "log-odds clamp must straddle 0");
  SERDP_CHECK_ARG(occupied_threshold > 0 && occupied_threshold < clamp_max,
                  "occupied_threshold must be in (0, clamp_max)");
  SERDP_CHECK_ARG(sonar_margin_where_occluded >= 0, "sonar_margin_where_occluded must be >= 0, got ",
                  sonar_margin_where_occluded);
  SERDP_CHECK_ARG(sonar_carved_pings >= 0, "sonar_carved_pings must be >= 0");
  SERDP_CHECK_ARG(sonar_decides_below_occluding_depth_maps >= 0,
                  "sonar_decides_below_occluding_depth_maps must be >= 0");
  SERDP_CHECK_ARG(sonar_decides_below_occluded_share >= 0 && sonar_decides_below_occluded_share <= 1 &&
                      sonar_margin_where_few_occluded >= 0,
                  "sonar_decides_below_occluded_share in [0, 1], sonar_margin_where_few_occluded >= 0");
  SERDP_CHECK_ARG(sonar_decides_below_shadow_share >= 0 && sonar_decides_below_shadow_share <= 1,
                  "sonar_decides_below_shadow_share in [0, 1]");
  SERDP_CHECK_ARG(sonar_isolation_radius >= 0 && sonar_isolation_radius < VoxelGrid::kBlockSide,
                  "sonar_isolation_radius must be in [0, ", VoxelGrid::kBlockSide, ") voxels, got ",
                  sonar_isolation_radius);
  SERDP_CHECK_ARG(vision_occluded_log_odds <= 0, "vision_occluded_log_odds must be <= 0");
  SERDP_CHECK_ARG(behind_sonar_shadow_share >= 0 && behind_sonar_shadow_share <= 1 && behind_hit_max_share >= 0 &&
                      behind_hit_max_share <= 1 && behind_min_occluded_share >= 0 && behind_min_occluded_share <= 1 &&
                      behind_lone_shadow_share >= 0 && behind_lone_shadow_share <= 1 &&
                      behind_lone_min_occluded_share >= 0 && behind_lone_min_occluded_share <= 1,
                  "behind_* shares must be in [0, 1]");
  SERDP_CHECK_ARG(sonar_weight_where_seen >= 0 && sonar_weight_where_seen <= 1, "sonar_weight_where_seen in [0, 1]");
  SERDP_CHECK_ARG(
      vision_weak_quality >= 0 && vision_trusted_quality <= 1 && vision_weak_quality <= vision_trusted_quality,
      "vision qualities: 0 <= vision_weak_quality <= vision_trusted_quality <= 1");
}

void VoxelGridOptions::Describe(YamlWriter& y) const {
  y.Field("voxel_size", voxel_size);
  y.Field("clamp_min", clamp_min);
  y.Field("clamp_max", clamp_max);
  y.Field("occupied_threshold", occupied_threshold);
  y.Field("sonar_weight_where_seen", sonar_weight_where_seen);
  y.Field("sonar_carved_pings", sonar_carved_pings);
  y.Field("sonar_margin_where_occluded", sonar_margin_where_occluded);
  y.Field("min_occluding_depth_maps", min_occluding_depth_maps);
  y.Field("sonar_decides_below_occluding_depth_maps", sonar_decides_below_occluding_depth_maps);
  y.Field("sonar_decides_below_occluded_share", sonar_decides_below_occluded_share);
  y.Field("sonar_margin_where_few_occluded", sonar_margin_where_few_occluded);
  y.Field("sonar_decides_below_shadow_share", sonar_decides_below_shadow_share);
  y.Field("sonar_isolation_radius", sonar_isolation_radius);
  y.Field("vision_weak_quality", vision_weak_quality);
  y.Field("vision_trusted_quality", vision_trusted_quality);
  y.Field("vision_occluded_log_odds", vision_occluded_log_odds);
  y.Field("behind_sonar_shadow_share", behind_sonar_shadow_share);
  y.Field("behind_hit_max_share", behind_hit_max_share);
  y.Field("behind_min_occluded_share", behind_min_occluded_share);
  y.Field("behind_lone_shadow_share", behind_lone_shadow_share);
  y.Field("behind_lone_min_occluded_share", behind_lone_min_occluded_share);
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
  return &it->second->voxels[IndexInBlock(k)];
}

Voxel* VoxelGrid::FindMutable(const VoxelKey& k) {
  auto it = blocks_.find(BlockOf(k));
  if (it == blocks_.end()) return nullptr;
  return &it->second->voxels[IndexInBlock(k)];
}

Voxel& VoxelGrid::At(const VoxelKey& k) {
  auto& block = blocks_[BlockOf(k)];
  if (!block) block = std::make_unique<BlockData>();
  return block->voxels[IndexInBlock(k)];
}

void VoxelGrid::MarkVisionConfident(const VoxelKey& k, uint8_t flag) {
  Voxel& v = At(k);
  if ((flag & Voxel::kConfidentHit) && !(v.vision_confident & Voxel::kConfidentHit))
    ++blocks_.find(BlockOf(k))->second->confident_hits;
  v.vision_confident |= flag;
}

float VoxelGrid::VisionWeight(const Voxel& v) const {
  if (!(v.vision_free | v.vision_occupied)) return 0.f;
  const float q = v.VisionQuality(), lo = options_.vision_weak_quality, hi = options_.vision_trusted_quality;
  if (q >= hi) return 1.f;
  if (q <= lo) return 0.f;
  return (q - lo) / (hi - lo);
}

float VoxelGrid::BehindShareNeeded(const Voxel& v) const {
  if (v.vision_occupied == 0 || behind_maps_ <= 0 ||
      static_cast<float>(v.vision_occupied) >
          options_.behind_hit_max_share * static_cast<float>(v.vision_occupied + v.vision_occluded))
    return 0.f;
  const auto occluded = static_cast<float>(v.vision_occluded), maps = static_cast<float>(behind_maps_);
  if (options_.behind_sonar_shadow_share > 0 && occluded >= options_.behind_min_occluded_share * maps)
    return options_.behind_sonar_shadow_share;
  if (options_.behind_lone_shadow_share > 0 && v.vision_occupied == 1 &&
      occluded >= options_.behind_lone_min_occluded_share * maps)
    return options_.behind_lone_shadow_share;
  return 0.f;
}

void VoxelGrid::MarkBehindCandidates(int occluding_depth_maps) {
  behind_.clear();
  behind_maps_ = occluding_depth_maps;
  const bool hits =
      (options_.behind_sonar_shadow_share > 0 || options_.behind_lone_shadow_share > 0) && occluding_depth_maps > 0;
  const bool few = options_.sonar_decides_below_occluded_share > 0 && options_.sonar_decides_below_shadow_share < 1;
  if (!hits && !few) return;
  for (const auto& [bk, block] : blocks_)
    for (int j = 0; j < kBlockVoxels; ++j) {
      const Voxel& v = block->voxels[j];
      const bool hit = hits && BehindShareNeeded(v) > 0;
      const bool hidden = few && v.vision_occupied == 0 && v.vision_occluded >= options_.min_occluding_depth_maps;
      if (!hit && !hidden) continue;
      auto& counts = behind_[bk];
      if (!counts) {
        counts = std::make_unique<std::array<uint16_t, kBlockVoxels>>();
        counts->fill(kNotCandidate);
      }
      (*counts)[j] = 0;
    }
}

uint16_t* VoxelGrid::BehindShadowCounts(const VoxelKey& block_first) {
  const auto it = behind_.find(BlockOf(block_first));
  return it == behind_.end() ? nullptr : it->second->data();
}

bool VoxelGrid::HeardOnlyFromBehind(const VoxelKey& k, const Voxel& v, float share) const {
  const auto it = behind_.find(BlockOf(k));
  if (it == behind_.end()) return false;
  const uint16_t shadowed = (*it->second)[IndexInBlock(k)];
  if (shadowed == kNotCandidate || shadowed == 0) return false;
  return static_cast<float>(shadowed) >= share * static_cast<float>(shadowed + v.sonar_occupied);
}

float VoxelGrid::LogOdds(const VoxelKey& k, const Voxel& v) const {
  const float s = SonarLogOdds(v);
  // The sonar's rules where the cameras did not (or only weakly) observe the voxel.
  auto sonar_alone = [&] {
    if (s <= 0) return s;
    if (v.vision_occluded >= options_.min_occluding_depth_maps) {
      if (v.vision_occluded < options_.sonar_decides_below_occluding_depth_maps) return s;
      if (options_.sonar_decides_below_occluded_share > 0 &&
          static_cast<float>(v.vision_occluded) <
              options_.sonar_decides_below_occluded_share * static_cast<float>(ViewsOfOccluded(k)) &&
          !(options_.sonar_decides_below_shadow_share < 1 &&
            HeardOnlyFromBehind(k, v, options_.sonar_decides_below_shadow_share)))
        return s - options_.sonar_margin_where_few_occluded;
      return s - options_.sonar_margin_where_occluded;
    }
    if (s > options_.occupied_threshold && options_.sonar_isolation_radius > 0 && !VisionSurfaceWithin(k, 1) &&
        VisionSurfaceWithin(k, options_.sonar_isolation_radius))
      return 0.f;
    return s;
  };
  const float w = VisionWeight(v);
  if (w <= 0.f) return sonar_alone();
  if (v.vision_occupied > 0 && !behind_.empty())
    if (const float share = BehindShareNeeded(v); share > 0 && HeardOnlyFromBehind(k, v, share)) return sonar_alone();
  // A voxel the cameras only ever saw as water, at least once in a good depth map, stays
  // theirs; elsewhere the sonar supports them.
  const float cam = v.vision_occupied == 0 && (v.vision_confident & Voxel::kConfidentFree)
                        ? v.vision_log_odds
                        : VisionLogOdds(v) + options_.sonar_weight_where_seen * std::max(0.f, s);
  return w >= 1.f ? cam : w * cam + (1.f - w) * sonar_alone();
}

bool VoxelGrid::VisionSurfaceWithin(const VoxelKey& k, int radius) const {
  // The neighbourhood spans at most two blocks per axis (radius < kBlockSide): look each up once.
  const VoxelKey lo{k.x - radius, k.y - radius, k.z - radius}, hi{k.x + radius, k.y + radius, k.z + radius};
  const VoxelKey blo = BlockOf(lo), bhi = BlockOf(hi);
  for (int bz = blo.z; bz <= bhi.z; ++bz)
    for (int by = blo.y; by <= bhi.y; ++by)
      for (int bx = blo.x; bx <= bhi.x; ++bx) {
        auto it = blocks_.find({bx, by, bz});
        if (it == blocks_.end() || it->second->confident_hits == 0) continue;
        const Block& block = it->second->voxels;
        const int x0 = std::max(lo.x, bx * kBlockSide), x1 = std::min(hi.x, bx * kBlockSide + kBlockSide - 1);
        const int y0 = std::max(lo.y, by * kBlockSide), y1 = std::min(hi.y, by * kBlockSide + kBlockSide - 1);
        const int z0 = std::max(lo.z, bz * kBlockSide), z1 = std::min(hi.z, bz * kBlockSide + kBlockSide - 1);
        for (int z = z0; z <= z1; ++z)
          for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
              const Voxel& n = block[IndexInBlock({x, y, z})];
              if ((n.vision_confident & Voxel::kConfidentHit) && VisionLogOdds(n) > options_.occupied_threshold)
                return true;
            }
      }
  return false;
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

size_t VoxelGrid::BytesPerBlock() {
  // Block storage plus the hash node (key, pointer, bucket overhead).
  return sizeof(BlockData) + sizeof(VoxelKey) + 4 * sizeof(void*);
}

size_t VoxelGrid::MemoryBytes() const {
  // The behind-candidates' side table: one shadow count per voxel of a block that holds any.
  return blocks_.size() * BytesPerBlock() + behind_.size() * (sizeof(std::array<uint16_t, kBlockVoxels>) + 64);
}

void VoxelGrid::ClearSonar() {
  for (auto& [key, counts] : behind_)
    for (uint16_t& c : *counts)
      if (c != kNotCandidate) c = 0;
  for (auto& [key, block] : blocks_)
    for (Voxel& v : block->voxels) {
      v.sonar_log_odds = 0.f;
      v.sonar_occupied = 0;
      v.sonar_free = 0;
    }
}

void VoxelGrid::ForEach(const std::function<void(const VoxelKey&, const Voxel&)>& f) const {
  for (const auto& [bk, block] : blocks_) {
    for (int z = 0; z < kBlockSide; ++z)
      for (int y = 0; y < kBlockSide; ++y)
        for (int x = 0; x < kBlockSide; ++x) {
          VoxelKey k{bk.x * kBlockSide + x, bk.y * kBlockSide + y, bk.z * kBlockSide + z};
          f(k, block->voxels[(z * kBlockSide + y) * kBlockSide + x]);
        }
  }
}

void VoxelGrid::ForEachConfidentSurface(const std::function<bool(const VoxelKey&)>& keep_block,
                                        const std::function<void(const VoxelKey&, const Voxel&)>& f) const {
  for (const auto& [bk, block] : blocks_) {
    if (block->confident_hits == 0 || !keep_block({bk.x * kBlockSide, bk.y * kBlockSide, bk.z * kBlockSide})) continue;
    for (int z = 0; z < kBlockSide; ++z)
      for (int y = 0; y < kBlockSide; ++y)
        for (int x = 0; x < kBlockSide; ++x) {
          const Voxel& v = block->voxels[(z * kBlockSide + y) * kBlockSide + x];
          if ((v.vision_confident & Voxel::kConfidentHit) && VisionLogOdds(v) > options_.occupied_threshold)
            f({bk.x * kBlockSide + x, bk.y * kBlockSide + y, bk.z * kBlockSide + z}, v);
        }
  }
}

std::vector<VoxelKey> VoxelGrid::OccupiedVoxels() const {
  std::vector<VoxelKey> out;
  ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (IsOccupied(k, v)) out.push_back(k);
  });
  return out;
}

std::array<int64_t, 4> VoxelGrid::OccupiedBySource() const {
  std::array<int64_t, 4> n{};
  ForEach([&](const VoxelKey& k, const Voxel& v) {
    if (IsOccupied(k, v)) ++n[static_cast<size_t>(SourceOf(v))];
  });
  return n;
}

}  // namespace serdp::fusion
