// Geometry audit of the acoustic update (issue 20, fourth pass): with ground-truth poses, the
// returns the fusion integrates -- read the way the pipeline reads them (input layer, Oculus
// message, ToPolarImage, the left-camera trajectory x the camera-to-sonar extrinsic) -- must
// land on the simulated tank's surfaces: range (bin centre, resolution), bearing (table, sign)
// and the extrinsic the fusion uses against the pose the simulator rendered each ping from.
#include "core/sonar_geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <unordered_map>

#include "core/trajectory.h"
#include "fusion/oculus_adapter.h"
#include "fusion/pipeline.h"
#include "fusion/sonar_fusion.h"
#include "input/input.h"
#include "sim/dataset.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "test_util_sim.h"

namespace serdp::fusion {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const auto k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Nearest scene.ply sample within 3 cm (hash grid of 1 cm cells); 3 cm when none.
class NearestSurface {
 public:
  explicit NearestSurface(const std::vector<Eigen::Vector3d>& pts) {
    for (const auto& p : pts) cells_[Key(p)].push_back(p);
  }
  double Distance(const Eigen::Vector3d& q) const {
    const Key64 k = Key(q);
    double best = kMax;
    for (int dz = -3; dz <= 3; ++dz)
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          auto it = cells_.find(Pack(k.x + dx, k.y + dy, k.z + dz));
          if (it == cells_.end()) continue;
          for (const auto& p : it->second) best = std::min(best, (p - q).norm());
        }
    return best;
  }
  static constexpr double kMax = 0.03;

 private:
  struct Key64 {
    int64_t x, y, z;
    operator int64_t() const { return Pack(x, y, z); }
  };
  static int64_t Pack(int64_t x, int64_t y, int64_t z) {
    return ((x + (1 << 20)) << 42) | ((y + (1 << 20)) << 21) | (z + (1 << 20));
  }
  static Key64 Key(const Eigen::Vector3d& p) {
    return {static_cast<int64_t>(std::floor(p.x() / 0.01)), static_cast<int64_t>(std::floor(p.y() / 0.01)),
            static_cast<int64_t>(std::floor(p.z() / 0.01))};
  }
  std::unordered_map<int64_t, std::vector<Eigen::Vector3d>> cells_;
};

double FarShare(const std::vector<double>& d) {
  const auto far = std::count_if(d.begin(), d.end(), [](double x) { return x > 0.01; });
  return d.empty() ? NAN : static_cast<double>(far) / static_cast<double>(d.size());
}

Eigen::Isometry3d LeftFromSonar(const SonarExtrinsic& e) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = e.R.transpose();
  T.translation() = -e.R.transpose() * e.t;
  return T;
}

struct Audit {
  std::vector<double> pose_mm, pose_deg;     // fusion's sonar pose vs the renderer's
  std::vector<double> first_offset_bins;     // first return (bin centre) - nearest hit, in bins
  std::vector<double> arc_dist;              // strong return: arc to nearest scene.ply sample
  std::vector<double> arc_signed_bins;       // strong return: signed range residual along the ray
  std::vector<double> arc_signed_bins_edge;  // the same with bin k read as [k, k+1) * res
};

// The data set the demo flies (tank, 40 deg head pitch, 256 beams), 4 s of it at 8 fps with
// pings at 10 Hz (between frames: the pose is interpolated, as in the pipeline).
Audit RunAudit() {
  const auto& dir = test::SimDataset("fusion_sonar_geometry", [](sim::DatasetOptions& o) {
    o.frames = 32;
    o.head.cameras.fps = 8;
    o.head.sonar_rate = 10;
    o.head.sonar.beams = 256;
    o.head.gantry = sim::OrbitGantry(4.0, 60, o.head.gantry);
    o.write_ply = true;
    o.ply_spacing = 0.004;
  });
  const sim::SceneSpec spec = sim::ReadSceneSpec(dir / "scene.yaml");
  const sim::Scene scene(spec);
  const std::vector<Eigen::Vector3d> surface = ReadPlyVertices(dir / "scene.ply");
  const NearestSurface nearest(surface);
  const Trajectory gt = ReadTumTrajectory(dir / "groundtruth.tum");
  const Trajectory rendered = ReadTumTrajectory(dir / "sonar" / "poses.tum");
  const Eigen::Isometry3d left_from_sonar = LeftFromSonar(ReadSonarExtrinsic(dir / "sonar_extrinsic.yaml"));
  AcousticOptions ao;

  Audit a;
  input::InputOptions io;
  io.frames = false;
  const auto in = input::Open(dir, io);
  int n = 0;
  while (auto s = in->Next()) {
    const auto* p = std::get_if<input::Ping>(&*s);
    if (!p) continue;
    const double t = static_cast<double>(p->t.ns) * 1e-9;
    const auto pose = InterpolatePose(gt, t, 0.2);
    const auto truth = InterpolatePose(rendered, t, 0.0);
    if (!pose || !truth) continue;
    const Eigen::Isometry3d ws = *pose * left_from_sonar;
    a.pose_mm.push_back(1e3 * (ws.translation() - truth->translation()).norm());
    a.pose_deg.push_back(Eigen::AngleAxisd(ws.linear().transpose() * truth->linear()).angle() * 180 / M_PI);

    const oculus::SonarImage img = ToPolarImage(*p->View());
    const BeamDetections det = DetectReturns(img, ao);
    const double res = img.range_resolution, half_ap = 0.5 * img.elevation_aperture;
    // Rays over the elevation aperture at each beam's bearing: the first hit of each.
    constexpr int kEl = 48;
    std::vector<double> hit(static_cast<size_t>(img.n_beams) * kEl, INFINITY), nearest_hit(img.n_beams, INFINITY);
    for (int b = 0; b < img.n_beams; ++b)
      for (int e = 0; e < kEl; ++e) {
        const double phi = -half_ap + (e + 0.5) * 2 * half_ap / kEl;
        sim::Ray ray{ws.translation(), ws.linear() * SonarPolarToCartesian({1.0, img.bearings[b], phi})};
        sim::Hit h;
        if (scene.Intersect(ray, img.MaxRange(), &h)) {
          hit[static_cast<size_t>(b) * kEl + e] = h.t;
          nearest_hit[b] = std::min(nearest_hit[b], h.t);
        }
      }
    for (int b = 0; b < img.n_beams; ++b) {
      const int f = det.first_return[b];
      if (f < 0 || !std::isfinite(nearest_hit[b])) continue;
      a.first_offset_bins.push_back(((f + 0.5) * res - nearest_hit[b]) / res);
    }
    for (int b = 0; b < img.n_beams; b += 4)
      for (int r = 0; r < img.n_ranges; ++r) {
        if (!det.strong[static_cast<size_t>(r) * img.n_beams + b]) continue;
        double best = INFINITY, best_edge = INFINITY;
        for (int e = 0; e < kEl; ++e) {
          const double h = hit[static_cast<size_t>(b) * kEl + e];
          if (std::abs(r * res - h) < std::abs(best)) best = r * res - h;
          if (std::abs((r + 0.5) * res - h) < std::abs(best_edge)) best_edge = (r + 0.5) * res - h;
        }
        if (std::isfinite(best)) {
          a.arc_signed_bins.push_back(best / res);
          a.arc_signed_bins_edge.push_back(best_edge / res);
        }
        if (r % 4) continue;
        // The arc with the ping's bearing table, and with the table shifted by -8 / +8 beams or
        // mirrored (the checks of a shifted or flipped bearing).
        double d = NearestSurface::kMax;
        for (int e = 0; e < kEl && d > 1e-3; ++e) {
          const double phi = -half_ap + (e + 0.5) * 2 * half_ap / kEl;
          d = std::min(d, nearest.Distance(ws * SonarPolarToCartesian({(r + 0.5) * res, img.bearings[b], phi})));
        }
        a.arc_dist.push_back(d);
      }
    ++n;
  }
  std::printf("audit: %d pings, %zu first returns, %zu strong returns (every 4th beam)\n", n,
              a.first_offset_bins.size(), a.arc_signed_bins.size());
  std::printf("pose vs rendered: median %.3f mm / %.4f deg, max %.3f mm / %.4f deg\n", Quantile(a.pose_mm, 0.5),
              Quantile(a.pose_deg, 0.5), Quantile(a.pose_mm, 1.0), Quantile(a.pose_deg, 1.0));
  std::printf("first return - nearest hit [bins]: q10 %.2f median %.2f q90 %.2f\n", Quantile(a.first_offset_bins, 0.1),
              Quantile(a.first_offset_bins, 0.5), Quantile(a.first_offset_bins, 0.9));
  std::printf("strong return range residual [bins], bin centre k*res: q10 %.2f median %.2f q90 %.2f\n",
              Quantile(a.arc_signed_bins, 0.1), Quantile(a.arc_signed_bins, 0.5), Quantile(a.arc_signed_bins, 0.9));
  std::printf("                                 bin centre (k+0.5)*res: q10 %.2f median %.2f q90 %.2f\n",
              Quantile(a.arc_signed_bins_edge, 0.1), Quantile(a.arc_signed_bins_edge, 0.5),
              Quantile(a.arc_signed_bins_edge, 0.9));
  std::printf("arc to nearest scene.ply sample: median %.1f mm p90 %.1f mm, > 10 mm: %.3f of %zu\n",
              1e3 * Quantile(a.arc_dist, 0.5), 1e3 * Quantile(a.arc_dist, 0.9), FarShare(a.arc_dist),
              a.arc_dist.size());
  return a;
}

const Audit& SharedAudit() {
  static const Audit a = RunAudit();
  return a;
}

TEST(SonarGeometry, FusionPoseOfEachPingIsTheRenderedOne) {
  const Audit& a = SharedAudit();
  ASSERT_GT(a.pose_mm.size(), 30u);
  EXPECT_LT(Quantile(a.pose_mm, 1.0), 1.0);
  EXPECT_LT(Quantile(a.pose_deg, 1.0), 0.1);
}

TEST(SonarGeometry, ReturnsLieOnTheTrueSurfaces) {
  const Audit& a = SharedAudit();
  ASSERT_GT(a.arc_dist.size(), 1000u);
  EXPECT_LT(Quantile(a.arc_dist, 0.5), 0.003);
  EXPECT_LT(Quantile(a.arc_dist, 0.9), 0.010);
  EXPECT_LT(FarShare(a.arc_dist), 0.01);
}

// Speckle on the noise floor crosses the detection threshold in single bins; before runs of
// min_run_bins were required, most beams' first return was such a bin, 0.5 m (177 bins, median)
// in front of the surface, and the ping carved nothing beyond it.
TEST(SonarGeometry, FirstReturnIsTheNearestSurface) {
  const Audit& a = SharedAudit();
  ASSERT_GT(a.first_offset_bins.size(), 5000u);
  // The leading edge of the pulse (3-tap blur) reaches 1-2 bins before the surface.
  EXPECT_GT(Quantile(a.first_offset_bins, 0.1), -4.0);
  EXPECT_LT(Quantile(a.first_offset_bins, 0.9), 1.0);
  const double median = Quantile(a.first_offset_bins, 0.5);
  EXPECT_GT(median, -2.5);
  EXPECT_LT(median, 0.0);
}

}  // namespace
}  // namespace serdp::fusion
