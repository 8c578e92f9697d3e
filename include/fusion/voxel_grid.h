#pragma once
// A sparse voxel grid of log-odds occupancy: hashed blocks of 8x8x8 voxels, allocated on first
// update. Each voxel also keeps evidence counts per sensor so outputs can say which sensor saw it.
#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <vector>

namespace serdp {
class YamlWriter;
}

namespace serdp::fusion {

struct VoxelKey {
  int32_t x = 0, y = 0, z = 0;
  bool operator==(const VoxelKey&) const = default;
};

struct VoxelKeyHash {
  size_t operator()(const VoxelKey& k) const {
    // Large primes (Teschner et al. 2003), the usual spatial hash.
    return (static_cast<size_t>(k.x) * 73856093u) ^ (static_cast<size_t>(k.y) * 19349663u) ^
           (static_cast<size_t>(k.z) * 83492791u);
  }
};

// Diagnostics (serdp_fuse --voxels, AcousticIntegrator::SetShadowLog): per voxel, how many pings left it unknown
// because of a shadow. [0]: a return-arc cell behind a nearer camera or sonar surface (no update); [1]: in the fan
// beyond its beam's first return and on no strong bin (behind what the sound met first).
using ShadowLog = std::unordered_map<VoxelKey, std::array<uint16_t, 2>, VoxelKeyHash>;

// Sonar and vision keep separate log-odds: where the cameras have observed a voxel they decide
// (sonar evidence only supports them, weighted by VoxelGridOptions::sonar_weight_where_seen),
// elsewhere the sonar does. The sonar's elevation ambiguity so never outvotes a camera that saw
// the voxel, and with the optics lost the model is the sonar's.
struct Voxel {
  float sonar_log_odds = 0.f;
  float vision_log_odds = 0.f;
  uint16_t sonar_occupied = 0;  // pings whose strong return arc covered this voxel
  uint16_t sonar_free = 0;      // pings that carved it
  // Depth maps are far fewer than pings; these saturate at 255 (they are used as evidence flags).
  uint8_t vision_occupied = 0;  // depth maps that put a surface point in it
  uint8_t vision_free = 0;      // depth-map rays that passed through it
  // Depth maps that saw a surface in front of it (within VisualOptions::occlusion_depth behind
  // the surface along the camera ray) without observing it: the sonar's elevation smear and the
  // object interior lie there.
  uint8_t vision_occluded = 0;
  // What depth maps of good quality (VisualOptions::min_quality_confident) saw here: a
  // surface point (kConfidentHit, the anchors of VoxelGridOptions::sonar_isolation_radius) or
  // a ray passing through (kConfidentFree). Bits 2..7: the highest quality (0..63 for 0..1) of
  // the depth maps that observed the voxel at all (VisionQuality).
  uint8_t vision_confident = 0;
  static constexpr uint8_t kConfidentHit = 1, kConfidentFree = 2;
  static constexpr int kQualityShift = 2, kQualitySteps = 63;
  float VisionQuality() const { return static_cast<float>(vision_confident >> kQualityShift) / kQualitySteps; }
};

enum class Source : uint8_t { kNone = 0, kSonar = 1, kVision = 2, kBoth = 3 };

struct VoxelGridOptions {
  double voxel_size = 0.01;  // metres (5-10 mm suit a ~1 m object)
  float clamp_min = -2.0f;   // log-odds clamping keeps the map responsive to change
  float clamp_max = 3.5f;
  float occupied_threshold = 0.4f;        // log-odds above which a voxel counts as occupied
  float sonar_weight_where_seen = 0.25f;  // sonar log-odds weight where vision has evidence
  // Space carving (Guerneve's min filter): a voxel that at least this many pings saw as free
  // water counts as free for the sonar (log-odds at most -occupied_threshold), whatever the
  // ambiguous return arcs through it added, in any order. 0 = off (plain log-odds sum).
  int sonar_carved_pings = 2;
  // Sonar-only evidence in a voxel the cameras never observed but saw a surface in front of
  // (occluded by at least min_occluding_depth_maps depth maps) must exceed occupied_threshold
  // by this much: there the sonar's arcs smear the front surface backwards (the cameras resolve
  // its elevation) and fill the object interior. The default (> clamp_max - threshold) means
  // the sonar alone never makes an occluded voxel occupied.
  float sonar_margin_where_occluded = 4.0f;
  int min_occluding_depth_maps = 2;
  // ... but a voxel fewer depth maps than this saw occluded is taken for a face they saw only
  // the front of (a cinderblock's holes and far walls): there the sonar decides alone (no
  // margin, no isolation rule). 0 = off, the default: 15 gives the cinderblock +0.04 (SLAM
  // orbit) and +0.08 (half orbit) but costs the UXO 0.01-0.08, whose inside and underside lie
  // behind few maps in some runs and many in others (docs/fusion.md, issue 20).
  int sonar_decides_below_occluding_depth_maps = 0;
  // The same, relative: a voxel that fewer than this share of the depth maps with a surface in
  // front of it near its line of sight (VisualIntegrator::Finish, SetViewsOfOccluded) saw
  // occluded is taken for a face the cameras saw only the front of (a concavity, a far wall:
  // occluded from some viewpoints), not an object's inside (behind its front surface from
  // every viewpoint). There the sonar decides, its log-odds lowered by
  // sonar_margin_where_few_occluded (its false voxels there are weak arcs near the floor).
  // 0 = off. Alone it gives the cinderblock +0.05 with SLAM keyframe maps, but with the noisier
  // stereo measurement few maps mark the UXO's inside occluded and it fills (UXO -0.05 / -0.13;
  // docs/fusion.md, fifth and seventh passes), hence the shadow check below.
  float sonar_decides_below_occluded_share = 0.6f;
  float sonar_margin_where_few_occluded = 0.15f;
  // ... only where fewer than this share of the pings whose return arcs covered the voxel reached
  // it from behind a nearer surface (an object's inside is heard from behind, a hidden wall is lit
  // from some side). 1 = no such check; 0.3 keeps every UXO within 0.005 of the share off.
  float sonar_decides_below_shadow_share = 0.3f;
  // Sonar-only evidence in a voxel the cameras never observed is dropped when a confident
  // camera surface (Voxel::vision_confident, vision log-odds above the threshold) lies within
  // this many voxels but none within one voxel: where the cameras mapped the surroundings, a
  // surface they missed joins one they saw, and the sonar's arcs through the surfaces they saw
  // leave ghosts a few voxels off them. Farther from every camera surface the sonar decides
  // alone. 0 = off.
  int sonar_isolation_radius = 4;
  // Never worse than the better sensor: where the best depth map that observed a voxel had a
  // quality (turbidity, stereo density, tracking health) below vision_trusted_quality, the
  // cameras' rules blend into the sonar-only ones, linearly down to vision_weak_quality, where
  // the sonar alone decides. Weak stereo is mostly wrong (turbidity 1 /m: vision IoU 0.08).
  float vision_weak_quality = 0.6f;
  float vision_trusted_quality = 0.7f;
  // Cameras that disagree: each depth map that saw a hit voxel from behind a nearer surface
  // (Voxel::vision_occluded) adds this to its vision log-odds. Depth noise on the floor, seen
  // at grazing angles, leaves hits below it that no ray carves and the other maps see occluded
  // (demo orbit, whole scene: vision 0.718 -> 0.796 with -0.1), but so are the walls of a
  // cinderblock's holes (cinderblock -0.07). 0 = off, the default.
  float vision_occluded_log_odds = 0.0f;
  // Camera hits the sonar hears only from behind ("Issue 20, seventh pass"): a hit voxel few of
  // the depth maps that saw it put a surface in (hits <= behind_hit_max_share x (hits +
  // occluded)), behind a surface in at least behind_min_occluded_share of the occlusion-marking
  // depth maps, and behind a nearer surface along the sonar's ray in at least this share of the
  // pings whose return arc covered it (the shadowed arc cells over those plus the lit ones) is
  // depth noise behind a surface: the cameras' say is dropped there and the sonar's rules decide
  // (with the occlusion margin: not occupied). 0 = off.
  float behind_sonar_shadow_share = 0.3f;
  float behind_hit_max_share = 0.2f;
  float behind_min_occluded_share = 0.7f;
  // Lone camera hits ("Issue 20, eighth pass"): a hit voxel that a single depth map put a surface
  // in, with the hit share above, behind a surface in at least behind_lone_min_occluded_share of
  // the occlusion-marking depth maps and heard from behind in at least this share of its pings,
  // is dropped the same way. The floor's depth noise 1-4 cm under it on a half orbit, whose few
  // maps leave it short of behind_min_occluded_share; the stricter sonar share keeps the
  // surfaces the cameras hit once that are lit from some side. 0 = off.
  float behind_lone_shadow_share = 0.6f;
  float behind_lone_min_occluded_share = 0.3f;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

class VoxelGrid {
 public:
  static constexpr int kBlockSide = 8;
  static constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;
  using Block = std::array<Voxel, kBlockVoxels>;

  explicit VoxelGrid(const VoxelGridOptions& options = {});

  const VoxelGridOptions& options() const { return options_; }
  double voxel_size() const { return options_.voxel_size; }

  VoxelKey KeyOf(const Eigen::Vector3d& p_world) const;
  Eigen::Vector3d CenterOf(const VoxelKey& k) const;

  // nullptr when the voxel's block was never allocated (unknown space).
  const Voxel* Find(const VoxelKey& k) const;
  // Allocates the block if needed. Not thread-safe; see AllocateBlocks + FindMutable.
  Voxel& At(const VoxelKey& k);
  Voxel* FindMutable(const VoxelKey& k);
  // Apply a log-odds change with clamping (and count the evidence).
  void AddSonar(Voxel& v, float delta) const;
  void AddVision(Voxel& v, float delta) const;
  // Sets Voxel::kConfidentHit or kConfidentFree on the voxel k (allocated).
  void MarkVisionConfident(const VoxelKey& k, uint8_t flag);
  // Records that a depth map of this quality (0..1) observed v (Voxel::VisionQuality).
  static void NoteVisionQuality(Voxel& v, float quality) {
    const int q = std::clamp(static_cast<int>(quality * Voxel::kQualitySteps + 0.5f), 0, int{Voxel::kQualitySteps});
    if (q > (v.vision_confident >> Voxel::kQualityShift))
      v.vision_confident = static_cast<uint8_t>((v.vision_confident & 3) | (q << Voxel::kQualityShift));
  }
  static void AddVisionOccluded(Voxel& v) {
    if (v.vision_occluded < UINT8_MAX) ++v.vision_occluded;
  }
  // How many occlusion-marking depth maps had voxel k in view (the denominator of
  // VoxelGridOptions::sonar_decides_below_occluded_share); set for occluded voxels only.
  void SetViewsOfOccluded(const VoxelKey& k, int n) {
    views_of_occluded_[k] = static_cast<uint8_t>(std::min(n, int{UINT8_MAX}));
  }
  int ViewsOfOccluded(const VoxelKey& k) const {
    const auto it = views_of_occluded_.find(k);
    return it == views_of_occluded_.end() ? 0 : it->second;
  }
  // behind_sonar_shadow_share: marks the hit voxels that qualify on the cameras' counts, given
  // how many occlusion-marking depth maps were fused (VisualIntegrator::Finish), and counts, per
  // ping, those a return arc reached only from behind a nearer surface (AcousticIntegrator).
  void MarkBehindCandidates(int occluding_depth_maps);
  // The shadow counts of the candidates of block `block_first` (key of its first voxel), in the
  // block's voxel order, kNotCandidate elsewhere; nullptr when the block holds none.
  static constexpr uint16_t kNotCandidate = UINT16_MAX;
  uint16_t* BehindShadowCounts(const VoxelKey& block_first);
  bool HasBehindCandidates() const { return !behind_.empty(); }
  // The cameras' log-odds of a voxel, with the occlusions of its hits applied.
  float VisionLogOdds(const Voxel& v) const {
    return v.vision_occupied > 0 ? v.vision_log_odds + options_.vision_occluded_log_odds * v.vision_occluded
                                 : v.vision_log_odds;
  }
  // The sonar's log-odds of a voxel, with the carving count applied.
  float SonarLogOdds(const Voxel& v) const {
    return options_.sonar_carved_pings > 0 && v.sonar_free >= options_.sonar_carved_pings
               ? std::min(v.sonar_log_odds, -options_.occupied_threshold)
               : v.sonar_log_odds;
  }
  // The fused log-odds of voxel k (see Voxel); v = *Find(k). Looks at k's neighbourhood only
  // for sonar-only evidence the cameras never observed (sonar_isolation_radius).
  float LogOdds(const VoxelKey& k, const Voxel& v) const;
  // The cameras' weight in LogOdds (0..1) from the voxel's VisionQuality; 0 when unobserved.
  float VisionWeight(const Voxel& v) const;
  bool IsOccupied(const VoxelKey& k, const Voxel& v) const { return LogOdds(k, v) > options_.occupied_threshold; }
  // A confident camera surface (Voxel::vision_confident, vision log-odds above the threshold)
  // within `radius` voxels (Chebyshev) of k.
  bool VisionSurfaceWithin(const VoxelKey& k, int radius) const;
  static Source SourceOf(const Voxel& v);

  size_t num_blocks() const { return blocks_.size(); }
  size_t MemoryBytes() const;     // blocks and side tables
  static size_t BytesPerBlock();  // what MemoryBytes counts for one allocated block

  // Calls f(key, voxel) for every confident camera surface voxel (Voxel::kConfidentHit, vision
  // log-odds above the threshold), visiting only the blocks that hold one and that
  // keep_block(key of the block's first voxel) accepts.
  void ForEachConfidentSurface(const std::function<bool(const VoxelKey&)>& keep_block,
                               const std::function<void(const VoxelKey&, const Voxel&)>& f) const;
  // Forgets the sonar's evidence (log-odds and ping counts), keeping the cameras' and the blocks.
  void ClearSonar();
  // Calls f(key, voxel) for every voxel of every allocated block.
  void ForEach(const std::function<void(const VoxelKey&, const Voxel&)>& f) const;
  std::vector<VoxelKey> OccupiedVoxels() const;
  // Occupied voxels counted by SourceOf (index: Source); element 0 (kNone) stays 0.
  std::array<int64_t, 4> OccupiedBySource() const;

 private:
  static VoxelKey BlockOf(const VoxelKey& k);
  static int IndexInBlock(const VoxelKey& k);

  // A candidate of MarkBehindCandidates whose shadowed pings are at least `share` of those plus its lit ones.
  bool HeardOnlyFromBehind(const VoxelKey& k, const Voxel& v, float share) const;

  VoxelGridOptions options_;
  std::unordered_map<VoxelKey, uint8_t, VoxelKeyHash> views_of_occluded_;
  std::unordered_map<VoxelKey, std::unique_ptr<std::array<uint16_t, kBlockVoxels>>, VoxelKeyHash> behind_;
  int behind_maps_ = 0;  // occlusion-marking depth maps (MarkBehindCandidates)
  // Which camera-hit rule a voxel qualifies for on the cameras' counts: the sonar share it needs
  // (behind_sonar_shadow_share or behind_lone_shadow_share), 0 for none.
  float BehindShareNeeded(const Voxel& v) const;
  struct BlockData {
    Block voxels;
    int32_t confident_hits = 0;  // voxels with Voxel::kConfidentHit: most blocks have none
  };
  std::unordered_map<VoxelKey, std::unique_ptr<BlockData>, VoxelKeyHash> blocks_;
};

}  // namespace serdp::fusion
