#include "eval/association.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::eval {
namespace {

// Index of the first minimum of |stamps[k] + offset - t| (numpy argmin semantics).
class NearestFinder {
 public:
  NearestFinder(const std::vector<double>& stamps, double offset) : offset_(offset) {
    shifted_.reserve(stamps.size());
    for (double s : stamps) shifted_.push_back(s + offset_);
    sorted_ = std::is_sorted(shifted_.begin(), shifted_.end());
  }

  // Returns the index and |diff|.
  std::pair<size_t, double> Find(double t) const {
    if (!sorted_) {
      size_t best = 0;
      double bd = std::abs(shifted_[0] - t);
      for (size_t k = 1; k < shifted_.size(); ++k) {
        const double d = std::abs(shifted_[k] - t);
        if (d < bd) bd = d, best = k;
      }
      return {best, bd};
    }
    auto it = std::lower_bound(shifted_.begin(), shifted_.end(), t);
    size_t hi = static_cast<size_t>(it - shifted_.begin());
    // Candidates: the last value below t (first of its run of equal values) and the first >= t.
    size_t best = hi < shifted_.size() ? hi : shifted_.size() - 1;
    double bd = std::abs(shifted_[best] - t);
    if (hi > 0) {
      size_t lo = hi - 1;
      while (lo > 0 && shifted_[lo - 1] == shifted_[lo]) --lo;
      const double d = std::abs(shifted_[lo] - t);
      if (d <= bd) bd = d, best = lo;  // ties go to the lower index, as argmin does
    }
    return {best, bd};
  }

 private:
  double offset_;
  std::vector<double> shifted_;
  bool sorted_ = true;
};

// For each stamp of `a`, the nearest index in `b` (shifted by offset) within max_diff.
std::vector<std::pair<size_t, size_t>> MatchOneWay(const std::vector<double>& a, const std::vector<double>& b,
                                                   double max_diff, double offset) {
  std::vector<std::pair<size_t, size_t>> out;
  if (a.empty() || b.empty()) return out;
  NearestFinder finder(b, offset);
  for (size_t i = 0; i < a.size(); ++i) {
    auto [j, d] = finder.Find(a[i]);
    if (d <= max_diff) out.emplace_back(i, j);
  }
  return out;
}

}  // namespace

void AssociationOptions::Validate() const {
  SERDP_CHECK_ARG(max_diff >= 0 && std::isfinite(max_diff), "association max_diff must be >= 0 s, got ", max_diff);
  SERDP_CHECK_ARG(std::isfinite(offset), "association offset must be finite");
}

void AssociationOptions::Describe(YamlWriter& y) const {
  y.Field("max_diff", max_diff);
  y.Field("offset", offset);
}

std::vector<std::pair<size_t, size_t>> AssociateStamps(const std::vector<double>& stamps_1,
                                                       const std::vector<double>& stamps_2,
                                                       const AssociationOptions& options) {
  options.Validate();
  const bool second_longer = stamps_2.size() > stamps_1.size();
  const auto& shorter = second_longer ? stamps_1 : stamps_2;
  const auto& longer = second_longer ? stamps_2 : stamps_1;
  // The offset applies to track 2, whichever side it is on.
  const double off_long = second_longer ? options.offset : -options.offset;

  // Pass 1: shorter -> longer.
  auto first = MatchOneWay(shorter, longer, options.max_diff, off_long);
  std::vector<double> long_reduced;
  std::vector<size_t> long_ids;
  for (auto [s, l] : first) {
    long_ids.push_back(l);
    long_reduced.push_back(longer[l]);
  }
  // Pass 2: reduced longer -> shorter.
  auto second = MatchOneWay(long_reduced, shorter, options.max_diff, -off_long);
  std::vector<std::pair<size_t, size_t>> out;
  out.reserve(second.size());
  for (auto [k, s] : second) {
    const size_t l = long_ids[k];
    out.emplace_back(second_longer ? s : l, second_longer ? l : s);
  }
  return out;
}

}  // namespace serdp::eval
