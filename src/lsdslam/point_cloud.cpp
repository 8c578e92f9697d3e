#include "lsdslam/point_cloud.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::lsdslam {

static_assert(std::endian::native == std::endian::little, "PLY writer assumes a little-endian host");

PointCloud FuseKeyframeClouds(const std::vector<KeyframeCloudInput>& kfs, const CloudOptions& opt) {
  struct Acc {
    double w = 0, x = 0, y = 0, z = 0, i = 0;
  };
  std::map<std::tuple<int64_t, int64_t, int64_t>, Acc> grid;
  PointCloud raw;
  const double th_scaled = std::pow(10.0, opt.scaled_depth_var_th), th_abs = std::pow(10.0, opt.abs_depth_var_th);
  for (const auto& kf : kfs) {
    const ImageF &id = kf.depth->idepth[0], &var = kf.depth->var[0];
    const PinholeCamera& cam = kf.frame->camera(0);
    const double s = kf.world_from_kf.scale();
    for (int y = 1; y < cam.height - 1; ++y)
      for (int x = 1; x < cam.width - 1; ++x) {
        const float v = var(x, y), rho = id(x, y);
        if (v <= 0 || rho <= 1e-6f) continue;
        const double z = 1.0 / rho;
        const double depth_var = v * z * z * z * z;  // sigma_Z^2 = sigma_rho^2 Z^4
        if (depth_var / (z * z) > th_scaled || depth_var * s * s > th_abs) continue;
        int support = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (!dx && !dy) continue;
            const float vn = var(x + dx, y + dy), rn = id(x + dx, y + dy);
            if (vn > 0 && (rn - rho) * (rn - rho) < 2.f * (v + vn)) ++support;
          }
        if (support < opt.min_near_support) continue;
        const Eigen::Vector3d pw = kf.world_from_kf * (cam.Ray(x, y) * z);
        const float inten = kf.frame->image(0)(x, y);
        if (opt.voxel_size <= 0) {
          raw.push_back({float(pw.x()), float(pw.y()), float(pw.z()), inten});
          continue;
        }
        const auto key = std::make_tuple(static_cast<int64_t>(std::floor(pw.x() / opt.voxel_size)),
                                         static_cast<int64_t>(std::floor(pw.y() / opt.voxel_size)),
                                         static_cast<int64_t>(std::floor(pw.z() / opt.voxel_size)));
        Acc& a = grid[key];
        const double w = 1.0 / (depth_var * s * s + 1e-12);
        a.w += w;
        a.x += w * pw.x();
        a.y += w * pw.y();
        a.z += w * pw.z();
        a.i += w * inten;
      }
  }
  if (opt.voxel_size <= 0) return raw;
  PointCloud out;
  out.reserve(grid.size());
  for (const auto& [k, a] : grid)
    out.push_back({float(a.x / a.w), float(a.y / a.w), float(a.z / a.w), float(a.i / a.w)});
  return out;
}

void WritePly(const std::filesystem::path& path, const PointCloud& cloud) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw CantCreateError(serdp::detail::Concat("cannot create PLY file ", path.string()));
  f << "ply\nformat binary_little_endian 1.0\ncomment serdp lsdslam fused cloud\nelement vertex " << cloud.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\nend_header\n";
  f.write(reinterpret_cast<const char*>(cloud.data()), static_cast<std::streamsize>(cloud.size() * sizeof(PointXYZI)));
  if (!f) throw WriteError(serdp::detail::Concat("write failed: ", path.string()));
}

PointCloud ReadPly(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(serdp::detail::Concat("cannot open PLY file ", path.string()));
  std::string line;
  size_t n = 0;
  bool binary = false;
  std::vector<std::string> props;
  while (std::getline(f, line)) {
    if (line.rfind("format binary_little_endian", 0) == 0) binary = true;
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
    if (line.rfind("property ", 0) == 0) props.push_back(line);
    if (line == "end_header") break;
  }
  if (!binary || props.size() != 4)
    throw FormatError(
        serdp::detail::Concat(path.string(), ": expected binary_little_endian PLY with x y z intensity floats"));
  PointCloud cloud(n);
  f.read(reinterpret_cast<char*>(cloud.data()), static_cast<std::streamsize>(n * sizeof(PointXYZI)));
  if (!f) throw FormatError(serdp::detail::Concat(path.string(), ": truncated, expected ", n, " vertices"));
  return cloud;
}

}  // namespace serdp::lsdslam
