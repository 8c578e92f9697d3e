#pragma once
// Shared helpers for the videoencoder tests: synthetic frames, PSNR, pings, ffprobe.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace serdp::videoencoder::testing {

// Smooth, moving, camera-like content that ProRes can code well. Like SDI camera output it
// has no sharp chroma edges (4:2:2 halves horizontal chroma resolution) and luma-only noise.
inline cv::Mat MakeFrame(int i, int w, int h, int depth = 8, uint64_t seed = 1) {
  cv::Mat f(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      f.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uint8_t>((x * 200) / w + 20), static_cast<uint8_t>((y * 180) / h + 30),
                    static_cast<uint8_t>(100 + 60 * std::sin(2 * M_PI * (x + y + 3 * i) / 97.0)));
  cv::circle(f, {(i * 5) % w, h / 2}, h / 5, cv::Scalar(40, 160, 90), -1, cv::LINE_AA);
  cv::rectangle(f, {w / 4, h / 4}, {w / 4 + w / 6, h / 4 + h / 6}, cv::Scalar(160, 80, 60), -1, cv::LINE_AA);
  cv::GaussianBlur(f, f, {7, 7}, 1.5);
  cv::Mat noise(h, w, CV_16SC1);
  cv::RNG rng(seed * 1000 + static_cast<uint64_t>(i));
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  cv::Mat noise3, f16;
  cv::merge(std::vector<cv::Mat>{noise, noise, noise}, noise3);
  f.convertTo(f16, CV_16SC3);
  f16 += noise3;
  f16.convertTo(f, CV_8UC3);
  if (depth == 16) f.convertTo(f, CV_16UC3, 257.0);
  return f;
}

inline double Psnr(const cv::Mat& a, const cv::Mat& b) {
  const double peak = a.depth() == CV_16U ? 65535.0 : 255.0;
  cv::Mat da, db;
  a.convertTo(da, CV_64F);
  b.convertTo(db, CV_64F);
  cv::Mat d = da - db;
  const cv::Scalar s = cv::sum(d.mul(d));
  const double mse = (s[0] + s[1] + s[2] + s[3]) / static_cast<double>(d.total() * static_cast<size_t>(d.channels()));
  return mse <= 0 ? 99.0 : 10.0 * std::log10(peak * peak / mse);
}

inline std::shared_ptr<const std::vector<uint8_t>> ReadFileBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::make_shared<const std::vector<uint8_t>>(std::istreambuf_iterator<char>(in),
                                                      std::istreambuf_iterator<char>());
}

// A synthetic non-Oculus blob of n bytes (xorshift pattern).
inline std::shared_ptr<const std::vector<uint8_t>> Blob(size_t n, uint32_t seed) {
  auto v = std::make_shared<std::vector<uint8_t>>(n);
  uint32_t x = seed * 2654435761u + 1;
  for (auto& b : *v) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    b = static_cast<uint8_t>(x);
  }
  return v;
}

// Runs ffprobe quietly and returns its output.
inline std::string Ffprobe(const std::string& args, int* rc = nullptr) {
  std::string out;
  const int r = serdp::test::RunCommand("ffprobe -v quiet " + args, &out);
  if (rc) *rc = r;
  return out;
}

inline std::vector<std::vector<std::string>> Csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream is(text);
  std::string line;
  while (std::getline(is, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    rows.push_back(f);
  }
  return rows;
}

}  // namespace serdp::videoencoder::testing
