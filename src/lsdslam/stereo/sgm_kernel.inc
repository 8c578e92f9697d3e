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
inline V Gt(V a, V b) { return _mm256_cmpgt_epi16(a, b); }
inline V Eq(V a, V b) { return _mm256_cmpeq_epi16(a, b); }
inline V Blend(V a, V b, V mask) { return _mm256_blendv_epi8(a, b, mask); }  // mask ? b : a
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
inline V Gt(V a, V b) { return _mm_cmpgt_epi16(a, b); }
inline V Eq(V a, V b) { return _mm_cmpeq_epi16(a, b); }
inline V Blend(V a, V b, V mask) { return _mm_or_si128(_mm_and_si128(mask, b), _mm_andnot_si128(mask, a)); }
#endif

constexpr int kPad = 16;                    // kFar sentinels before and after each vector (d = -1 and d = dp)
constexpr std::uint8_t kInvalidCost = 127;  // d beyond the right image: never preferred

// Costs of row y: the Hamming distance of the census strings, d fastest.
#ifdef SERDP_SGM_AVX2
// AVX2: 32 disparities at a time from byte planes of the right row stored mirrored (so that
// d increases with the address), popcount by nibble lookup.
class CostRows {
 public:
  explicit CostRows(const Stripe& s) : s_(s), planes_(8 * Stride(s), 0) {}
  void Row(int y, std::uint8_t* out) {
    const int w = s_.w, stride = Stride(s_);
    const std::uint64_t* L = s_.census_left + static_cast<size_t>(y) * w;
    const std::uint64_t* R = s_.census_right + static_cast<size_t>(y) * w;
    for (int i = 0; i < w; ++i) {
      const std::uint64_t v = R[w - 1 - i];
      for (int k = 0; k < 8; ++k)
        planes_[static_cast<size_t>(k) * stride + i] = static_cast<std::uint8_t>(v >> (8 * k));
    }
    const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2,
                                         2, 3, 2, 3, 3, 4);
    const __m256i low = _mm256_set1_epi8(0x0f);
    for (int x = 0; x < w; ++x) {
      std::uint8_t* c = out + static_cast<size_t>(x) * s_.dp;
      const int d_end = std::clamp(x - s_.margin + 1, 0, s_.d_count);
      __m256i lb[8];
      for (int k = 0; k < 8; ++k) lb[k] = _mm256_set1_epi8(static_cast<char>(L[x] >> (8 * k)));
      const std::uint8_t* base = planes_.data() + (w - 1 - x);
      for (int d0 = 0; d0 < d_end; d0 += 32) {
        __m256i acc = _mm256_setzero_si256();
        for (int k = 0; k < 8; ++k) {
          const __m256i v = _mm256_xor_si256(
              lb[k], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(base + static_cast<size_t>(k) * stride + d0)));
          acc = _mm256_add_epi8(
              acc, _mm256_add_epi8(_mm256_shuffle_epi8(lut, _mm256_and_si256(v, low)),
                                   _mm256_shuffle_epi8(lut, _mm256_and_si256(_mm256_srli_epi16(v, 4), low))));
        }
        if (d0 + 32 <= s_.dp)
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(c + d0), acc);
        else
          _mm_storeu_si128(reinterpret_cast<__m128i*>(c + d0), _mm256_castsi256_si128(acc));
      }
      std::fill(c + d_end, c + s_.dp, kInvalidCost);
    }
  }

 private:
  static int Stride(const Stripe& s) { return s.w + 64; }
  const Stripe& s_;
  std::vector<std::uint8_t> planes_;
};
#else
class CostRows {
 public:
  explicit CostRows(const Stripe& s) : s_(s) {}
  void Row(int y, std::uint8_t* out) {
    const std::uint64_t* L = s_.census_left + static_cast<size_t>(y) * s_.w;
    const std::uint64_t* R = s_.census_right + static_cast<size_t>(y) * s_.w;
    for (int x = 0; x < s_.w; ++x) {
      std::uint8_t* c = out + static_cast<size_t>(x) * s_.dp;
      const int d_end = std::clamp(x - s_.margin + 1, 0, s_.d_count);
      const std::uint64_t l = L[x];
      for (int d = 0; d < d_end; ++d) c[d] = static_cast<std::uint8_t>(__builtin_popcountll(l ^ R[x - d]));
      std::fill(c + d_end, c + s_.dp, kInvalidCost);
    }
  }

 private:
  const Stripe& s_;
};
#endif

// Path costs of one scan direction: rows for the three paths from the previous row
// (diagonal, vertical, anti-diagonal), previous and current, and the horizontal path's last
// pixel. Slots 0 and w + 1 lie outside the image (zero cost: a path starts there, Lr = C).
class Scan {
 public:
  Scan(int w, int dp) : w_(w), dp_(dp), stride_(dp + 2 * kPad), row_len_(static_cast<size_t>(w + 2) * stride_) {
    rows_.assign(6 * row_len_, kFar);
    horiz_.assign(2 * static_cast<size_t>(stride_), kFar);
    mins_.assign(6 * static_cast<size_t>(w + 2), 0);
    p2_of_.fill(0);
  }

  void Reset(const Stripe& s) {
    for (size_t slot = 0; slot < 6 * static_cast<size_t>(w_ + 2); ++slot)
      std::fill_n(rows_.data() + slot * stride_ + kPad, dp_, std::int16_t{0});
    std::fill(mins_.begin(), mins_.end(), std::int16_t{0});
    for (int k = 0; k < 3; ++k) {
      prev_[k] = rows_.data() + static_cast<size_t>(k) * row_len_;
      cur_[k] = rows_.data() + static_cast<size_t>(3 + k) * row_len_;
      prev_min_[k] = mins_.data() + static_cast<size_t>(k) * (w_ + 2);
      cur_min_[k] = mins_.data() + static_cast<size_t>(3 + k) * (w_ + 2);
    }
    for (int g = 0; g < 256; ++g)
      p2_of_[static_cast<size_t>(g)] =
          static_cast<std::int16_t>(s.p2_grad > 0 ? std::max(s.p1 + 1, s.p2 * s.p2_grad / (s.p2_grad + g)) : s.p2);
  }

  // One row: costs c (w x dp), guide rows of this and the previous row in scan order (prev =
  // nullptr on the first row); the sum of the paths into out (w x dp).
  template <bool kEight>
  __attribute__((noinline)) void Row(const Stripe& s, const std::uint8_t* c_row, const std::uint8_t* g_row,
                                     const std::uint8_t* g_prev, bool forward, std::int16_t* out) {
    const int w = w_, dp = dp_, stride = stride_, sg = forward ? 1 : -1;
    std::int16_t* hprev = horiz_.data() + kPad;
    std::int16_t* hcur = horiz_.data() + stride + kPad;
    std::fill_n(hprev, dp, std::int16_t{0});
    int hmin = 0;
    const V vp1 = Set1(s.p1);
    const bool first_row = g_prev == nullptr;
    for (int xi = 0; xi < w; ++xi) {
      const int x = forward ? xi : w - 1 - xi;
      const int slot = x + 1;
      // Previous pixel of each path: same row (x - sg); previous row at x - sg, x, x + sg.
      const std::int16_t* pp[4] = {hprev, prev_[0] + static_cast<size_t>(slot - sg) * stride + kPad,
                                   prev_[1] + static_cast<size_t>(slot) * stride + kPad,
                                   prev_[2] + static_cast<size_t>(slot + sg) * stride + kPad};
      std::int16_t* cp[4] = {hcur, cur_[0] + static_cast<size_t>(slot) * stride + kPad,
                             cur_[1] + static_cast<size_t>(slot) * stride + kPad,
                             cur_[2] + static_cast<size_t>(slot) * stride + kPad};
      const int pm[4] = {hmin, prev_min_[0][slot - sg], prev_min_[1][slot], prev_min_[2][slot + sg]};
      int p2[4] = {s.p2, s.p2, s.p2, s.p2};
      if (s.p2_grad > 0) {
        const int gi = g_row[x];
        auto step = [&](const std::uint8_t* r, int xx) {
          return r && xx >= 0 && xx < w ? p2_of_[static_cast<size_t>(std::abs(gi - r[xx]))] : s.p2;
        };
        p2[0] = xi > 0 ? step(g_row, x - sg) : s.p2;
        if (!first_row) {
          p2[1] = step(g_prev, x - sg);
          p2[2] = step(g_prev, x);
          p2[3] = step(g_prev, x + sg);
        }
      }
      constexpr int kN = kEight ? 4 : 2;
      constexpr int kDir[4] = {0, kEight ? 1 : 2, 2, 3};  // path k of this mode -> index above
      V vmin[kN], vp2[kN], acc[kN];
      for (int k = 0; k < kN; ++k) {
        vmin[k] = Set1(pm[kDir[k]]);
        vp2[k] = Set1(pm[kDir[k]] + p2[kDir[k]]);
        acc[k] = Set1(kFar);
      }
      const std::uint8_t* c = c_row + static_cast<size_t>(x) * dp;
      std::int16_t* o = out + static_cast<size_t>(x) * dp;
      for (int j = 0; j < dp; j += kL) {
        const V cj = LoadCost(c + j);
        V sum = Set1(0);
        for (int k = 0; k < kN; ++k) {
          const std::int16_t* p = pp[kDir[k]] + j;
          const V m = Min(Min(LoadV(p), Adds(LoadV(p - 1), vp1)), Min(Adds(LoadV(p + 1), vp1), vp2[k]));
          const V lr = Subs(Adds(cj, m), vmin[k]);
          StoreV(cp[kDir[k]] + j, lr);
          acc[k] = Min(acc[k], lr);
          sum = Adds(sum, lr);
        }
        StoreV(o + j, sum);
      }
      hmin = HMin(acc[0]);
      for (int k = 1; k < kN; ++k) cur_min_[kDir[k] - 1][slot] = static_cast<std::int16_t>(HMin(acc[k]));
      std::swap(hprev, hcur);
    }
    for (int k = 0; k < 3; ++k) {
      std::swap(prev_[k], cur_[k]);
      std::swap(prev_min_[k], cur_min_[k]);
    }
  }

 private:
  int w_, dp_, stride_;
  size_t row_len_;
  std::vector<std::int16_t> rows_, horiz_, mins_;
  std::int16_t* prev_[3] = {};
  std::int16_t* cur_[3] = {};
  std::int16_t* prev_min_[3] = {};
  std::int16_t* cur_min_[3] = {};
  std::array<std::int16_t, 256> p2_of_;
};

// Winners of one row from the forward sums and this scan's sums: one pass for the minimum and
// its index (per lane, then across lanes), one for the best cost away from it.
void WtaRow(const Stripe& s, const std::int16_t* fwd, const std::int16_t* bwd, std::int16_t* tmp, WtaPixel* out) {
  const int dp = s.dp;
  const V far = Set1(kFar), step = Set1(kL);
  V iota = Set1(0);
  {
    alignas(32) std::int16_t lanes[kL];
    for (int i = 0; i < kL; ++i) lanes[i] = static_cast<std::int16_t>(i);
    iota = LoadV(lanes);
  }
  for (int x = 0; x < s.w; ++x) {
    WtaPixel& r = out[x];
    r = WtaPixel{};
    const int d_end = std::min(s.d_count, x - s.margin + 1);
    if (d_end < 3) continue;
    const std::int16_t* f = fwd + static_cast<size_t>(x) * dp;
    const std::int16_t* b = bwd + static_cast<size_t>(x) * dp;
    const int n = (d_end + kL - 1) / kL * kL;
    const V last = Set1(d_end - 1);
    V vmin = far, vidx = far, idx = iota;
    for (int j = 0; j < n; j += kL) {
      V t = Adds(LoadV(f + j), LoadV(b + j));
      if (j + kL > d_end) t = Blend(t, far, Gt(idx, last));  // d >= d_end: not searched
      StoreV(tmp + j, t);
      vidx = Blend(vidx, idx, Gt(vmin, t));  // strictly better: the first d wins ties
      vmin = Min(vmin, t);
      idx = Adds(idx, step);
    }
    const int best = HMin(vmin);
    const int d1 = HMin(Blend(far, vidx, Eq(vmin, Set1(best))));
    r.d = static_cast<std::int16_t>(d1);
    r.best = static_cast<std::int16_t>(best);
    r.left = d1 > 0 ? tmp[d1 - 1] : kFar;
    r.right = d1 + 1 < d_end ? tmp[d1 + 1] : kFar;
    tmp[d1] = kFar;
    if (d1 > 0) tmp[d1 - 1] = kFar;
    if (d1 + 1 < n) tmp[d1 + 1] = kFar;
    V m = far;
    for (int j = 0; j < n; j += kL) m = Min(m, LoadV(tmp + j));
    r.second = static_cast<std::int16_t>(HMin(m));
  }
}

// Right-to-left path of one row, added to the other paths' sum of the row (fwd), with each
// pixel's winner taken on the fly: the one pass of the three-path mode needs no cost volume.
class BackwardHorizontal {
 public:
  BackwardHorizontal(const Stripe& s) : s_(s), stride_(s.dp + 2 * kPad) {
    buf_.assign(2 * static_cast<size_t>(stride_), kFar);
    tmp_.assign(static_cast<size_t>(s.dp) + 2 * kPad, kFar);
    for (int g = 0; g < 256; ++g)
      p2_of_[static_cast<size_t>(g)] =
          static_cast<std::int16_t>(s.p2_grad > 0 ? std::max(s.p1 + 1, s.p2 * s.p2_grad / (s.p2_grad + g)) : s.p2);
  }

  void Row(const std::uint8_t* c_row, const std::uint8_t* g_row, const std::int16_t* fwd, WtaPixel* out) {
    const int w = s_.w, dp = s_.dp;
    std::int16_t* prev = buf_.data() + kPad;
    std::int16_t* cur = buf_.data() + stride_ + kPad;
    std::int16_t* tmp = tmp_.data() + kPad;
    std::fill_n(prev, dp, std::int16_t{0});
    int hmin = 0;
    const V vp1 = Set1(s_.p1), far = Set1(kFar), step = Set1(kL);
    V iota;
    {
      alignas(32) std::int16_t lanes[kL];
      for (int i = 0; i < kL; ++i) lanes[i] = static_cast<std::int16_t>(i);
      iota = LoadV(lanes);
    }
    for (int x = w - 1; x >= 0; --x) {
      const int p2 = x < w - 1 ? p2_of_[static_cast<size_t>(std::abs(g_row[x] - g_row[x + 1]))] : s_.p2;
      const V vmin = Set1(hmin), vp2 = Set1(hmin + p2);
      const int d_end = std::min(s_.d_count, x - s_.margin + 1);
      const int n = d_end >= 3 ? (d_end + kL - 1) / kL * kL : 0;
      const V last = Set1(d_end - 1);
      const std::uint8_t* c = c_row + static_cast<size_t>(x) * dp;
      const std::int16_t* f = fwd + static_cast<size_t>(x) * dp;
      V acc = far, bmin = far, bidx = far, idx = iota;
      for (int j = 0; j < dp; j += kL) {
        const V m = Min(Min(LoadV(prev + j), Adds(LoadV(prev + j - 1), vp1)), Min(Adds(LoadV(prev + j + 1), vp1), vp2));
        const V lr = Subs(Adds(LoadCost(c + j), m), vmin);
        StoreV(cur + j, lr);
        acc = Min(acc, lr);
        if (j < n) {
          V t = Adds(lr, LoadV(f + j));
          if (j + kL > d_end) t = Blend(t, far, Gt(idx, last));  // d >= d_end: not searched
          StoreV(tmp + j, t);
          bidx = Blend(bidx, idx, Gt(bmin, t));  // strictly better: the first d wins ties
          bmin = Min(bmin, t);
          idx = Adds(idx, step);
        }
      }
      hmin = HMin(acc);
      std::swap(prev, cur);
      WtaPixel& r = out[x];
      r = WtaPixel{};
      if (n == 0) continue;
      const int best = HMin(bmin);
      const int d1 = HMin(Blend(far, bidx, Eq(bmin, Set1(best))));
      r.d = static_cast<std::int16_t>(d1);
      r.best = static_cast<std::int16_t>(best);
      r.left = d1 > 0 ? tmp[d1 - 1] : kFar;
      r.right = d1 + 1 < d_end ? tmp[d1 + 1] : kFar;
      tmp[d1] = kFar;
      if (d1 > 0) tmp[d1 - 1] = kFar;
      if (d1 + 1 < n) tmp[d1 + 1] = kFar;
      V m2 = far;
      for (int j = 0; j < n; j += kL) m2 = Min(m2, LoadV(tmp + j));
      r.second = static_cast<std::int16_t>(HMin(m2));
    }
  }

 private:
  const Stripe& s_;
  int stride_;
  std::vector<std::int16_t> buf_, tmp_;
  std::array<std::int16_t, 256> p2_of_;
};

// Three paths in one pass down the rows: left-to-right and top-down (Scan), then right-to-left
// with the winners. Only one row of costs and sums is kept.
void MatchOnePass(const Stripe& s, WtaPixel* wta) {
  Scan scan(s.w, s.dp);
  scan.Reset(s);
  CostRows costs(s);
  BackwardHorizontal back(s);
  auto guide = [&](int y) { return s.guide + static_cast<size_t>(y) * s.w; };
  for (int y = s.scan_begin; y < s.out_end; ++y) {
    costs.Row(y, s.cost);
    scan.template Row<false>(s, s.cost, guide(y), y > s.scan_begin ? guide(y - 1) : nullptr, true, s.sum);
    if (y >= s.out_begin) back.Row(s.cost, guide(y), s.sum, wta + static_cast<size_t>(y) * s.w);
  }
}

template <bool kEight>
void Match(const Stripe& s, WtaPixel* wta) {
  const size_t row = static_cast<size_t>(s.w) * s.dp;
  Scan scan(s.w, s.dp);
  scan.Reset(s);
  CostRows costs(s);
  auto guide = [&](int y) { return s.guide + static_cast<size_t>(y) * s.w; };
  for (int y = s.scan_begin; y < s.scan_end; ++y) {
    const size_t i = static_cast<size_t>(y - s.scan_begin);
    costs.Row(y, s.cost + i * row);
    if (y >= s.out_end) continue;  // run-up of the backward scan only
    scan.template Row<kEight>(s, s.cost + i * row, guide(y), y > s.scan_begin ? guide(y - 1) : nullptr, true,
                              s.sum + i * row);
  }
  scan.Reset(s);
  std::vector<std::int16_t> back(row), tmp_buf(static_cast<size_t>(s.dp) + 2 * kPad, kFar);
  for (int y = s.scan_end - 1; y >= s.out_begin; --y) {
    const size_t i = static_cast<size_t>(y - s.scan_begin);
    scan.template Row<kEight>(s, s.cost + i * row, guide(y), y < s.scan_end - 1 ? guide(y + 1) : nullptr, false,
                              back.data());
    if (y < s.out_end)
      WtaRow(s, s.sum + i * row, back.data(), tmp_buf.data() + kPad, wta + static_cast<size_t>(y) * s.w);
  }
}

}  // namespace

void MatchStripe(const Stripe& s, WtaPixel* wta) {
  if (s.paths == 3)
    MatchOnePass(s, wta);
  else if (s.paths == 8)
    Match<true>(s, wta);
  else
    Match<false>(s, wta);
}

}  // namespace serdp::lsdslam::stereo::sgm_detail::SERDP_SGM_NS
