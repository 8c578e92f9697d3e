#include "blackmagic/v210.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"

namespace serdp::blackmagic {

size_t V210RowBytes(int width) { return static_cast<size_t>((width + 47) / 48) * 128; }

namespace {

inline uint32_t LoadLe32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}
inline void StoreLe32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
  p[2] = static_cast<uint8_t>(v >> 16);
  p[3] = static_cast<uint8_t>(v >> 24);
}

// Order of the 12 components of one 4-word group: (pixel, is_chroma) per field.
// Chroma of pixel pair k is stored on pixel 2k (Cb) and 2k+1 (Cr) in the YUYV layout.
struct Field {
  int pixel;
  int channel;  // 0 = Y, 1 = chroma slot
};
constexpr Field kFields[12] = {{0, 1}, {0, 0}, {1, 1},   // Cb0 Y0 Cr0
                               {1, 0}, {2, 1}, {2, 0},   // Y1 Cb1 Y2
                               {3, 1}, {3, 0}, {4, 1},   // Cr1 Y3 Cb2
                               {4, 0}, {5, 1}, {5, 0}};  // Y4 Cr2 Y5

}  // namespace

cv::Mat UnpackV210(const void* data, int width, int height, size_t row_bytes) {
  SERDP_CHECK_ARG(data != nullptr, "UnpackV210: null data");
  SERDP_CHECK_ARG(width > 0 && height > 0 && width % 2 == 0, "UnpackV210: width must be even and > 0, got ", width, "x",
                  height);
  SERDP_CHECK_ARG(row_bytes >= V210RowBytes(width), "UnpackV210: row bytes ", row_bytes, " < ", V210RowBytes(width),
                  " needed for width ", width);
  cv::Mat out(height, width, CV_16UC2);
  const auto* base = static_cast<const uint8_t*>(data);
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const uint8_t* src = base + static_cast<size_t>(y) * row_bytes;
      auto* dst = out.ptr<uint16_t>(y);
      for (int x0 = 0; x0 < width; x0 += 6) {
        const uint8_t* g = src + static_cast<size_t>(x0 / 6) * 16;
        for (int f = 0; f < 12; ++f) {
          const int px = x0 + kFields[f].pixel;
          if (px >= width) continue;
          const uint32_t w = LoadLe32(g + 4 * (f / 3));
          dst[2 * px + kFields[f].channel] = static_cast<uint16_t>((w >> (10 * (f % 3))) & 0x3FF);
        }
      }
    }
  });
  return out;
}

std::vector<uint8_t> PackV210(const cv::Mat& ycbcr422) {
  SERDP_CHECK_ARG(ycbcr422.type() == CV_16UC2, "PackV210: expected CV_16UC2");
  const int width = ycbcr422.cols, height = ycbcr422.rows;
  SERDP_CHECK_ARG(width % 2 == 0, "PackV210: width must be even");
  const size_t row_bytes = V210RowBytes(width);
  std::vector<uint8_t> out(row_bytes * static_cast<size_t>(height), 0);
  for (int y = 0; y < height; ++y) {
    const auto* src = ycbcr422.ptr<uint16_t>(y);
    uint8_t* row = out.data() + static_cast<size_t>(y) * row_bytes;
    for (int x0 = 0; x0 < width; x0 += 6) {
      uint32_t w[4] = {0, 0, 0, 0};
      for (int f = 0; f < 12; ++f) {
        const int px = x0 + kFields[f].pixel;
        if (px >= width) continue;
        const uint32_t v = std::min<uint32_t>(src[2 * px + kFields[f].channel], 1023);
        w[f / 3] |= v << (10 * (f % 3));
      }
      for (int k = 0; k < 4; ++k) StoreLe32(row + static_cast<size_t>(x0 / 6) * 16 + 4 * k, w[k]);
    }
  }
  return out;
}

cv::Mat YCbCr422ToBgr16(const cv::Mat& ycbcr422) {
  SERDP_CHECK_ARG(ycbcr422.type() == CV_16UC2 && ycbcr422.cols % 2 == 0,
                  "YCbCr422ToBgr16: expected CV_16UC2, even width");
  cv::Mat out(ycbcr422.size(), CV_16UC3);
  cv::parallel_for_(cv::Range(0, ycbcr422.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const auto* s = ycbcr422.ptr<uint16_t>(y);
      auto* d = out.ptr<uint16_t>(y);
      for (int x = 0; x < ycbcr422.cols; x += 2) {
        const double cb = (s[2 * x + 1] - 512.0) / 896.0;
        const double cr = (s[2 * x + 3] - 512.0) / 896.0;
        for (int k = 0; k < 2; ++k) {
          const double luma = (s[2 * (x + k)] - 64.0) / 876.0;
          // BT.709: R = Y + 1.5748 Cr, G = Y - 0.1873 Cb - 0.4681 Cr, B = Y + 1.8556 Cb.
          const double r = luma + 1.5748 * cr;
          const double g = luma - 0.18733 * cb - 0.46813 * cr;
          const double b = luma + 1.8556 * cb;
          auto q = [](double v) { return static_cast<uint16_t>(std::clamp(v, 0.0, 1.0) * 65535.0 + 0.5); };
          d[3 * (x + k) + 0] = q(b);
          d[3 * (x + k) + 1] = q(g);
          d[3 * (x + k) + 2] = q(r);
        }
      }
    }
  });
  return out;
}

}  // namespace serdp::blackmagic
