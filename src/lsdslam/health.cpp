#include "lsdslam/health.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "core/json.h"
#include "core/stats.h"

namespace serdp::lsdslam {

namespace {

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

const char* ToString(HealthVerdict v) {
  switch (v) {
    case HealthVerdict::kOk:
      return "ok";
    case HealthVerdict::kDegraded:
      return "degraded";
    case HealthVerdict::kLost:
      return "lost";
  }
  return "?";
}

const char* FrameCriterion(const FrameHealth& f, const Options& o) {
  if (std::isfinite(f.inlier_share) && f.inlier_share < o.health_min_inlier_share) return "inlier share";
  if (std::isfinite(f.residual) && f.residual > o.health_max_residual) return "residual";
  if (std::isfinite(f.depth_coverage) && f.depth_coverage < o.health_min_depth_coverage) return "depth coverage";
  if (f.dropped_before > o.health_max_frame_gap) return "frame gap";
  if (f.keyframe_overdue_frames > o.min_num_mapped + 1 && f.keyframe_overdue_s > o.health_max_keyframe_overdue_s)
    return "keyframe overdue";
  return nullptr;
}

bool DepthRatioBad(float ratio, const Options& o) {
  return std::isfinite(ratio) && std::abs(ratio - 1.0) > o.health_max_depth_ratio_error;
}

bool DepthCheckWeak(float share, const Options& o) {
  return std::isfinite(share) && share < o.health_min_depth_check_share;
}

namespace {

// Calls f(first, last) (indices, inclusive) for each maximal run of equal verdicts.
template <typename F>
void ForEachRun(const std::vector<HealthVerdict>& v, F&& f) {
  for (size_t i = 0; i < v.size();) {
    size_t j = i;
    while (j < v.size() && v[j] == v[i]) ++j;
    f(i, j - 1);
    i = j;
  }
}

bool IsSegment(HealthVerdict v, size_t len, const Options& o) {
  return v == HealthVerdict::kLost ||
         (v == HealthVerdict::kDegraded && len >= static_cast<size_t>(o.health_min_segment_frames));
}

}  // namespace

HealthReport AssessHealth(const std::vector<FrameHealth>& frames, const std::vector<KeyframeHealth>& keyframes,
                          const Options& o) {
  HealthReport r;
  std::map<int, const char*> kf_bad;  // keyframe -> why its frames are degraded
  std::vector<double> ratios, shares;
  for (const auto& k : keyframes) {
    if (std::isfinite(k.depth_check_share)) shares.push_back(k.depth_check_share);
    if (DepthCheckWeak(k.depth_check_share, o)) {
      // The carried-over depth is the parent's final map: both tracked on unchecked depth.
      ++r.depth_weak_keyframes;
      kf_bad[k.keyframe_id] = kf_bad[k.parent] = "depth unchecked by stereo";
    }
    if (!std::isfinite(k.depth_ratio)) continue;
    ratios.push_back(k.depth_ratio);
    if (DepthRatioBad(k.depth_ratio, o)) {
      ++r.depth_bad_keyframes;
      kf_bad[k.keyframe_id] = "keyframe depth ratio";
    }
  }
  r.depth_checked_keyframes = static_cast<int>(ratios.size());
  if (!ratios.empty()) {
    r.depth_ratio_median = Median(ratios);
    r.depth_ratio_min = *std::min_element(ratios.begin(), ratios.end());
    r.depth_ratio_max = *std::max_element(ratios.begin(), ratios.end());
  }
  if (!shares.empty()) {
    r.depth_check_share_median = Median(shares);
    r.depth_check_share_min = *std::min_element(shares.begin(), shares.end());
  }

  // First pass, per frame: verdict and the first failed criterion.
  std::vector<HealthVerdict>& v = r.frame_verdicts;
  std::vector<const char*> reason(frames.size(), nullptr);
  v.assign(frames.size(), HealthVerdict::kOk);
  double sr = 0, si = 0, sc = 0;
  int n = 0;
  int reloc_kf = -1;  // keyframe of the last relocalisation, until tracking leaves it
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameHealth& f = frames[i];
    if (f.lost) {
      v[i] = HealthVerdict::kLost;
      reason[i] = "tracking lost";
      continue;
    }
    const char* why = FrameCriterion(f, o);
    if (!why)
      if (auto it = kf_bad.find(f.keyframe_id); it != kf_bad.end()) why = it->second;
    if (!why && (f.relocalized || (f.keyframe_id == reloc_kf && reloc_kf >= 0))) why = "relocalised";
    reloc_kf = f.relocalized ? f.keyframe_id : (f.keyframe_id == reloc_kf ? reloc_kf : -1);
    if (why) {
      v[i] = HealthVerdict::kDegraded;
      reason[i] = why;
    }
    if (std::isfinite(f.residual) && std::isfinite(f.inlier_share) && std::isfinite(f.depth_coverage)) {
      sr += f.residual;
      si += f.inlier_share;
      sc += f.depth_coverage;
      ++n;
    }
  }
  // The first pass's segments, before the rules below widen them.
  std::vector<std::pair<size_t, size_t>> first_runs;
  ForEachRun(v, [&](size_t i0, size_t i1) {
    if (IsSegment(v[i0], i1 - i0 + 1, o)) first_runs.emplace_back(i0, i1);
  });
  // Keyframes made from a frame that failed a criterion taint the frames tracked against them.
  {
    std::map<int, size_t> index_of_frame;
    for (size_t i = 0; i < frames.size(); ++i) index_of_frame[frames[i].frame_id] = i;
    std::set<int> kf_from_bad_frame;
    for (const auto& k : keyframes)
      if (auto it = index_of_frame.find(k.frame_id); it != index_of_frame.end() && v[it->second] != HealthVerdict::kOk)
        kf_from_bad_frame.insert(k.keyframe_id);
    for (size_t i = 0; i < frames.size(); ++i)
      if (v[i] == HealthVerdict::kOk && kf_from_bad_frame.count(frames[i].keyframe_id)) {
        v[i] = HealthVerdict::kDegraded;
        reason[i] = "keyframe made from a degraded frame";
      }
  }
  // A segment's drift stays in everything after it unless the graph links across it.
  for (const auto& [i0, i1] : first_runs) {
    const int f0 = frames[i0].frame_id, f1 = frames[i1].frame_id;
    std::set<int> before;
    for (const auto& k : keyframes)
      if (k.frame_id < f0) before.insert(k.keyframe_id);
    bool anchored = false;
    for (const auto& k : keyframes)
      if (k.frame_id > f1)
        for (int l : k.linked) anchored |= before.count(l) > 0;
    if (anchored) continue;
    for (size_t i = i1 + 1; i < frames.size(); ++i)
      if (v[i] == HealthVerdict::kOk) {
        v[i] = HealthVerdict::kDegraded;
        reason[i] = "drift since a degraded segment";
      }
    break;  // everything after is flagged already
  }
  if (n > 0) {
    r.mean_residual = sr / n;
    r.mean_inlier_share = si / n;
    r.mean_depth_coverage = sc / n;
  }
  r.frames = static_cast<int>(frames.size());
  ForEachRun(v, [&](size_t i0, size_t i1) {
    const size_t len = i1 - i0 + 1;
    (v[i0] == HealthVerdict::kOk         ? r.frames_ok
     : v[i0] == HealthVerdict::kDegraded ? r.frames_degraded
                                         : r.frames_lost) += static_cast<int>(len);
    if (!IsSegment(v[i0], len, o)) return;
    std::map<std::string, int> count;
    for (size_t i = i0; i <= i1; ++i)
      if (reason[i]) ++count[reason[i]];
    HealthSegment s;
    s.verdict = v[i0];
    s.first_frame = frames[i0].frame_id;
    s.last_frame = frames[i1].frame_id;
    s.t0 = frames[i0].timestamp;
    s.t1 = frames[i1].timestamp;
    s.reason = std::max_element(count.begin(), count.end(), [](const auto& a, const auto& b) {
                 return a.second < b.second;
               })->first;
    r.segments.push_back(s);
    if (s.verdict == HealthVerdict::kLost)
      r.verdict = HealthVerdict::kLost;
    else if (r.verdict == HealthVerdict::kOk)
      r.verdict = HealthVerdict::kDegraded;
  });
  return r;
}

std::string FrameHealthCsv(const std::vector<FrameHealth>& frames, const HealthReport& report) {
  std::ostringstream o;
  o << "frame_id,timestamp,keyframe_id,verdict,lost,relocalized,dropped_before,residual,inlier_share,point_usage,"
       "depth_coverage,keyframe_overdue_frames,keyframe_overdue_s\n";
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameHealth& f = frames[i];
    const HealthVerdict v = i < report.frame_verdicts.size() ? report.frame_verdicts[i] : HealthVerdict::kOk;
    char t[32];
    std::snprintf(t, sizeof t, "%.6f", f.timestamp);
    o << f.frame_id << ',' << t << ',' << f.keyframe_id << ',' << ToString(v) << ',' << f.lost << ',' << f.relocalized
      << ',' << f.dropped_before << ',' << Num(f.residual) << ',' << Num(f.inlier_share) << ',' << Num(f.point_usage)
      << ',' << Num(f.depth_coverage) << ',' << f.keyframe_overdue_frames << ',' << Num(f.keyframe_overdue_s) << '\n';
  }
  return o.str();
}

std::string HealthReport::Json() const {
  std::ostringstream o;
  o << "{\"verdict\": \"" << ToString(verdict) << "\", \"frames\": " << frames << ", \"frames_ok\": " << frames_ok
    << ", \"frames_degraded\": " << frames_degraded << ", \"frames_lost\": " << frames_lost
    << ", \"mean_residual\": " << Num(mean_residual) << ", \"mean_inlier_share\": " << Num(mean_inlier_share)
    << ", \"mean_depth_coverage\": " << Num(mean_depth_coverage)
    << ", \"keyframe_depth_check\": {\"keyframes\": " << depth_checked_keyframes << ", \"bad\": " << depth_bad_keyframes
    << ", \"ratio_median\": " << Num(depth_ratio_median) << ", \"ratio_min\": " << Num(depth_ratio_min)
    << ", \"ratio_max\": " << Num(depth_ratio_max) << ", \"weak\": " << depth_weak_keyframes
    << ", \"share_median\": " << Num(depth_check_share_median) << ", \"share_min\": " << Num(depth_check_share_min)
    << "}, \"segments\": [";
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& s = segments[i];
    o << (i ? ", " : "") << "{\"verdict\": \"" << ToString(s.verdict) << "\", \"first_frame\": " << s.first_frame
      << ", \"last_frame\": " << s.last_frame << ", \"t0\": " << Num(s.t0) << ", \"t1\": " << Num(s.t1)
      << ", \"reason\": \"" << JsonEscape(s.reason) << "\"}";
  }
  o << "]}";
  return o.str();
}

std::string HealthReport::Warning() const {
  if (verdict == HealthVerdict::kOk) return {};
  std::ostringstream o;
  o << "tracking health " << ToString(verdict) << ": " << frames_degraded << " degraded and " << frames_lost
    << " lost of " << frames << " frames in " << segments.size() << " segment(s)";
  if (!segments.empty())
    o << ", first at t " << Num(segments.front().t0) << "-" << Num(segments.front().t1) << " s ("
      << segments.front().reason << ")";
  if (depth_bad_keyframes > 0)
    o << "; " << depth_bad_keyframes << " of " << depth_checked_keyframes
      << " keyframes disagree with stereo on depth (ratio " << Num(depth_ratio_min) << "-" << Num(depth_ratio_max)
      << "): scale suspect";
  if (depth_weak_keyframes > 0)
    o << "; on " << depth_weak_keyframes << " keyframes stereo checks only " << Num(depth_check_share_min)
      << "+ of the depth tracking used: scale unchecked";
  return o.str();
}

}  // namespace serdp::lsdslam
