#include "lsdslam/stereo/pfm.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::lsdslam::stereo {
namespace {

std::uint32_t ByteSwap(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

}  // namespace

void WritePfm(const std::filesystem::path& path, const cv::Mat& img) {
  SERDP_CHECK_ARG(img.type() == CV_32FC1, "PFM writer needs a CV_32FC1 image, got type ", img.type());
  std::ofstream os(path, std::ios::binary);
  if (!os) throw CantCreateError("cannot create " + path.string());
  const bool little = std::endian::native == std::endian::little;
  os << "Pf\n" << img.cols << " " << img.rows << "\n" << (little ? "-1.0" : "1.0") << "\n";
  std::vector<float> row(static_cast<size_t>(img.cols));
  for (int y = img.rows - 1; y >= 0; --y) {  // bottom row first
    const float* p = img.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) row[static_cast<size_t>(x)] = std::isnan(p[x]) ? INFINITY : p[x];
    os.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size() * sizeof(float)));
  }
  if (!os) throw WriteError("write failed: " + path.string());
}

cv::Mat ReadPfm(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open " + path.string());
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  in >> magic;
  if (magic == "PF") throw FormatError(path.string() + ": colour PFM ('PF') is not supported, expected grey 'Pf'");
  if (magic != "Pf") throw FormatError(path.string() + ": not a PFM file (magic '" + magic + "', expected 'Pf')");
  if (!(in >> w >> h >> scale) || w <= 0 || h <= 0 || scale == 0)
    throw FormatError(path.string() + ": bad PFM header (expected '<width> <height>' and a non-zero scale)");
  in.get();  // the single whitespace byte before the data
  const bool file_little = scale < 0;
  const bool swap = file_little != (std::endian::native == std::endian::little);
  cv::Mat out(h, w, CV_32FC1);
  for (int y = h - 1; y >= 0; --y) {
    float* p = out.ptr<float>(y);
    in.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(w) * 4);
    if (!in)
      throw FormatError(path.string() + ": truncated PFM data (expected " +
                        std::to_string(static_cast<long long>(w) * h * 4) + " bytes after the header)");
    if (swap)
      for (int x = 0; x < w; ++x) {
        std::uint32_t u;
        std::memcpy(&u, &p[x], 4);
        u = ByteSwap(u);
        std::memcpy(&p[x], &u, 4);
      }
  }
  return out;
}

}  // namespace serdp::lsdslam::stereo
