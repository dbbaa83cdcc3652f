#include "contact/multisphere.hpp"

#include <algorithm>
#include <cmath>

namespace bedsim::dem {

MultiSphere MultiSphere::of(const Shape& shape, int n) {
  if (n < 1 || n > kMaxClumpSpheres) {
    throw std::invalid_argument("multi-sphere: " + std::to_string(n) + " spheres, expected 1 to " +
                                std::to_string(kMaxClumpSpheres));
  }
  MultiSphere m;
  m.count = n;
  if (n == 1) {
    m.radius = 0.5 * shape.equivalent_diameter();
    return m;
  }
  const ShapeParams& p = shape.params();
  if (p.a != p.b) {
    throw std::invalid_argument("multi-sphere: " + std::to_string(n) +
                                " spheres need a body of revolution about its axis (a = b), "
                                "found a = " + std::to_string(p.a) + ", b = " + std::to_string(p.b));
  }
  if (!(p.c > p.a)) {
    throw std::invalid_argument("multi-sphere: " + std::to_string(n) +
                                " spheres on the axis need an elongated particle (c > a), found "
                                "a = " + std::to_string(p.a) + ", c = " + std::to_string(p.c) +
                                "; use 1 sphere (the equal-volume sphere)");
  }
  m.radius = p.a;
  const double half = p.c - p.a;
  m.z0 = -half;
  m.spacing = 2.0 * half / (n - 1);
  return m;
}

double MultiSphere::union_volume() const {
  const double r = radius;
  const double sphere = 4.0 / 3.0 * M_PI * r * r * r;
  if (count <= 1) return count * sphere;
  // Neighbours closer than 2r share a lens of volume pi (4r + d)(2r - d)^2 / 12; with the
  // spacing d >= r no three spheres share a point, so the union is N spheres less N-1 lenses.
  // Closer spacings overlap further neighbours too: integrate the cross-section instead.
  const double d = spacing;
  if (d >= r) {
    const double lens = d < 2.0 * r ? M_PI * (4.0 * r + d) * (2.0 * r - d) * (2.0 * r - d) / 12.0 : 0.0;
    return count * sphere - (count - 1) * lens;
  }
  // Along the axis the union's cross-section radius^2 is max_k (r^2 - (z - z_k)^2); Simpson.
  const double z_lo = z(0) - r, z_hi = z(count - 1) + r;
  const int steps = 20000;
  const double h = (z_hi - z_lo) / steps;
  double sum = 0.0;
  for (int s = 0; s <= steps; ++s) {
    const double zz = z_lo + h * s;
    double r2 = 0.0;
    for (int k = 0; k < count; ++k) r2 = std::max(r2, r * r - (zz - z(k)) * (zz - z(k)));
    const double w = (s == 0 || s == steps) ? 1.0 : (s % 2 ? 4.0 : 2.0);
    sum += w * M_PI * r2;
  }
  return sum * h / 3.0;
}

double segment_distance2(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 0.0 && e <= 0.0) return r.squaredNorm();
  if (a <= 0.0) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 0.0) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      // Parallel segments (denom ~ 0): any s works; take 0 and clamp t.
      s = denom > 1e-14 * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + s * d1 - (q0 + t * d2)).squaredNorm();
}

}  // namespace bedsim::dem
