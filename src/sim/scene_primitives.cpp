// Ray/primitive intersection, inside tests and part makers of the test tank's objects.
#include <cmath>

#include "scene_parts.h"

namespace serdp::sim::scene_detail {

// Intersection of a ray (in part coordinates) with a canonical primitive. Returns t and the
// outward normal in part coordinates.
bool IntersectBox(const Vector3d& o, const Vector3d& d, const Vector3d& e, double t_max, double* t, Vector3d* n) {
  double t0 = kEps, t1 = t_max;
  int axis = -1;
  double sgn = 0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (o[i] < -e[i] || o[i] > e[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double ta = (-e[i] - o[i]) * inv, tb = (e[i] - o[i]) * inv;
    double s = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1;
    }
    if (ta > t0) {
      t0 = ta;
      axis = i;
      sgn = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  *t = t0;
  *n = Vector3d::Zero();
  (*n)[axis] = sgn;
  return true;
}

bool IntersectSphere(const Vector3d& o, const Vector3d& d, double r, double t_max, double* t, Vector3d* n) {
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - c;
  if (disc < 0) return false;
  const double tt = -b - std::sqrt(disc);
  if (tt <= kEps || tt >= t_max) return false;
  *t = tt;
  *n = (o + tt * d) / r;
  return true;
}

bool IntersectCylinder(const Vector3d& o, const Vector3d& d, double r, double h, double t_max, double* t, Vector3d* n) {
  double best = t_max;
  bool hit = false;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-15) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double tt = (-b - std::sqrt(disc)) / a;
      if (tt > kEps && tt < best) {
        const double z = o.z() + tt * d.z();
        if (z >= -h && z <= h) {
          best = tt;
          hit = true;
          *n = Vector3d((o.x() + tt * d.x()) / r, (o.y() + tt * d.y()) / r, 0);
        }
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    for (double zc : {-h, h}) {
      const double tt = (zc - o.z()) / d.z();
      if (tt > kEps && tt < best) {
        const double x = o.x() + tt * d.x(), y = o.y() + tt * d.y();
        if (x * x + y * y <= r * r && (zc > 0 ? o.z() > h : o.z() < -h)) {
          best = tt;
          hit = true;
          *n = Vector3d(0, 0, zc > 0 ? 1 : -1);
        }
      }
    }
  }
  if (hit) *t = best;
  return hit;
}

// Tangent ogive of base radius R and length L on z in [0, L]: the solid of revolution of a
// circular arc of radius rho centred at (R - rho, 0) in the (r, z) half-plane. Sphere tracing
// inside the bounding cylinder; the SDF max(disc, -z) is a lower bound, so steps are safe.
bool IntersectOgive(const Vector3d& o, const Vector3d& d, double R, double L, double t_max, double* t, Vector3d* n) {
  const double rho = (R * R + L * L) / (2 * R);
  const double c = R - rho;  // negative
  // Bounding cylinder z in [0, L], radius R (shifted to the canonical centred cylinder).
  const Vector3d oc = o - Vector3d(0, 0, L / 2);
  double t_enter;
  Vector3d n_dummy;
  const bool inside_bound = oc.z() >= -L / 2 && oc.z() <= L / 2 && o.x() * o.x() + o.y() * o.y() <= R * R;
  if (inside_bound) {
    t_enter = kEps;
  } else if (!IntersectCylinder(oc, d, R, L / 2, t_max, &t_enter, &n_dummy)) {
    return false;
  }
  auto sdf = [&](const Vector3d& p) {
    const double r = std::hypot(p.x(), p.y());
    const double disc = std::hypot(r - c, p.z()) - rho;
    return std::max(disc, -p.z());
  };
  double tt = t_enter;
  const double t_exit = std::min(t_max, t_enter + 2 * std::hypot(2 * R, L));
  for (int i = 0; i < 96 && tt < t_exit; ++i) {
    const Vector3d p = o + tt * d;
    const double s = sdf(p);
    if (s < 2e-6) {
      if (-p.z() >= std::hypot(std::hypot(p.x(), p.y()) - c, p.z()) - rho) {
        *n = Vector3d(0, 0, -1);
      } else {
        const double r = std::max(std::hypot(p.x(), p.y()), 1e-12);
        const double k = (r - c) / r;
        *n = Vector3d(k * p.x(), k * p.y(), p.z()).normalized();
      }
      *t = tt;
      return true;
    }
    tt += std::max(s, 1e-6);
  }
  return false;
}

bool InsidePart(const Part& part, const Vector3d& p_world, double tol) {
  const Vector3d p = part.part_from_world * p_world;
  switch (part.kind) {
    case PrimKind::kBox:
      return (p.array().abs() < part.a.array() - tol).all();
    case PrimKind::kCylinder:
      return std::hypot(p.x(), p.y()) < part.a.x() - tol && std::abs(p.z()) < part.a.y() - tol;
    case PrimKind::kSphere:
      return p.norm() < part.a.x() - tol;
    case PrimKind::kOgive: {
      const double R = part.a.x(), L = part.a.y();
      const double rho = (R * R + L * L) / (2 * R);
      return p.z() > tol && std::hypot(std::hypot(p.x(), p.y()) - (R - rho), p.z()) < rho - tol;
    }
  }
  return false;
}

Part MakeBox(const Vector3d& center, const Vector3d& full, const Material& m, const Eigen::Matrix3d& rot) {
  Part p;
  p.kind = PrimKind::kBox;
  p.a = full / 2;
  p.obj_from_part.linear() = rot;
  p.obj_from_part.translation() = center;
  p.mat = m;
  return p;
}

// Cylinder along the object's axis given by rot's z column.
Part MakeCylinder(const Vector3d& center, double r, double length, const Material& m, const Eigen::Matrix3d& rot) {
  Part p;
  p.kind = PrimKind::kCylinder;
  p.a = Vector3d(r, length / 2, 0);
  p.obj_from_part.linear() = rot;
  p.obj_from_part.translation() = center;
  p.mat = m;
  return p;
}

}  // namespace serdp::sim::scene_detail
