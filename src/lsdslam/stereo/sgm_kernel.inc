// SGM path aggregation and winner-takes-all (Hirschmueller 2008), included by sgm_sse2.cpp and
// sgm_avx2.cpp with SERDP_SGM_NS (and SERDP_SGM_AVX2) set. int16 lanes along d.
#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "lsdslam/stereo/sgm_kernel.h"

namespace serdp::lsdslam::stereo::sgm_detail::SERDP_SGM_NS {
namespace {

inline int HMin128(__m128i m) {
  m = _mm_min_epi16(m, _mm_shuffle_epi32(m, 0x4E));
  m = _mm_min_epi16(m, _mm_shuffle_epi32(m, 0xB1));
  m = _mm_min_epi16(m, _mm_shufflelo_epi16(m, 0xB1));
  return static_cast<std::int16_t>(_mm_cvtsi128_si32(m) & 0xffff);
}

#ifdef SERDP_SGM_AVX2
using V = __m256i;
constexpr int kL = 16;
inline V LoadV(const std::int16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
inline void StoreV(std::int16_t* p, V v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }
inline V LoadCost(const std::uint8_t* p) {
  return _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
}
inline V Set1(int v) { return _mm256_set1_epi16(static_cast<short>(v)); }
inline V Adds(V a, V b) { return _mm256_adds_epi16(a, b); }
inline V Subs(V a, V b) { return _mm256_subs_epi16(a, b); }
inline V Min(V a, V b) { return _mm256_min_epi16(a, b); }
inline int HMin(V v) { return HMin128(_mm_min_epi16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1))); }
inline unsigned EqMask(V a, V b) { return static_cast<unsigned>(_mm256_movemask_epi8(_mm256_cmpeq_epi16(a, b))); }
#else
using V = __m128i;
constexpr int kL = 8;
inline V LoadV(const std::int16_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }
inline void StoreV(std::int16_t* p, V v) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), v); }
inline V LoadCost(const std::uint8_t* p) {
  return _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)), _mm_setzero_si128());
}
inline V Set1(int v) { return _mm_set1_epi16(static_cast<short>(v)); }
inline V Adds(V a, V b) { return _mm_adds_epi16(a, b); }
inline V Subs(V a, V b) { return _mm_subs_epi16(a, b); }
inline V Min(V a, V b) { return _mm_min_epi16(a, b); }
inline int HMin(V v) { return HMin128(v); }
inline unsigned EqMask(V a, V b) { return static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi16(a, b))); }
#endif

constexpr int kPad = 16;  // kFar sentinels before and after each vector (d = -1 and d = dp)

}  // namespace

void AggregatePass(const Volume& v, bool forward, std::int16_t* out) {
  const int w = v.w, h = v.h, dp = v.dp, stride = dp + 2 * kPad;
  const int s = forward ? 1 : -1;
  // Rows of path costs for the three directions from the previous row (diagonal, vertical,
  // anti-diagonal), previous and current; slots 0 and w + 1 are outside the image (zero cost:
  // a path starts there with Lr = C).
  const size_t row_len = static_cast<size_t>(w + 2) * stride;
  std::vector<std::int16_t> rows(6 * row_len, kFar), horiz(2 * static_cast<size_t>(stride), kFar);
  for (size_t slot = 0; slot < 6 * static_cast<size_t>(w + 2); ++slot)
    std::fill_n(rows.data() + slot * stride + kPad, dp, std::int16_t{0});
  std::vector<std::int16_t> mins(6 * static_cast<size_t>(w + 2), 0);
  std::int16_t* prev[3] = {rows.data(), rows.data() + row_len, rows.data() + 2 * row_len};
  std::int16_t* cur[3] = {rows.data() + 3 * row_len, rows.data() + 4 * row_len, rows.data() + 5 * row_len};
  std::int16_t* prev_min[3] = {mins.data(), mins.data() + (w + 2), mins.data() + 2 * (w + 2)};
  std::int16_t* cur_min[3] = {mins.data() + 3 * (w + 2), mins.data() + 4 * (w + 2), mins.data() + 5 * (w + 2)};
  std::array<std::int16_t, 256> p2_of;  // P2 by |intensity step|
  for (int g = 0; g < 256; ++g)
    p2_of[static_cast<size_t>(g)] =
        static_cast<std::int16_t>(v.p2_grad > 0 ? std::max(v.p1 + 1, v.p2 * v.p2_grad / (v.p2_grad + g)) : v.p2);
  const V vp1 = Set1(v.p1);
  for (int yi = 0; yi < h; ++yi) {
    const int y = forward ? yi : h - 1 - yi;
    const int py = y - s;  // previous row in scan order
    const bool has_prev_row = yi > 0;
    std::int16_t* hprev = horiz.data() + kPad;
    std::int16_t* hcur = horiz.data() + stride + kPad;
    std::fill_n(hprev, dp, std::int16_t{0});
    int hmin = 0;
    const std::uint8_t* g_row = v.guide ? v.guide + static_cast<size_t>(y) * w : nullptr;
    const std::uint8_t* g_prev = v.guide && has_prev_row ? v.guide + static_cast<size_t>(py) * w : nullptr;
    for (int xi = 0; xi < w; ++xi) {
      const int x = forward ? xi : w - 1 - xi;
      const int slot = x + 1;
      // Previous pixel of each path: same row (x - s), previous row at x - s, x, x + s.
      const std::int16_t* pp[4] = {hprev, prev[0] + static_cast<size_t>(slot - s) * stride + kPad,
                                   prev[1] + static_cast<size_t>(slot) * stride + kPad,
                                   prev[2] + static_cast<size_t>(slot + s) * stride + kPad};
      std::int16_t* cp[4] = {hcur, cur[0] + static_cast<size_t>(slot) * stride + kPad,
                             cur[1] + static_cast<size_t>(slot) * stride + kPad,
                             cur[2] + static_cast<size_t>(slot) * stride + kPad};
      const int pm[4] = {hmin, prev_min[0][slot - s], prev_min[1][slot], prev_min[2][slot + s]};
      int p2[4] = {v.p2, v.p2, v.p2, v.p2};
      if (g_row) {
        const int gi = g_row[x];
        auto step = [&](const std::uint8_t* r, int xx) {
          return r && xx >= 0 && xx < w ? p2_of[static_cast<size_t>(std::abs(gi - r[xx]))] : v.p2;
        };
        p2[0] = xi > 0 ? step(g_row, x - s) : v.p2;
        p2[1] = step(g_prev, x - s);
        p2[2] = step(g_prev, x);
        p2[3] = step(g_prev, x + s);
      }
      V vmin[4], vp2[4], acc[4];
      for (int k = 0; k < 4; ++k) {
        vmin[k] = Set1(pm[k]);
        vp2[k] = Set1(pm[k] + p2[k]);
        acc[k] = Set1(kFar);
      }
      const std::uint8_t* c = v.cost + (static_cast<size_t>(y) * w + x) * dp;
      std::int16_t* o = out + (static_cast<size_t>(y) * w + x) * dp;
      for (int j = 0; j < dp; j += kL) {
        const V cj = LoadCost(c + j);
        V sum = Set1(0);
        for (int k = 0; k < 4; ++k) {
          const std::int16_t* p = pp[k] + j;
          const V m = Min(Min(LoadV(p), Adds(LoadV(p - 1), vp1)), Min(Adds(LoadV(p + 1), vp1), vp2[k]));
          const V lr = Subs(Adds(cj, m), vmin[k]);
          StoreV(cp[k] + j, lr);
          acc[k] = Min(acc[k], lr);
          sum = Adds(sum, lr);
        }
        StoreV(o + j, sum);
      }
      hmin = HMin(acc[0]);
      for (int k = 1; k < 4; ++k) cur_min[k - 1][slot] = static_cast<std::int16_t>(HMin(acc[k]));
      std::swap(hprev, hcur);
    }
    for (int k = 0; k < 3; ++k) {
      std::swap(prev[k], cur[k]);
      std::swap(prev_min[k], cur_min[k]);
    }
  }
}

void WtaRow(const std::int16_t* fwd, const std::int16_t* bwd, int w, int dp, int d_count, int margin, WtaPixel* out) {
  std::vector<std::int16_t> tmp_buf(static_cast<size_t>(dp) + 2 * kPad, kFar);
  std::int16_t* tmp = tmp_buf.data() + kPad;
  const V far = Set1(kFar);
  for (int x = 0; x < w; ++x) {
    WtaPixel& r = out[x];
    r = WtaPixel{};
    const int d_end = std::min(d_count, x - margin + 1);
    if (d_end < 3) continue;
    const std::int16_t* f = fwd + static_cast<size_t>(x) * dp;
    const std::int16_t* b = bwd + static_cast<size_t>(x) * dp;
    const int n = (d_end + kL - 1) / kL * kL;
    for (int j = 0; j < n; j += kL) StoreV(tmp + j, Adds(LoadV(f + j), LoadV(b + j)));
    for (int d = d_end; d < n + kL && d < dp + kPad; ++d) tmp[d] = kFar;
    V m = far;
    for (int j = 0; j < n; j += kL) m = Min(m, LoadV(tmp + j));
    const int best = HMin(m);
    const V vb = Set1(best);
    int d1 = 0;
    for (int j = 0; j < n; j += kL) {
      const unsigned mask = EqMask(LoadV(tmp + j), vb);
      if (mask) {
        d1 = j + __builtin_ctz(mask) / 2;
        break;
      }
    }
    r.d = static_cast<std::int16_t>(d1);
    r.best = static_cast<std::int16_t>(best);
    r.left = d1 > 0 ? tmp[d1 - 1] : kFar;
    r.right = tmp[d1 + 1];
    tmp[d1] = kFar;
    if (d1 > 0) tmp[d1 - 1] = kFar;
    tmp[d1 + 1] = kFar;
    m = far;
    for (int j = 0; j < n; j += kL) m = Min(m, LoadV(tmp + j));
    r.second = static_cast<std::int16_t>(HMin(m));
  }
}

}  // namespace serdp::lsdslam::stereo::sgm_detail::SERDP_SGM_NS
