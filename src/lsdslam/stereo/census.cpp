#include "lsdslam/stereo/census.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace serdp::lsdslam::stereo::detail {

cv::Mat Census(const cv::Mat& grey) {
  cv::Mat out(grey.size(), CV_64FC1, cv::Scalar(0));  // 64-bit storage for the bit strings
  const int w = grey.cols, h = grey.rows;
  const int n = w - 2 * kCensusRx;
  if (n <= 0) return out;
  tbb::parallel_for(tbb::blocked_range<int>(kCensusRy, std::max(kCensusRy, h - kCensusRy)), [&](const auto& r) {
    // Eight bits per byte plane: the compare-and-shift loop then runs 16 pixels per SSE op.
    const int len = n;  // a local: stores through uint8_t* may alias captured variables
    std::vector<std::uint8_t> planes(static_cast<size_t>(len) * 8);
    for (int y = r.begin(); y != r.end(); ++y) {
      std::fill(planes.begin(), planes.end(), 0);
      const std::uint8_t* __restrict c = grey.ptr<std::uint8_t>(y) + kCensusRx;
      int bit = 0;
      for (int dy = -kCensusRy; dy <= kCensusRy; ++dy) {
        for (int dx = -kCensusRx; dx <= kCensusRx; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const std::uint8_t* __restrict nb = grey.ptr<std::uint8_t>(y + dy) + kCensusRx + dx;
          std::uint8_t* __restrict b = planes.data() + static_cast<size_t>(bit / 8) * static_cast<size_t>(len);
          for (int x = 0; x < len; ++x) b[x] = static_cast<std::uint8_t>((b[x] << 1) | (nb[x] > c[x] ? 1 : 0));
          ++bit;
        }
      }
      std::uint64_t* __restrict o = out.ptr<std::uint64_t>(y) + kCensusRx;
      const std::uint8_t* __restrict pl = planes.data();
      for (int x = 0; x < len; ++x) {
        std::uint64_t v = 0;
        for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(pl[k * len + x]) << (8 * k);
        o[x] = v;
      }
    }
  });
  return out;
}

}  // namespace serdp::lsdslam::stereo::detail
