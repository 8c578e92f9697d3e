#include "fusion/sonar_fusion.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"
#include "core/sonar_geometry.h"
#include "core/yaml.h"

namespace serdp::fusion {

namespace {
// The image's own checks and what the occupancy update needs beyond them.
void CheckPing(const oculus::SonarImage& img) {
  img.Validate();
  SERDP_CHECK_ARG(img.n_ranges > 1 && img.n_beams > 1, "sonar image needs at least 2 ranges and 2 beams");
  SERDP_CHECK_ARG(img.elevation_aperture > 0 && img.elevation_aperture < M_PI, "sonar elevation aperture out of range");
}
}  // namespace

void AcousticOptions::Validate() const {
  SERDP_CHECK_ARG(min_range >= 0, "min_range must be >= 0");
  SERDP_CHECK_ARG(log_odds_free < 0, "log_odds_free must be negative");
  SERDP_CHECK_ARG(log_odds_occupied > 0, "log_odds_occupied must be positive");
  SERDP_CHECK_ARG(cfar_train > 0 && cfar_guard >= 0, "CFAR window sizes must be positive");
  SERDP_CHECK_ARG(min_run_bins >= 1, "min_run_bins must be >= 1");
  SERDP_CHECK_ARG(support_passes == 0 || support_passes == 1, "support_passes must be 0 or 1");
  SERDP_CHECK_ARG(support_gain >= 0 && support_camera_hit > 0 && support_camera_water >= 0 && support_max_share >= 1,
                  "support weights out of range");
  SERDP_CHECK_ARG(carve_aperture_fraction > 0 && carve_aperture_fraction <= 1, "carve_aperture_fraction in (0, 1]");
  SERDP_CHECK_ARG(known_free_pings >= 0, "known_free_pings must be >= 0");
  SERDP_CHECK_ARG(max_arc_boost >= 1, "max_arc_boost must be >= 1");
  SERDP_CHECK_ARG(arc_beam_window >= 0, "arc_beam_window must be >= 0");
  SERDP_CHECK_ARG(shadow_elevation_bins >= 1 && shadow_elevation_bins <= 1024, "shadow_elevation_bins in [1, 1024]");
  SERDP_CHECK_ARG(shadow_margin_voxels >= 0 && self_shadow_margin_voxels >= 0, "shadow margins must be >= 0");
  SERDP_CHECK_ARG(echo_plane_gap_bins >= 0 && echo_plane_min_span_voxels >= 0 && echo_plane_tolerance_voxels > 0 &&
                      echo_plane_off_weight >= 0 && echo_plane_off_weight <= 1,
                  "echo plane options out of range");
}

void AcousticOptions::Describe(YamlWriter& y) const {
  y.Field("min_range", min_range);
  y.Field("log_odds_free", log_odds_free);
  y.Field("log_odds_occupied", log_odds_occupied);
  y.Field("floor_sigma", floor_sigma);
  y.Field("cfar_train", cfar_train);
  y.Field("cfar_guard", cfar_guard);
  y.Field("cfar_scale", cfar_scale);
  y.Field("min_run_bins", min_run_bins);
  y.Field("carve_aperture_fraction", carve_aperture_fraction);
  y.Field("free_margin_voxels", free_margin_voxels);
  y.Field("known_free_pings", known_free_pings);
  y.Field("known_free_log_odds", known_free_log_odds);
  y.Field("max_arc_boost", max_arc_boost);
  y.Field("arc_beam_window", arc_beam_window);
  y.Field("shadow_from_vision", shadow_from_vision);
  y.Field("shadow_elevation_bins", shadow_elevation_bins);
  y.Field("shadow_margin_voxels", shadow_margin_voxels);
  y.Field("shadow_from_sonar", shadow_from_sonar);
  y.Field("self_shadow_log_odds", self_shadow_log_odds);
  y.Field("self_shadow_margin_voxels", self_shadow_margin_voxels);
  y.Field("support_passes", support_passes);
  y.Field("support_gain", support_gain);
  y.Field("support_camera_hit", support_camera_hit);
  y.Field("support_camera_water", support_camera_water);
  y.Field("support_max_share", support_max_share);
  y.Field("echo_plane", echo_plane);
  y.Field("echo_plane_gap_bins", echo_plane_gap_bins);
  y.Field("echo_plane_min_span_voxels", echo_plane_min_span_voxels);
  y.Field("echo_plane_tolerance_voxels", echo_plane_tolerance_voxels);
  y.Field("echo_plane_off_weight", echo_plane_off_weight);
  y.Field("parallel", parallel);
}

std::vector<StrongestReturn> StrongestReturns(const oculus::SonarImage& img, const BeamDetections& det,
                                              const AcousticOptions& opt, int beam_stride) {
  std::vector<StrongestReturn> out;
  const int r0 = std::max(1, static_cast<int>(std::ceil(opt.min_range / img.range_resolution)));
  for (int b = 0; b < img.n_beams; b += std::max(1, beam_stride)) {
    int best = -1;
    float best_v = det.threshold;
    for (int r = r0; r < img.n_ranges; ++r)
      if (img.at(r, b) > best_v) best_v = img.at(best = r, b);
    if (best >= 0) out.push_back({b, (best + 0.5) * img.range_resolution});
  }
  return out;
}

BeamDetections DetectReturns(const oculus::SonarImage& img, const AcousticOptions& opt) {
  CheckPing(img);
  BeamDetections det;
  const size_t n = img.intensity.size();
  // Robust noise floor from a strided subsample. Returns can fill a large part of a tank
  // ping (the real M1200d test ping is ~40 % echo), so the median is not the floor: take the
  // lower quartile as the floor and the spread of the lower half about it as the noise scale.
  std::vector<float> sample;
  const size_t stride = std::max<size_t>(1, n / 50000);
  for (size_t i = 0; i < n; i += stride) sample.push_back(img.intensity[i]);
  std::sort(sample.begin(), sample.end());
  const float floor = sample[sample.size() / 4];
  std::vector<float> dev;
  dev.reserve(sample.size() / 2 + 1);
  for (size_t i = 0; i <= sample.size() / 2; ++i) dev.push_back(std::abs(sample[i] - floor));
  auto mid = dev.begin() + static_cast<std::ptrdiff_t>(dev.size() / 2);
  std::nth_element(dev.begin(), mid, dev.end());
  const float mad = std::max(*mid, 1e-6f * std::max(1.0f, std::abs(floor)));
  det.noise_floor = floor;
  det.threshold = floor + static_cast<float>(opt.floor_sigma * 1.4826) * mad;

  det.strong.assign(n, 0);
  det.first_return.assign(img.n_beams, -1);
  const int min_bin = static_cast<int>(std::ceil(opt.min_range / img.range_resolution));
  auto beam_task = [&](int b) {
    // Running sum for the leading CFAR window.
    for (int r = std::max(min_bin, 0); r < img.n_ranges; ++r) {
      const float v = img.at(r, b);
      bool strong = v > det.threshold;
      if (!strong) {
        const int hi = r - opt.cfar_guard - 1;
        const int lo = hi - opt.cfar_train + 1;
        if (lo >= 0 && v > floor) {
          double sum = 0;
          for (int k = lo; k <= hi; ++k) sum += img.at(k, b);
          const double mean = sum / opt.cfar_train;
          strong = v > opt.cfar_scale * std::max(mean, static_cast<double>(mad));
        }
      }
      if (strong) det.strong[static_cast<size_t>(r) * img.n_beams + b] = 1;
    }
    // A surface's echo spans several bins (the pulse); speckle on the noise floor exceeds the
    // threshold in isolated bins, often in front of the surface, where a false first return stops
    // the ping's carving. Runs shorter than min_run_bins are not returns.
    auto at = [&](int r) -> uint8_t& { return det.strong[static_cast<size_t>(r) * img.n_beams + b]; };
    for (int r = std::max(min_bin, 0); r < img.n_ranges;) {
      if (!at(r)) {
        ++r;
        continue;
      }
      int e = r;
      while (e < img.n_ranges && at(e)) ++e;
      if (e - r < opt.min_run_bins) {
        for (int k = r; k < e; ++k) at(k) = 0;
      } else if (det.first_return[b] < 0) {
        det.first_return[b] = r;
      }
      r = e;
    }
  };
  if (opt.parallel) {
    tbb::parallel_for(0, img.n_beams, beam_task);
  } else {
    for (int b = 0; b < img.n_beams; ++b) beam_task(b);
  }
  return det;
}

SonarSupport::SonarSupport(const VoxelGrid& grid) {
  constexpr int B = VoxelGrid::kBlockSide;
  grid.ForEach([&](const VoxelKey& k, const Voxel& v) {
    const VoxelKey bk{k.x - ((k.x % B) + B) % B, k.y - ((k.y % B) + B) % B, k.z - ((k.z % B) + B) % B};
    auto& b = blocks_[bk];
    if (!b) b = std::make_unique<std::array<float, VoxelGrid::kBlockVoxels>>();
    (*b)[static_cast<size_t>(((k.z - bk.z) * B + (k.y - bk.y)) * B + (k.x - bk.x))] = grid.SonarLogOdds(v);
  });
}

const float* SonarSupport::Block(const VoxelKey& block_key) const {
  auto it = blocks_.find(block_key);
  return it == blocks_.end() ? nullptr : it->second->data();
}

AcousticIntegrator::AcousticIntegrator(VoxelGrid& grid, const AcousticOptions& options,
                                       const Eigen::AlignedBox3d& bounds)
    : grid_(grid), options_(options), bounds_(bounds) {
  options_.Validate();
  SERDP_CHECK_ARG(!bounds.isEmpty(), "working volume bounds are empty");
}

namespace {

// Beam of a direction given by sin(bearing) = x / hypot(x, z): a table over sin space (the
// Oculus spaces its beams about uniformly in sin), each entry the beam whose angular cell
// (midpoints to its neighbours) holds that bearing. No trigonometry per voxel.
class BeamLookup {
 public:
  explicit BeamLookup(const std::vector<double>& bearings) {
    const size_t n = bearings.size();
    const double lo = bearings.front() - 0.5 * (bearings[1] - bearings[0]);
    const double hi = bearings.back() + 0.5 * (bearings[n - 1] - bearings[n - 2]);
    s_lo_ = std::sin(std::max(lo, -M_PI / 2));
    s_hi_ = std::sin(std::min(hi, M_PI / 2));
    table_.resize(16384);
    scale_ = static_cast<double>(table_.size()) / (s_hi_ - s_lo_);
    size_t b = 0;
    for (size_t i = 0; i < table_.size(); ++i) {
      const double th = std::asin(s_lo_ + (static_cast<double>(i) + 0.5) / scale_);
      while (b + 1 < n && 0.5 * (bearings[b] + bearings[b + 1]) < th) ++b;
      table_[i] = static_cast<int>(b);
    }
  }
  // -1 outside the fan.
  int operator()(double sin_bearing) const {
    if (sin_bearing < s_lo_ || sin_bearing >= s_hi_) return -1;
    const auto i = static_cast<size_t>((sin_bearing - s_lo_) * scale_);
    return table_[std::min(i, table_.size() - 1)];
  }

 private:
  double s_lo_ = 0, s_hi_ = 0, scale_ = 1;
  std::vector<int> table_;
};

}  // namespace

PingUpdateStats AcousticIntegrator::Integrate(const oculus::SonarImage& img,
                                              const Eigen::Isometry3d& world_from_sonar) {
  const BeamDetections det = DetectReturns(img, options_);
  PingUpdateStats stats;
  stats.noise_floor = det.noise_floor;
  stats.threshold = det.threshold;
  for (int fr : det.first_return) stats.beams_with_return += fr >= 0;

  const double vs = grid_.voxel_size();
  const double max_range = img.MaxRange();
  const double half_ap = 0.5 * img.elevation_aperture;
  const double tan2_ap = std::pow(std::tan(half_ap), 2);
  const double tan2_carve = std::pow(std::tan(half_ap * options_.carve_aperture_fraction), 2);
  const int range_halfwidth = std::max(0, static_cast<int>(std::ceil(0.5 * vs / img.range_resolution)));
  const int margin_bins = static_cast<int>(std::ceil(options_.free_margin_voxels * vs / img.range_resolution));
  const BeamLookup beam_of(img.bearings);
  const double min_r2 = options_.min_range * options_.min_range, max_r2 = max_range * max_range;
  const double inv_res = 1.0 / img.range_resolution;
  // Occupied increment of one arc cell, per range bin (arc length r * aperture in voxels).
  std::vector<float> occ_delta(img.n_ranges);
  for (int r = 0; r < img.n_ranges; ++r)
    occ_delta[r] = static_cast<float>(options_.log_odds_occupied /
                                      std::max(1.0, r * img.range_resolution * img.elevation_aperture / vs));

  // Axis-aligned box of the fan in the world, clipped to the working volume.
  Eigen::AlignedBox3d fan;
  fan.extend(world_from_sonar.translation());
  const double b0 = img.bearings.front(), b1 = img.bearings.back();
  for (int i = 0; i <= 8; ++i)
    for (double e : {-half_ap, 0.0, half_ap}) {
      const double b = b0 + (b1 - b0) * i / 8.0;
      fan.extend(world_from_sonar * SonarPolarToCartesian({max_range, b, e}));
    }
  fan.min() -= Eigen::Vector3d::Constant(2 * vs);
  fan.max() += Eigen::Vector3d::Constant(2 * vs);
  const Eigen::AlignedBox3d box = fan.intersection(bounds_);
  if (box.isEmpty()) return stats;

  const VoxelKey kmin = grid_.KeyOf(box.min()), kmax = grid_.KeyOf(box.max());
  constexpr int B = VoxelGrid::kBlockSide;
  auto fdiv = [](int a) { return a >= 0 ? a / B : -((-a + B - 1) / B); };
  const int bx0 = fdiv(kmin.x), by0 = fdiv(kmin.y), bz0 = fdiv(kmin.z);
  const int nbx = fdiv(kmax.x) - bx0 + 1, nby = fdiv(kmax.y) - by0 + 1, nbz = fdiv(kmax.z) - bz0 + 1;

  const Eigen::Isometry3d sonar_from_world = world_from_sonar.inverse();
  const Eigen::Matrix3d Rsw = sonar_from_world.linear();
  const Eigen::Vector3d step_x = Rsw.col(0) * vs, step_y = Rsw.col(1) * vs, step_z = Rsw.col(2) * vs;
  // Echo plane (AcousticOptions::echo_plane): per (bin, beam) of each beam's first run, the
  // predicted y / h (the voxel's tan of elevation as classify computes it) of the plane that
  // enters the fan at the lower edge at the first return and leaves it at the upper edge at the
  // run's end; NaN elsewhere. Edge points in the beam's (h, y) plane: rho (cos a, +-sin a).
  const bool echo = options_.echo_plane;
  std::vector<float> echo_tan;
  if (echo) {
    echo_tan.assign(static_cast<size_t>(img.n_ranges) * img.n_beams, std::numeric_limits<float>::quiet_NaN());
    const double s_low = (Rsw * Eigen::Vector3d(0, 0, -1)).y() >= 0 ? 1.0 : -1.0;  // +y down: lower edge y > 0
    const double ca = std::cos(half_ap), sa = std::sin(half_ap);
    for (int b = 0; b < img.n_beams; ++b) {
      const int r0 = det.first_return[b];
      if (r0 < 0) continue;
      int r1 = r0;
      for (int r = r0 + 1, gap = 0; r < img.n_ranges; ++r) {
        if (det.strong[static_cast<size_t>(r) * img.n_beams + b]) {
          r1 = r;
          gap = 0;
        } else if (++gap > options_.echo_plane_gap_bins) {
          break;
        }
      }
      if ((r1 - r0) * img.range_resolution < options_.echo_plane_min_span_voxels * vs) continue;
      const double rho0 = (r0 + 0.5) * img.range_resolution, rho1 = (r1 + 0.5) * img.range_resolution;
      const Eigen::Vector2d p0(rho0 * ca, s_low * rho0 * sa), d = Eigen::Vector2d(rho1 * ca, -s_low * rho1 * sa) - p0;
      const double dd = d.squaredNorm(), pd = p0.dot(d);
      if (pd < 0 || dd <= 0) continue;  // the range would shrink along the plane: not one surface
      for (int r = r0; r <= r1; ++r) {
        const double rho = (r + 0.5) * img.range_resolution;
        const double disc = pd * pd - dd * (rho0 * rho0 - rho * rho);
        const double t = std::clamp((-pd + std::sqrt(std::max(0.0, disc))) / dd, 0.0, 1.0);
        const Eigen::Vector2d q = p0 + t * d;
        echo_tan[static_cast<size_t>(r) * img.n_beams + b] = static_cast<float>(q.y() / q.x());
      }
    }
  }
  const double block_radius = 0.5 * std::sqrt(3.0) * B * vs;
  const double sin_half_ap = std::sin(half_ap);
  // Cheap bounding-sphere cull of a block (key of its first voxel) against the fan.
  auto block_in_fan = [&](const VoxelKey& bk, double min_range) {
    const Eigen::Vector3d c = sonar_from_world * (grid_.CenterOf(bk) + Eigen::Vector3d::Constant((B - 1) * 0.5 * vs));
    const double r = c.norm();
    if (r - block_radius > max_range || r + block_radius < min_range) return false;
    if (r > block_radius && std::abs(c.y()) - block_radius > sin_half_ap * r + block_radius) return false;
    return !(r > block_radius && c.z() + block_radius < 0);
  };

  // Shadow map of this ping: per (beam, elevation bin) the range of the nearest confident
  // camera surface (tan(elevation) binned over the aperture).
  const int ne = options_.shadow_elevation_bins;
  const double tan_half_ap = std::tan(half_ap);
  auto elevation_bin = [&](double tan_e) {
    return std::clamp(static_cast<int>((tan_e / tan_half_ap + 1.0) * 0.5 * ne), 0, ne - 1);
  };
  // Each entry is the range beyond which the direction is in shadow: the surface's range plus
  // its margin (camera surfaces shadow_margin_voxels, the sonar's own self_shadow_margin_voxels).
  std::vector<float> shadow;
  const double shadow_margin = options_.shadow_margin_voxels * vs;
  const auto self_margin = static_cast<float>(options_.self_shadow_margin_voxels * vs);
  if (options_.shadow_from_vision) {
    // Surfaces nearer than min_range cast shadows too.
    auto keep = [&](const VoxelKey& bk) { return block_in_fan(bk, 0.0); };
    grid_.ForEachConfidentSurface(keep, [&](const VoxelKey& k, const Voxel&) {
      const Eigen::Vector3d p = sonar_from_world * grid_.CenterOf(k);
      const double r2 = p.squaredNorm();
      if (p.z() <= 0 || r2 > max_r2) return;
      const double h = std::sqrt(p.x() * p.x() + p.z() * p.z());
      const double tan_e = p.y() / h;
      if (std::abs(tan_e) > 1.1 * tan_half_ap) return;
      const int beam = beam_of(p.x() / h);
      if (beam < 0) return;
      if (shadow.empty()) shadow.assign(static_cast<size_t>(img.n_beams) * ne, std::numeric_limits<float>::max());
      float& s = shadow[static_cast<size_t>(beam) * ne + elevation_bin(tan_e)];
      s = std::min(s, static_cast<float>(std::sqrt(r2) + shadow_margin));
    });
  }
  // The sonar's own surfaces cast shadows too (shadow_from_sonar): voxels the sonar already
  // holds as occupied, found while classifying this ping's fan (pass 1), merged into the map
  // before the arcs are resolved (pass 1b).
  const bool self_shadow = options_.shadow_from_sonar;
  if (self_shadow && shadow.empty())
    shadow.assign(static_cast<size_t>(img.n_beams) * ne, std::numeric_limits<float>::max());
  const float self_threshold = options_.self_shadow_log_odds;
  auto shadowed = [&](int beam, int eb, double r) {
    if (shadow.empty()) return false;
    float nearest = std::numeric_limits<float>::max();
    for (int b = std::max(0, beam - 1); b <= std::min(img.n_beams - 1, beam + 1); ++b)
      nearest = std::min(nearest, shadow[static_cast<size_t>(b) * ne + eb]);
    return nearest < r;
  };

  // Serial: keep the blocks the fan can touch (cheap bounding-sphere cull), with any storage
  // they already have. Parallel: classify each voxel once for this ping.
  std::vector<VoxelKey> block_keys;
  std::vector<Voxel*> block_first;
  for (int z = 0; z < nbz; ++z)
    for (int y = 0; y < nby; ++y)
      for (int x = 0; x < nbx; ++x) {
        const VoxelKey bk{(bx0 + x) * B, (by0 + y) * B, (bz0 + z) * B};
        if (!block_in_fan(bk, options_.min_range)) continue;
        block_keys.push_back(bk);
        block_first.push_back(grid_.FindMutable(bk));
      }
  const size_t nblocks = block_keys.size();
  // Pass 1 classifies each voxel once for this ping: free, or a cell of a return arc (range bin
  // x beam), noting whether it is already known free; arc cells are counted per (bin, beam).
  // Pass 2 applies the updates, spreading each arc's increment over its unresolved cells.
  // kOnPlaneBit: an arc cell within the echo plane's tolerance of its bin's predicted elevation.
  constexpr int32_t kNone = -1, kFree = -2, kBehind = -3, kKnownFreeBit = 1 << 30, kShadowBit = 1 << 29,
                    kOnPlaneBit = 1 << 28, kCellMask = kOnPlaneBit - 1;
  std::vector<std::array<int32_t, VoxelGrid::kBlockVoxels>> cls(nblocks);
  std::vector<std::array<uint8_t, VoxelGrid::kBlockVoxels>> ebins(nblocks);  // elevation bin of each arc cell
  const size_t n_cells = static_cast<size_t>(img.n_ranges) * img.n_beams;
  std::vector<int32_t> arc_total(n_cells, 0), arc_known_free(n_cells, 0);
  std::vector<int32_t> arc_on(echo ? n_cells : 0, 0);  // open arc cells on the echo plane
  const auto echo_tol = static_cast<float>(options_.echo_plane_tolerance_voxels * vs);
  const bool resolve = options_.known_free_pings > 0;

  auto classify = [&](size_t i) {
    auto& c = cls[i];
    c.fill(kNone);
    const VoxelKey& bk = block_keys[i];
    const Eigen::Vector3d origin_w = grid_.CenterOf(bk);
    const Eigen::Vector3d origin_s = sonar_from_world * origin_w;
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y) {
        Eigen::Vector3d p = origin_s + z * step_z + y * step_y;
        Eigen::Vector3d pw = origin_w + Eigen::Vector3d(0, y * vs, z * vs);
        for (int x = 0; x < B; ++x, p += step_x, pw.x() += vs) {
          const double r2 = p.squaredNorm();
          if (r2 < min_r2 || r2 > max_r2) continue;
          const double h2 = p.x() * p.x() + p.z() * p.z();
          const double y2 = p.y() * p.y();
          if (y2 > tan2_ap * h2 || p.z() <= 0) continue;
          if (!bounds_.contains(pw)) continue;
          const double h = std::sqrt(h2);
          const int beam = beam_of(p.x() / h);
          if (beam < 0) continue;
          // Bin k holds ranges [k, k + 1) x resolution (as the renderer and the scale check read it).
          const int bin = std::min(static_cast<int>(std::sqrt(r2) * inv_res), img.n_ranges - 1);
          const int first = det.first_return[beam];
          const int j = (z * B + y) * B + x;
          const int eb = elevation_bin(p.y() / h);
          ebins[i][j] = static_cast<uint8_t>(eb);
          // Water a good depth map saw (and no camera hit) casts no shadow, however the arcs filled it.
          if (self_shadow && block_first[i] && grid_.SonarLogOdds(block_first[i][j]) > self_threshold &&
              (block_first[i][j].vision_occupied > 0 ||
               !(block_first[i][j].vision_confident & Voxel::kConfidentFree))) {
            std::atomic_ref<float> s(shadow[static_cast<size_t>(beam) * ne + eb]);
            const auto range = static_cast<float>(std::sqrt(r2)) + self_margin;
            float cur = s.load(std::memory_order_relaxed);
            while (range < cur && !s.compare_exchange_weak(cur, range, std::memory_order_relaxed)) {
            }
          }
          if ((first < 0 || bin < first - margin_bins) && y2 <= tan2_carve * h2) {
            c[j] = kFree;
          } else if (first >= 0 && bin >= first - range_halfwidth) {
            const int r_lo = std::max(0, bin - range_halfwidth),
                      r_hi = std::min(img.n_ranges - 1, bin + range_halfwidth);
            for (int r = r_lo; r <= r_hi; ++r)
              if (det.strong[static_cast<size_t>(r) * img.n_beams + beam]) {
                const int32_t cell = bin * img.n_beams + beam;
                bool known_free = false;
                if (resolve && block_first[i]) {
                  const Voxel& v = block_first[i][j];
                  known_free =
                      v.sonar_free >= options_.known_free_pings && grid_.SonarLogOdds(v) < options_.known_free_log_odds;
                }
                // Shadows (behind a camera or sonar surface) are resolved in pass 1b.
                c[j] = cell | (known_free ? kKnownFreeBit : 0);
                if (echo && !known_free) {
                  const float pred = echo_tan[cell];
                  if (!std::isnan(pred) &&
                      std::abs(static_cast<float>(p.y() / h) - pred) * static_cast<float>(std::sqrt(r2)) <= echo_tol) {
                    c[j] |= kOnPlaneBit;
                    std::atomic_ref<int32_t>(arc_on[cell]).fetch_add(1, std::memory_order_relaxed);
                  }
                }
                if (resolve || echo || !shadow.empty()) {
                  std::atomic_ref<int32_t>(arc_total[cell]).fetch_add(1, std::memory_order_relaxed);
                  if (known_free)
                    std::atomic_ref<int32_t>(arc_known_free[cell]).fetch_add(1, std::memory_order_relaxed);
                }
                break;
              }
            if (c[j] == kNone && first >= 0 && bin > first) c[j] = kBehind;
          }
        }
      }
  };

  // Occupied increment of an unresolved arc cell: the per-cell share of the whole arc, grown
  // by the fraction of the arc (pooled over neighbouring beams) already known free; on a bin of
  // an echo plane, the cell's weight (1 on the plane, echo_plane_off_weight off it) over the
  // mean weight of the arc's open cells (pooled likewise; evenly when none is on the plane).
  const double echo_off = options_.echo_plane_off_weight;
  auto arc_delta = [&](int32_t cell, bool on_plane) {
    const int bin = cell / img.n_beams, beam = cell % img.n_beams;
    float d = occ_delta[bin];
    const bool plane = echo && !std::isnan(echo_tan[cell]);
    if (!resolve && !plane) return d;
    int64_t total = 0, known = 0, on = 0;
    const int b_lo = std::max(0, beam - options_.arc_beam_window),
              b_hi = std::min(img.n_beams - 1, beam + options_.arc_beam_window);
    for (int b = b_lo; b <= b_hi; ++b) {
      const size_t k = static_cast<size_t>(bin) * img.n_beams + b;
      total += arc_total[k];
      known += arc_known_free[k];
      if (plane) on += arc_on[k];
    }
    const int64_t open = std::max<int64_t>(1, total - known);
    double f = resolve ? std::min(static_cast<double>(total) / static_cast<double>(open), options_.max_arc_boost) : 1.0;
    if (plane && on > 0) {
      const double mean_w =
          (static_cast<double>(on) + echo_off * static_cast<double>(open - on)) / static_cast<double>(open);
      f *= std::min(options_.support_max_share, (on_plane ? 1.0 : echo_off) / mean_w);
    }
    return static_cast<float>(d * f);
  };

  // Pass 2 (support_): each unresolved arc cell's weight, and the weights summed per (bin, beam).
  const bool weigh = support_ != nullptr;
  std::vector<std::array<float, VoxelGrid::kBlockVoxels>> weights(weigh ? nblocks : 0);
  std::vector<float> arc_weight(weigh ? n_cells : 0, 0.f);
  std::vector<int32_t> arc_open(weigh ? n_cells : 0, 0);
  const float gain = static_cast<float>(options_.support_gain);
  const float cam_hit = static_cast<float>(options_.support_camera_hit),
              cam_water = static_cast<float>(options_.support_camera_water);
  auto weigh_block = [&](size_t i) {
    const float* sup = support_->Block(block_keys[i]);
    for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
      const int32_t c = cls[i][j] & kCellMask;
      if (cls[i][j] < 0 || (cls[i][j] & kKnownFreeBit)) continue;
      float w = std::exp(gain * (sup ? sup[j] : 0.f));
      if (block_first[i]) {
        const Voxel& v = block_first[i][j];
        if ((v.vision_confident & Voxel::kConfidentHit) && grid_.VisionLogOdds(v) > grid_.options().occupied_threshold)
          w *= cam_hit;
        else if ((v.vision_confident & Voxel::kConfidentFree) && v.vision_occupied == 0)
          w *= cam_water;
      }
      weights[i][j] = w;
      std::atomic_ref<float>(arc_weight[c]).fetch_add(w, std::memory_order_relaxed);
      std::atomic_ref<int32_t>(arc_open[c]).fetch_add(1, std::memory_order_relaxed);
    }
  };
  // The cell's weight over the mean weight of its arc's unresolved cells (pooled over beams).
  auto share = [&](size_t i, int j, int32_t cell) {
    const int bin = cell / img.n_beams, beam = cell % img.n_beams;
    double sum = 0;
    int64_t open = 0;
    const int b_lo = std::max(0, beam - options_.arc_beam_window),
              b_hi = std::min(img.n_beams - 1, beam + options_.arc_beam_window);
    for (int b = b_lo; b <= b_hi; ++b) {
      sum += arc_weight[static_cast<size_t>(bin) * img.n_beams + b];
      open += arc_open[static_cast<size_t>(bin) * img.n_beams + b];
    }
    if (sum <= 0) return 1.0f;
    return static_cast<float>(std::min(options_.support_max_share, weights[i][j] * static_cast<double>(open) / sum));
  };

  std::vector<std::optional<std::array<float, VoxelGrid::kBlockVoxels>>> pending(nblocks);
  std::vector<std::array<size_t, 4>> counts(nblocks, {0, 0, 0, 0});
  auto apply = [&](size_t i) {
    std::array<float, VoxelGrid::kBlockVoxels> delta;
    bool any = false;
    for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
      const int32_t c = cls[i][j];
      float d = 0.f;
      if (c == kFree) {
        d = options_.log_odds_free;
      } else if (c >= 0) {
        if (c & kKnownFreeBit) {
          ++counts[i][(c & kShadowBit) ? 3 : 2];
        } else {
          d = arc_delta(c & kCellMask, (c & kOnPlaneBit) != 0);
          if (weigh) d *= share(i, j, c & kCellMask);
        }
      }
      delta[j] = d;
      if (d != 0.f) {
        any = true;
        ++counts[i][d > 0 ? 1 : 0];
      }
    }
    if (!any) return;
    if (block_first[i]) {
      // Block keys are block-aligned, so block_first[i] is element 0 of the block; each block
      // belongs to one task, so no other thread writes these voxels.
      for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j)
        if (delta[j] != 0.f) grid_.AddSonar(block_first[i][j], delta[j]);
    } else {
      pending[i] = delta;
    }
  };
  auto run = [&](const auto& task) {
    if (options_.parallel) {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nblocks), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) task(i);
      });
    } else {
      for (size_t i = 0; i < nblocks; ++i) task(i);
    }
  };
  // Pass 1b: arc cells behind a surface nearer along their direction (this ping's shadow map,
  // complete after pass 1) are like known free water: the sound cannot reach them, the return
  // came from the arc's other cells.
  auto shade = [&](size_t i) {
    for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
      int32_t& c = cls[i][j];
      if (c < 0 || (c & kKnownFreeBit)) continue;
      const int32_t cell = c & kCellMask;
      const int bin = cell / img.n_beams, beam = cell % img.n_beams;
      if (!shadowed(beam, ebins[i][j], (bin + 0.5) * img.range_resolution)) continue;
      std::atomic_ref<int32_t>(arc_known_free[cell]).fetch_add(1, std::memory_order_relaxed);
      if (c & kOnPlaneBit) std::atomic_ref<int32_t>(arc_on[cell]).fetch_add(-1, std::memory_order_relaxed);
      c = cell | kKnownFreeBit | kShadowBit;
    }
  };
  run(classify);
  if (!shadow.empty()) run(shade);
  if (weigh) run(weigh_block);
  run(apply);
  // Serial: allocate the blocks this ping touched for the first time.
  for (size_t i = 0; i < nblocks; ++i) {
    stats.voxels_free += counts[i][0];
    stats.voxels_occupied += counts[i][1];
    stats.voxels_explained += counts[i][2];
    stats.voxels_shadowed += counts[i][3];
    if (!pending[i]) continue;
    Voxel* first = &grid_.At(block_keys[i]);
    for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
      const float d = (*pending[i])[j];
      if (d != 0.f) grid_.AddSonar(first[j], d);
    }
  }
  // Camera hits heard only from behind (VoxelGridOptions::behind_sonar_shadow_share).
  if (grid_.HasBehindCandidates())
    for (size_t i = 0; i < nblocks; ++i) {
      uint16_t* behind = grid_.BehindShadowCounts(block_keys[i]);
      if (!behind) continue;
      for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j)
        if (behind[j] < VoxelGrid::kNotCandidate - 1 && cls[i][j] >= 0 && (cls[i][j] & kShadowBit)) ++behind[j];
    }
  if (shadow_log_)
    for (size_t i = 0; i < nblocks; ++i)
      for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
        const int32_t c = cls[i][j];
        const int kind = c == kBehind ? 1 : (c >= 0 && (c & kShadowBit)) ? 0 : -1;
        if (kind < 0) continue;
        const VoxelKey& bk = block_keys[i];
        uint16_t& n = (*shadow_log_)[{bk.x + j % B, bk.y + (j / B) % B, bk.z + j / (B * B)}][kind];
        if (n < UINT16_MAX) ++n;
      }
  stats.voxels_considered = stats.voxels_free + stats.voxels_occupied + stats.voxels_explained + stats.voxels_shadowed;
  return stats;
}

}  // namespace serdp::fusion
