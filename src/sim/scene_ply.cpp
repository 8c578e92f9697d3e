// Surface samples of a scene (the ground truth serdp_fuse evaluates against) as PLY.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/ply.h"
#include "scene_parts.h"

namespace serdp::sim {

using namespace scene_detail;

namespace {
struct PlyPoint {
  float x, y, z, nx, ny, nz;
  uint8_t r, g, b;
};
}  // namespace

void Scene::WritePly(const std::filesystem::path& path, double spacing) const {
  SERDP_CHECK_ARG(spacing > 1e-4, "PLY spacing must be > 0.1 mm, got ", spacing);
  const Impl& im = *impl_;
  std::vector<PlyPoint> pts;
  auto add = [&](const Vector3d& p, const Vector3d& n, double albedo) {
    const auto g = static_cast<uint8_t>(std::clamp(albedo, 0.0, 1.0) * 255 + 0.5);
    pts.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                   static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z()), g, g, g});
  };
  auto inside_any = [&](const Vector3d& p, int skip_obj, int skip_part) {
    for (size_t i = 0; i < im.objects.size(); ++i)
      for (size_t k = 0; k < im.objects[i].parts.size(); ++k) {
        if (static_cast<int>(i) == skip_obj && static_cast<int>(k) == skip_part) continue;
        if (InsidePart(im.objects[i].parts[k], p, 1e-4)) return true;
      }
    return false;
  };
  if (im.spec.with_tank) {
    const TankSpec& t = im.spec.tank;
    const double s = 2 * spacing;
    for (double x = t.center.x() - t.radius; x <= t.center.x() + t.radius; x += s)
      for (double y = t.center.y() - t.radius; y <= t.center.y() + t.radius; y += s) {
        if (std::hypot(x - t.center.x(), y - t.center.y()) > t.radius) continue;
        const Vector3d p(x, y, t.floor_z);
        if (inside_any(p + Vector3d(0, 0, 1e-3), -2, -2)) continue;
        add(p, Vector3d::UnitZ(), im.TankAlbedo(0, p, s));
      }
    const int nu = static_cast<int>(2 * kPi * t.radius / s);
    for (int i = 0; i < nu; ++i) {
      const double ang = 2 * kPi * i / nu - kPi;
      const Vector3d dir(std::cos(ang), std::sin(ang), 0);
      for (double z = t.floor_z; z <= t.floor_z + t.water_depth; z += s) {
        const Vector3d p = Vector3d(t.center.x(), t.center.y(), z) + t.radius * dir;
        add(p, -dir, im.TankAlbedo(1, p, s));
      }
    }
  }
  for (size_t i = 0; i < im.objects.size(); ++i) {
    const Object& obj = im.objects[i];
    for (size_t k = 0; k < obj.parts.size(); ++k) {
      const Part& part = obj.parts[k];
      const Isometry3d world_from_part = part.part_from_world.inverse();
      std::vector<std::pair<Vector3d, Vector3d>> local;  // point, normal in part frame
      const Vector3d a = part.a;
      switch (part.kind) {
        case PrimKind::kBox:
          for (int ax = 0; ax < 3; ++ax)
            for (double sg : {-1.0, 1.0}) {
              const int u = (ax + 1) % 3, v = (ax + 2) % 3;
              for (double pu = -a[u]; pu <= a[u] + 1e-9; pu += spacing)
                for (double pv = -a[v]; pv <= a[v] + 1e-9; pv += spacing) {
                  Vector3d p, n = Vector3d::Zero();
                  p[ax] = sg * a[ax];
                  p[u] = pu;
                  p[v] = pv;
                  n[ax] = sg;
                  local.emplace_back(p, n);
                }
            }
          break;
        case PrimKind::kCylinder: {
          const double r = a.x(), h = a.y();
          const int na = std::max(8, static_cast<int>(2 * kPi * r / spacing));
          for (int j = 0; j < na; ++j) {
            const double ang = 2 * kPi * j / na;
            const Vector3d n(std::cos(ang), std::sin(ang), 0);
            for (double z = -h; z <= h + 1e-9; z += spacing) local.emplace_back(Vector3d(r * n.x(), r * n.y(), z), n);
            for (double rr = spacing / 2; rr < r; rr += spacing)
              for (double sg : {-1.0, 1.0})
                local.emplace_back(Vector3d(rr * n.x(), rr * n.y(), sg * h), Vector3d(0, 0, sg));
          }
          break;
        }
        case PrimKind::kSphere: {
          const double r = a.x();
          const int nl = std::max(4, static_cast<int>(kPi * r / spacing));
          for (int j = 0; j <= nl; ++j) {
            const double el = -kPi / 2 + kPi * j / nl;
            const int na = std::max(1, static_cast<int>(2 * kPi * r * std::cos(el) / spacing));
            for (int m = 0; m < na; ++m) {
              const double az = 2 * kPi * m / na;
              const Vector3d n(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
              local.emplace_back(r * n, n);
            }
          }
          break;
        }
        case PrimKind::kOgive: {
          const double R = a.x(), L = a.y(), rho = (R * R + L * L) / (2 * R), c = R - rho;
          for (double z = 0; z < L; z += spacing) {
            const double r = std::sqrt(rho * rho - z * z) + c;
            const int na = std::max(4, static_cast<int>(2 * kPi * r / spacing));
            for (int m = 0; m < na; ++m) {
              const double az = 2 * kPi * m / na;
              const double kk = (r - c) / r;
              const Vector3d p(r * std::cos(az), r * std::sin(az), z);
              local.emplace_back(p, Vector3d(kk * p.x(), kk * p.y(), z).normalized());
            }
          }
          break;
        }
      }
      for (const auto& [pl, nl] : local) {
        const Vector3d p = world_from_part * pl;
        const Vector3d n = world_from_part.linear() * nl;
        if (inside_any(p, static_cast<int>(i), static_cast<int>(k))) continue;
        if (im.spec.with_tank && p.z() < im.spec.tank.floor_z - 1e-6) continue;
        add(p, n, im.PartAlbedo(obj, part, p, n, spacing));
      }
    }
  }
  PlyHeader h;
  h.comments = {"serdp sim scene '" + im.spec.name + "'"};
  h.elements = {{"vertex", pts.size(), {}}};
  for (const char* n : {"x", "y", "z", "nx", "ny", "nz"}) h.elements[0].properties.push_back({n, "float", ""});
  for (const char* n : {"red", "green", "blue"}) h.elements[0].properties.push_back({n, "uchar", ""});
  PlyWriter w(path, h);
  for (const PlyPoint& p : pts) {
    char buf[27];  // packed: 6 floats + 3 bytes
    std::memcpy(buf, &p.x, 24);
    buf[24] = static_cast<char>(p.r);
    buf[25] = static_cast<char>(p.g);
    buf[26] = static_cast<char>(p.b);
    w.Write(buf, 27);
  }
  w.Close();
}

}  // namespace serdp::sim
