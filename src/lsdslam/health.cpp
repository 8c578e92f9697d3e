#include "lsdslam/health.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "core/json.h"

namespace serdp::lsdslam {

namespace {

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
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

HealthReport AssessHealth(const std::vector<FrameHealth>& frames, const std::vector<KeyframeHealth>& keyframes,
                          const Options& o) {
  HealthReport r;
  std::map<int, bool> kf_bad;
  std::vector<double> ratios;
  for (const auto& k : keyframes) {
    if (!std::isfinite(k.depth_ratio)) continue;
    ratios.push_back(k.depth_ratio);
    const bool bad = std::abs(k.depth_ratio - 1.0) > o.health_max_depth_ratio_error;
    kf_bad[k.keyframe_id] = bad;
    r.depth_bad_keyframes += bad;
  }
  r.depth_checked_keyframes = static_cast<int>(ratios.size());
  if (!ratios.empty()) {
    r.depth_ratio_median = Median(ratios);
    r.depth_ratio_min = *std::min_element(ratios.begin(), ratios.end());
    r.depth_ratio_max = *std::max_element(ratios.begin(), ratios.end());
  }

  // Per frame: verdict and the first failed criterion.
  struct Class {
    HealthVerdict v;
    const char* reason;
  };
  std::vector<Class> cls;
  double sr = 0, si = 0, sc = 0;
  int n = 0;
  int reloc_kf = -1;  // keyframe of the last relocalisation, until tracking leaves it
  for (const auto& f : frames) {
    if (f.lost) {
      cls.push_back({HealthVerdict::kLost, "tracking lost"});
      continue;
    }
    const char* reason = nullptr;
    if (std::isfinite(f.inlier_share) && f.inlier_share < o.health_min_inlier_share)
      reason = "inlier share";
    else if (std::isfinite(f.residual) && f.residual > o.health_max_residual)
      reason = "residual";
    else if (std::isfinite(f.depth_coverage) && f.depth_coverage < o.health_min_depth_coverage)
      reason = "depth coverage";
    else if (f.dropped_before > o.health_max_frame_gap)
      reason = "frame gap";
    else if (auto it = kf_bad.find(f.keyframe_id); it != kf_bad.end() && it->second)
      reason = "keyframe depth ratio";
    else if (f.relocalized || (f.keyframe_id == reloc_kf && reloc_kf >= 0))
      reason = "relocalised";
    reloc_kf = f.relocalized ? f.keyframe_id : (f.keyframe_id == reloc_kf ? reloc_kf : -1);
    cls.push_back({reason ? HealthVerdict::kDegraded : HealthVerdict::kOk, reason});
    if (std::isfinite(f.residual) && std::isfinite(f.inlier_share) && std::isfinite(f.depth_coverage)) {
      sr += f.residual;
      si += f.inlier_share;
      sc += f.depth_coverage;
      ++n;
    }
  }
  // Keyframes made from a frame that failed a criterion taint the frames tracked against them.
  std::vector<HealthVerdict> first_pass;
  {
    std::map<int, size_t> index_of_frame;
    for (size_t i = 0; i < frames.size(); ++i) index_of_frame[frames[i].frame_id] = i;
    std::map<int, bool> kf_from_bad_frame;
    for (const auto& k : keyframes)
      if (auto it = index_of_frame.find(k.frame_id); it != index_of_frame.end())
        kf_from_bad_frame[k.keyframe_id] = cls[it->second].v != HealthVerdict::kOk;
    std::vector<Class> out = cls;
    for (const auto& c : cls) first_pass.push_back(c.v);
    for (size_t i = 0; i < frames.size(); ++i) {
      if (cls[i].v != HealthVerdict::kOk) continue;
      if (auto it = kf_from_bad_frame.find(frames[i].keyframe_id); it != kf_from_bad_frame.end() && it->second)
        out[i] = {HealthVerdict::kDegraded, "keyframe made from a degraded frame"};
    }
    cls = std::move(out);
  }
  // A segment's drift stays in everything after it unless the graph links across it.
  {
    std::vector<std::pair<size_t, size_t>> runs;  // first-pass degraded / lost runs worth a segment
    for (size_t i = 0; i < frames.size();) {
      size_t j = i;
      while (j < frames.size() && first_pass[j] == first_pass[i]) ++j;
      const int len = static_cast<int>(j - i);
      if (first_pass[i] == HealthVerdict::kLost ||
          (first_pass[i] == HealthVerdict::kDegraded && len >= o.health_min_segment_frames))
        runs.emplace_back(i, j - 1);
      i = j;
    }
    for (const auto& [i0, i1] : runs) {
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
        if (cls[i].v == HealthVerdict::kOk) cls[i] = {HealthVerdict::kDegraded, "drift since a degraded segment"};
      break;  // everything after is flagged already
    }
  }
  if (n > 0) {
    r.mean_residual = sr / n;
    r.mean_inlier_share = si / n;
    r.mean_depth_coverage = sc / n;
  }
  r.frames = static_cast<int>(frames.size());
  for (const auto& c : cls) r.frame_verdicts.push_back(c.v);
  for (size_t i = 0; i < frames.size();) {
    const HealthVerdict v = cls[i].v;
    size_t j = i;
    std::map<std::string, int> reasons;
    while (j < frames.size() && cls[j].v == v) {
      if (cls[j].reason) ++reasons[cls[j].reason];
      ++j;
    }
    const int len = static_cast<int>(j - i);
    if (v == HealthVerdict::kOk) r.frames_ok += len;
    if (v == HealthVerdict::kDegraded) r.frames_degraded += len;
    if (v == HealthVerdict::kLost) r.frames_lost += len;
    if (v == HealthVerdict::kLost || (v == HealthVerdict::kDegraded && len >= o.health_min_segment_frames)) {
      HealthSegment s;
      s.verdict = v;
      s.first_frame = frames[i].frame_id;
      s.last_frame = frames[j - 1].frame_id;
      s.t0 = frames[i].timestamp;
      s.t1 = frames[j - 1].timestamp;
      s.reason = std::max_element(reasons.begin(), reasons.end(), [](const auto& a, const auto& b) {
                   return a.second < b.second;
                 })->first;
      r.segments.push_back(s);
      if (v == HealthVerdict::kLost)
        r.verdict = HealthVerdict::kLost;
      else if (r.verdict == HealthVerdict::kOk)
        r.verdict = HealthVerdict::kDegraded;
    }
    i = j;
  }
  return r;
}

std::string HealthReport::Json() const {
  std::ostringstream o;
  o << "{\"verdict\": \"" << ToString(verdict) << "\", \"frames\": " << frames << ", \"frames_ok\": " << frames_ok
    << ", \"frames_degraded\": " << frames_degraded << ", \"frames_lost\": " << frames_lost
    << ", \"mean_residual\": " << Num(mean_residual) << ", \"mean_inlier_share\": " << Num(mean_inlier_share)
    << ", \"mean_depth_coverage\": " << Num(mean_depth_coverage)
    << ", \"keyframe_depth_check\": {\"keyframes\": " << depth_checked_keyframes << ", \"bad\": " << depth_bad_keyframes
    << ", \"ratio_median\": " << Num(depth_ratio_median) << ", \"ratio_min\": " << Num(depth_ratio_min)
    << ", \"ratio_max\": " << Num(depth_ratio_max) << "}, \"segments\": [";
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
  return o.str();
}

}  // namespace serdp::lsdslam
