#include "fusion/sonar_fusion.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "core/error.h"
#include "core/sonar_geometry.h"

namespace serdp::fusion {

void PolarSonarImage::Validate() const {
  SERDP_CHECK_ARG(n_ranges > 1 && n_beams > 1, "sonar image needs at least 2 ranges and 2 beams");
  SERDP_CHECK_ARG(bearings.size() == static_cast<size_t>(n_beams), "sonar image has ", bearings.size(),
                  " bearings for ", n_beams, " beams");
  SERDP_CHECK_ARG(intensity.size() == static_cast<size_t>(n_ranges) * n_beams, "sonar image has ", intensity.size(),
                  " samples, expected ", n_ranges * n_beams);
  SERDP_CHECK_ARG(range_resolution > 0, "sonar range resolution must be positive");
  SERDP_CHECK_ARG(elevation_aperture > 0 && elevation_aperture < M_PI, "sonar elevation aperture out of range");
  for (int b = 1; b < n_beams; ++b)
    SERDP_CHECK_ARG(bearings[b] > bearings[b - 1], "sonar bearings must be strictly ascending (beam ", b, ")");
}

void AcousticOptions::Validate() const {
  SERDP_CHECK_ARG(min_range >= 0, "min_range must be >= 0");
  SERDP_CHECK_ARG(log_odds_free < 0, "log_odds_free must be negative");
  SERDP_CHECK_ARG(log_odds_occupied > 0, "log_odds_occupied must be positive");
  SERDP_CHECK_ARG(cfar_train > 0 && cfar_guard >= 0, "CFAR window sizes must be positive");
  SERDP_CHECK_ARG(carve_aperture_fraction > 0 && carve_aperture_fraction <= 1, "carve_aperture_fraction in (0, 1]");
}

BeamDetections DetectReturns(const PolarSonarImage& img, const AcousticOptions& opt) {
  img.Validate();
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
      const float v = img.At(r, b);
      bool strong = v > det.threshold;
      if (!strong) {
        const int hi = r - opt.cfar_guard - 1;
        const int lo = hi - opt.cfar_train + 1;
        if (lo >= 0 && v > floor) {
          double sum = 0;
          for (int k = lo; k <= hi; ++k) sum += img.At(k, b);
          const double mean = sum / opt.cfar_train;
          strong = v > opt.cfar_scale * std::max(mean, static_cast<double>(mad));
        }
      }
      if (strong) {
        det.strong[static_cast<size_t>(r) * img.n_beams + b] = 1;
        if (det.first_return[b] < 0) det.first_return[b] = r;
      }
    }
  };
  if (opt.parallel) {
    tbb::parallel_for(0, img.n_beams, beam_task);
  } else {
    for (int b = 0; b < img.n_beams; ++b) beam_task(b);
  }
  return det;
}

AcousticIntegrator::AcousticIntegrator(VoxelGrid& grid, const AcousticOptions& options,
                                       const Eigen::AlignedBox3d& bounds)
    : grid_(grid), options_(options), bounds_(bounds) {
  options_.Validate();
  SERDP_CHECK_ARG(!bounds.isEmpty(), "working volume bounds are empty");
}

namespace {

// Beam index whose angular cell (midpoints to its neighbours) contains the bearing, or -1.
class BeamLookup {
 public:
  explicit BeamLookup(const std::vector<double>& bearings) : bearings_(bearings) {
    lo_ = bearings.front() - 0.5 * (bearings[1] - bearings[0]);
    const size_t n = bearings.size();
    hi_ = bearings.back() + 0.5 * (bearings[n - 1] - bearings[n - 2]);
    table_.resize(4096);
    for (size_t i = 0; i < table_.size(); ++i) {
      const double th = lo_ + (hi_ - lo_) * (static_cast<double>(i) + 0.5) / static_cast<double>(table_.size());
      table_[i] = Nearest(th);
    }
  }
  int operator()(double theta) const {
    if (theta < lo_ || theta >= hi_) return -1;
    const auto i = static_cast<size_t>((theta - lo_) / (hi_ - lo_) * static_cast<double>(table_.size()));
    int b = table_[std::min(i, table_.size() - 1)];
    // The table cell may straddle a beam boundary: refine against the neighbours.
    if (b > 0 && std::abs(theta - bearings_[b - 1]) < std::abs(theta - bearings_[b])) --b;
    if (b + 1 < static_cast<int>(bearings_.size()) &&
        std::abs(theta - bearings_[b + 1]) < std::abs(theta - bearings_[b]))
      ++b;
    return b;
  }

 private:
  int Nearest(double th) const {
    auto it = std::lower_bound(bearings_.begin(), bearings_.end(), th);
    if (it == bearings_.end()) return static_cast<int>(bearings_.size()) - 1;
    if (it == bearings_.begin()) return 0;
    return (th - *(it - 1) < *it - th) ? static_cast<int>(it - bearings_.begin()) - 1
                                       : static_cast<int>(it - bearings_.begin());
  }
  const std::vector<double>& bearings_;
  double lo_, hi_;
  std::vector<int> table_;
};

}  // namespace

PingUpdateStats AcousticIntegrator::Integrate(const PolarSonarImage& img, const Eigen::Isometry3d& world_from_sonar) {
  const BeamDetections det = DetectReturns(img, options_);
  PingUpdateStats stats;
  stats.noise_floor = det.noise_floor;
  stats.threshold = det.threshold;
  for (int fr : det.first_return) stats.beams_with_return += fr >= 0;

  const double vs = grid_.voxel_size();
  const double max_range = img.MaxRange();
  const double half_ap = 0.5 * img.elevation_aperture;
  const double half_carve = half_ap * options_.carve_aperture_fraction;
  const int range_halfwidth = std::max(0, static_cast<int>(std::ceil(0.5 * vs / img.range_resolution)));
  const int margin_bins = static_cast<int>(std::ceil(options_.free_margin_voxels * vs / img.range_resolution));
  const BeamLookup beam_of(img.bearings);

  // Axis-aligned box of the fan in the world, clipped to the working volume.
  Eigen::AlignedBox3d fan;
  fan.extend(world_from_sonar.translation());
  for (double b : {img.bearings.front(), 0.5 * (img.bearings.front() + img.bearings.back()), img.bearings.back()})
    for (double e : {-half_ap, 0.0, half_ap})
      for (double r : {0.5 * max_range, max_range}) {
        // The fan bulges between corner samples; pad by the chord sagitta below.
        fan.extend(world_from_sonar * SonarPolarToCartesian({r, b, e}));
      }
  const double pad = max_range * (1 - std::cos(0.25 * (img.bearings.back() - img.bearings.front()))) + vs;
  fan.min() -= Eigen::Vector3d::Constant(pad);
  fan.max() += Eigen::Vector3d::Constant(pad);
  const Eigen::AlignedBox3d box = fan.intersection(bounds_);
  if (box.isEmpty()) return stats;

  const VoxelKey kmin = grid_.KeyOf(box.min()), kmax = grid_.KeyOf(box.max());
  constexpr int B = VoxelGrid::kBlockSide;
  auto fdiv = [](int a) { return a >= 0 ? a / B : -((-a + B - 1) / B); };
  const int bx0 = fdiv(kmin.x), by0 = fdiv(kmin.y), bz0 = fdiv(kmin.z);
  const int nbx = fdiv(kmax.x) - bx0 + 1, nby = fdiv(kmax.y) - by0 + 1, nbz = fdiv(kmax.z) - bz0 + 1;
  const size_t nblocks = static_cast<size_t>(nbx) * nby * nbz;

  // Serial: find existing blocks. Parallel: classify each voxel once for this ping.
  std::vector<VoxelKey> block_keys(nblocks);
  std::vector<Voxel*> block_first(nblocks, nullptr);
  for (int z = 0; z < nbz; ++z)
    for (int y = 0; y < nby; ++y)
      for (int x = 0; x < nbx; ++x) {
        const size_t i = (static_cast<size_t>(z) * nby + y) * nbx + x;
        block_keys[i] = {(bx0 + x) * B, (by0 + y) * B, (bz0 + z) * B};
        block_first[i] = grid_.FindMutable(block_keys[i]);
      }
  // Per block: 0 = untouched, else a delta per voxel (NaN = no update) pending allocation.
  std::vector<std::optional<std::array<float, VoxelGrid::kBlockVoxels>>> pending(nblocks);
  const Eigen::Isometry3d sonar_from_world = world_from_sonar.inverse();
  std::vector<std::array<size_t, 2>> counts(nblocks, {0, 0});

  auto block_task = [&](size_t i) {
    std::array<float, VoxelGrid::kBlockVoxels> delta;
    delta.fill(0.f);
    bool any = false;
    const VoxelKey& bk = block_keys[i];
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y)
        for (int x = 0; x < B; ++x) {
          const VoxelKey k{bk.x + x, bk.y + y, bk.z + z};
          const Eigen::Vector3d c = grid_.CenterOf(k);
          if (!bounds_.contains(c)) continue;
          const SonarPolar p = SonarCartesianToPolar(sonar_from_world * c);
          if (p.range < options_.min_range || p.range > max_range || std::abs(p.elevation) > half_ap) continue;
          const int beam = beam_of(p.bearing);
          if (beam < 0) continue;
          const int bin = static_cast<int>(std::lround(p.range / img.range_resolution));
          const int first = det.first_return[beam];
          float d = 0.f;
          if ((first < 0 || bin < first - margin_bins) && std::abs(p.elevation) <= half_carve) {
            d = options_.log_odds_free;
          } else if (first >= 0 && bin >= first - range_halfwidth) {
            bool strong = false;
            for (int r = std::max(0, bin - range_halfwidth); r <= std::min(img.n_ranges - 1, bin + range_halfwidth);
                 ++r)
              strong = strong || det.strong[static_cast<size_t>(r) * img.n_beams + beam];
            if (strong) {
              const double arc_cells = std::max(1.0, p.range * img.elevation_aperture / vs);
              d = static_cast<float>(options_.log_odds_occupied / arc_cells);
            }
          }
          if (d != 0.f) {
            delta[(z * B + y) * B + x] = d;
            any = true;
            ++counts[i][d > 0 ? 1 : 0];
          }
        }
    if (!any) return;
    if (block_first[i]) {
      // Block keys are block-aligned, so block_first[i] is element 0 of the block; each block
      // belongs to one task, so no other thread writes these voxels.
      for (int j = 0; j < VoxelGrid::kBlockVoxels; ++j) {
        const float d = delta[j];
        if (d == 0.f) continue;
        Voxel& v = block_first[i][j];
        grid_.AddLogOdds(v, d);
        uint16_t& c = d > 0 ? v.sonar_occupied : v.sonar_free;
        if (c < UINT16_MAX) ++c;
      }
    } else {
      pending[i] = delta;
    }
  };
  if (options_.parallel) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nblocks), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) block_task(i);
    });
  } else {
    for (size_t i = 0; i < nblocks; ++i) block_task(i);
  }
  // Serial: allocate the blocks this ping touched for the first time.
  for (size_t i = 0; i < nblocks; ++i) {
    stats.voxels_free += counts[i][0];
    stats.voxels_occupied += counts[i][1];
    if (!pending[i]) continue;
    const VoxelKey& bk = block_keys[i];
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y)
        for (int x = 0; x < B; ++x) {
          const float d = (*pending[i])[(z * B + y) * B + x];
          if (d == 0.f) continue;
          Voxel& v = grid_.At({bk.x + x, bk.y + y, bk.z + z});
          grid_.AddLogOdds(v, d);
          uint16_t& c = d > 0 ? v.sonar_occupied : v.sonar_free;
          if (c < UINT16_MAX) ++c;
        }
  }
  stats.voxels_considered = stats.voxels_free + stats.voxels_occupied;
  return stats;
}

}  // namespace serdp::fusion
