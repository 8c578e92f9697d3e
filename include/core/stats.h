#pragma once
// Order statistics of a sample, the one definition the library's medians and quantiles use.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace serdp {

// The element of rank floor(q * n) (clamped to n - 1) of the sample: q = 0.5 is the upper
// median. NaN when the sample is empty. Takes a copy (nth_element reorders it).
template <class T>
double Quantile(std::vector<T> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]);
}

template <class T>
double Median(std::vector<T> v) {
  return Quantile(std::move(v), 0.5);
}

}  // namespace serdp
