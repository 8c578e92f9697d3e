#include "eval/metrics.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/yaml.h"

namespace serdp::eval {

ErrorStatistics ErrorStatistics::From(const std::vector<double>& e) {
  SERDP_CHECK_THROW(!e.empty(), InvalidData, "error statistics of an empty set");
  ErrorStatistics s;
  s.count = e.size();
  const double n = static_cast<double>(e.size());
  s.sse = 0;
  double sum = 0;
  for (double v : e) s.sse += v * v, sum += v;
  s.mean = sum / n;
  s.rmse = std::sqrt(s.sse / n);
  double var = 0;
  for (double v : e) var += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(var / n);
  auto [mn, mx] = std::minmax_element(e.begin(), e.end());
  s.min = *mn;
  s.max = *mx;
  std::vector<double> sorted = e;
  std::sort(sorted.begin(), sorted.end());
  const size_t m = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
  return s;
}

void ApeOptions::Validate() const { association.Validate(); }

void RpeOptions::Validate() const {
  association.Validate();
  SERDP_CHECK_ARG(delta > 0 && std::isfinite(delta), "RPE delta must be > 0, got ", delta);
  if (unit == DeltaUnit::kFrames)
    SERDP_CHECK_ARG(delta == std::floor(delta), "RPE delta in frames must be an integer, got ", delta);
  SERDP_CHECK_ARG(rel_tol >= 0, "RPE rel_tol must be >= 0");
}

void RpeOptions::Describe(YamlWriter& y) const {
  y.Field("delta", delta);
  y.Field("unit", ToString(unit));
  y.Field("all_pairs", all_pairs);
  y.Field("rel_tol", rel_tol);
  y.Field("align", ToString(align));
  y.Section("association", association);
}

void ApeOptions::Describe(YamlWriter& y) const {
  y.Field("align", ToString(align));
  y.Section("association", association);
}

DeltaUnit ParseDeltaUnit(const std::string& name) {
  if (name == "frames" || name == "f") return DeltaUnit::kFrames;
  if (name == "m" || name == "meters") return DeltaUnit::kMeters;
  throw InvalidArgument("unknown delta unit '" + name + "' (expected m or frames)");
}

std::string ToString(DeltaUnit unit) { return unit == DeltaUnit::kFrames ? "frames" : "m"; }

void AssociateTracks(const PoseTrack& reference, const PoseTrack& estimate, const AssociationOptions& options,
                     PoseTrack* ref_out, PoseTrack* est_out) {
  options.Validate();
  SERDP_CHECK_THROW(!reference.empty() && !estimate.empty(), InvalidData, "empty trajectory (reference ",
                    reference.size(), " poses, estimate ", estimate.size(), ")");
  if (!reference.has_stamps || !estimate.has_stamps) {
    SERDP_CHECK_THROW(reference.size() == estimate.size(), InvalidData,
                      "a trajectory has no timestamps, so poses are matched by ",
                      "index, but the sizes differ: ", reference.size(), " vs ", estimate.size());
    *ref_out = reference;
    *est_out = estimate;
    return;
  }
  const auto pairs = AssociateStamps(reference.stamps, estimate.stamps, options);
  SERDP_CHECK_THROW(!pairs.empty(), InvalidData,
                    "no matching timestamps between reference and estimate with max. diff ", options.max_diff,
                    " s and offset ", options.offset, " s");
  std::vector<size_t> ri, ei;
  for (auto [r, e] : pairs) ri.push_back(r), ei.push_back(e);
  *ref_out = reference.Subset(ri);
  *est_out = estimate.Subset(ei);
  SERDP_DCHECK(ref_out->size() == est_out->size(), "association gave ", ref_out->size(), " vs ", est_out->size());
  spdlog::debug("associated {} of max. {} poses", pairs.size(), std::min(reference.size(), estimate.size()));
}

namespace {

Sim3 AlignTracks(const PoseTrack& ref, const PoseTrack& est, AlignMode mode) {
  if (mode == AlignMode::kNone) return {};
  Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(est.size())), dst(3, static_cast<Eigen::Index>(ref.size()));
  for (size_t i = 0; i < est.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = est.Position(i);
    dst.col(static_cast<Eigen::Index>(i)) = ref.Position(i);
  }
  return Umeyama(src, dst, mode == AlignMode::kSim3);
}

PoseTrack Transformed(const PoseTrack& track, const Sim3& s) {
  PoseTrack out = track;
  for (auto& T : out.poses) T = s.Apply(T);
  return out;
}

}  // namespace

ApeResult ComputeApe(const PoseTrack& reference, const PoseTrack& estimate, const ApeOptions& options) {
  options.Validate();
  ApeResult r;
  PoseTrack est;
  AssociateTracks(reference, estimate, options.association, &r.reference, &est);
  SERDP_CHECK_THROW(options.align == AlignMode::kNone || est.size() >= 3, InvalidData,
                    "alignment needs >= 3 associated poses, got ", est.size());
  r.alignment = AlignTracks(r.reference, est, options.align);
  r.estimate = Transformed(est, r.alignment);
  SERDP_DCHECK(r.estimate.size() == r.reference.size());
  r.errors.resize(est.size());
  for (size_t i = 0; i < est.size(); ++i) r.errors[i] = (r.estimate.Position(i) - r.reference.Position(i)).norm();
  r.stats = ErrorStatistics::From(r.errors);
  return r;
}

namespace {

std::vector<std::pair<size_t, size_t>> PairsByIndex(size_t n, size_t delta, bool all_pairs) {
  std::vector<std::pair<size_t, size_t>> out;
  if (all_pairs) {
    for (size_t i = 0; i + delta < n; ++i) out.emplace_back(i, i + delta);
  } else {
    for (size_t i = 0; i + delta < n; i += delta) out.emplace_back(i, i + delta);
  }
  return out;
}

std::vector<std::pair<size_t, size_t>> PairsByPath(const PoseTrack& t, double delta, double tol, bool all_pairs) {
  std::vector<std::pair<size_t, size_t>> out;
  const size_t n = t.size();
  if (all_pairs) {
    std::vector<double> acc(n, 0.0);
    for (size_t i = 1; i < n; ++i) acc[i] = acc[i - 1] + (t.Position(i) - t.Position(i - 1)).norm();
    for (size_t i = 0; i + 1 < n; ++i) {
      size_t best = i + 1;
      double bd = std::abs(acc[i + 1] - acc[i] - delta);
      for (size_t j = i + 2; j < n; ++j) {
        const double d = std::abs(acc[j] - acc[i] - delta);
        if (d < bd) bd = d, best = j;
      }
      if (bd <= tol) out.emplace_back(i, best);
    }
    return out;
  }
  // Consecutive: a new pair end each time the path since the last end reaches delta. As in
  // evo, the path starts accumulating at pose 0 but pose 0 itself is not a pair end.
  std::vector<size_t> ids;
  double path = 0;
  for (size_t i = 0; i < n; ++i) {
    if (i > 0) path += (t.Position(i) - t.Position(i - 1)).norm();
    if (path >= delta) {
      ids.push_back(i);
      path = 0;
    }
  }
  for (size_t k = 0; k + 1 < ids.size(); ++k) out.emplace_back(ids[k], ids[k + 1]);
  return out;
}

}  // namespace

RpeResult ComputeRpe(const PoseTrack& reference, const PoseTrack& estimate, const RpeOptions& options) {
  options.Validate();
  PoseTrack ref, est;
  AssociateTracks(reference, estimate, options.association, &ref, &est);
  RpeResult r;
  if (options.align != AlignMode::kNone) {
    SERDP_CHECK_THROW(est.size() >= 3, InvalidData, "alignment needs >= 3 associated poses, got ", est.size());
    const Sim3 s = AlignTracks(ref, est, options.align);
    est = Transformed(est, s);
    r.scale = s.s;
  }
  if (options.unit == DeltaUnit::kFrames)
    r.pairs = PairsByIndex(est.size(), static_cast<size_t>(options.delta), options.all_pairs);
  else
    r.pairs = PairsByPath(est, options.delta, options.delta * options.rel_tol, options.all_pairs);
  SERDP_CHECK_THROW(!r.pairs.empty(), InvalidData, "RPE delta ", options.delta, " ", ToString(options.unit),
                    " gives no pose pairs among ", est.size(), " poses; try a smaller delta");
  r.errors.reserve(r.pairs.size());
  for (auto [i, j] : r.pairs) {
    SERDP_DCHECK(i < j && j < est.size() && j < ref.size(), "RPE pair (", i, ", ", j, ") of ", est.size());
    const Eigen::Isometry3d q_rel = ref.poses[i].inverse() * ref.poses[j];
    const Eigen::Isometry3d p_rel = est.poses[i].inverse() * est.poses[j];
    const Eigen::Isometry3d e = q_rel.inverse() * p_rel;
    r.errors.push_back(e.translation().norm());
  }
  r.stats = ErrorStatistics::From(r.errors);
  return r;
}

}  // namespace serdp::eval
