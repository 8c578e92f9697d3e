#include "lsdslam/point_cloud.h"

#include <cmath>
#include <cstring>
#include <map>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/ply.h"

namespace serdp::lsdslam {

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

namespace {
PlyHeader CloudHeader(size_t n) {
  PlyHeader h;
  h.comments = {"serdp lsdslam fused cloud"};
  h.elements = {
      {"vertex", n, {{"x", "float", ""}, {"y", "float", ""}, {"z", "float", ""}, {"intensity", "float", ""}}}};
  return h;
}
}  // namespace

void WritePly(const std::filesystem::path& path, const PointCloud& cloud) {
  static_assert(sizeof(PointXYZI) == 16, "PointXYZI is written as four packed floats");
  PlyWriter w(path, CloudHeader(cloud.size()));
  w.Write(cloud.data(), cloud.size() * sizeof(PointXYZI));
  w.Close();
}

PointCloud ReadPly(const std::filesystem::path& path) {
  const PlyVertices v = ReadPlyVertexTable(path);
  const int cx = v.Column("x"), cy = v.Column("y"), cz = v.Column("z"), ci = v.Column("intensity");
  if (cx < 0 || cy < 0 || cz < 0 || ci < 0)
    throw FormatError(serdp::detail::Concat(path.string(), ": expected a PLY with x y z intensity vertices"));
  PointCloud cloud(v.size());
  for (size_t i = 0; i < cloud.size(); ++i)
    cloud[i] = {static_cast<float>(v.At(i, cx)), static_cast<float>(v.At(i, cy)), static_cast<float>(v.At(i, cz)),
                static_cast<float>(v.At(i, ci))};
  return cloud;
}

}  // namespace serdp::lsdslam
