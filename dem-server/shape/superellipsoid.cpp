#include "shape/superellipsoid.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "shape/quadrature.hpp"

namespace bedsim::dem {
namespace {

constexpr double kPi = 3.14159265358979323846;

void check_semi_axis(const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) {
    throw ShapeError(fmt::format(
        "super-ellipsoid semi-axis {} = {} m: expected a finite length > 0 m; set the "
        "particle's {} to its half size in metres (the paper's cylinder: a = b = 1e-3, c = 3e-3)",
        name, value, name));
  }
}

void check_blockiness(const char* name, double value) {
  if (!(std::isfinite(value) && value >= 2.0 && value <= Shape::kMaxBlockiness)) {
    throw ShapeError(fmt::format(
        "super-ellipsoid blockiness {} = {}: expected a value in [2, {}] (2 is an ellipsoid, "
        "20 the paper's cylinder); set the particle's {} within that range",
        name, value, Shape::kMaxBlockiness, name));
  }
}

double beta_fn(double x, double y) {
  return std::tgamma(x) * std::tgamma(y) / std::tgamma(x + y);
}

// Integral of u^p v^q over the unit 2-D s-ball |u|^s + |v|^s <= 1 (p, q even):
// 4/(s (p+q+2)) B((p+1)/s, (q+1)/s)  (substitute t = u^s in the quarter).
double ball2_moment(double p, double q, double s) {
  return 4.0 * beta_fn((p + 1.0) / s, (q + 1.0) / s) / (s * (p + q + 2.0));
}

// Integral of u^p v^q w^r over the unit body (r^s1 + |w|^s1 <= 1, r = ||(u,v)||_s2): the
// cross-section at height w is the s2-ball of radius (1 - |w|^s1)^(1/s1), so
// M = 2 C2(p,q) / s1 B((r+1)/s1, (p+q+2)/s1 + 1). For p = q = r = 0 and s1 = s2 = 2: 4 pi / 3.
double body_moment(double p, double q, double r, double s1, double s2) {
  return 2.0 * ball2_moment(p, q, s2) * beta_fn((r + 1.0) / s1, (p + q + 2.0) / s1 + 1.0) / s1;
}

// The clustered grid of the projected-area table, in a variable looked up without inverse
// trigonometric functions (a lookup is taken for every particle at every coupled DEM step). For
// an angle alpha in [0, pi/2] between a direction and an axis, with p = sin(alpha) and q =
// cos(alpha) (or any two numbers in that ratio, such as the direction's components),
// tau = sqrt(p) / (sqrt(p) + sqrt(q)), uniform in [0, 1]; back, tan(alpha) = (tau / (1 - tau))^2.
// Samples crowd quadratically at 0 and pi/2 (alpha ~ tau^2 there), where the flat end faces and
// the straight sides of a blocky particle put near-kinks into A(n) (the shadow gains or loses a
// whole face within a few degrees); in between A(n) is smooth. (The table was in
// alpha = (pi/4) (1 - cos(pi tau)) before 2026-12-25, whose lookup took an atan2 and an acos.)
double grid_angle(double tau) {
  if (!(tau < 1.0)) return 0.5 * kPi;
  const double r = tau / (1.0 - tau);
  return std::atan(r * r);
}
double grid_tau(double p, double q) {
  const double sp = std::sqrt(p), sq = std::sqrt(q);
  return sp + sq > 0.0 ? sp / (sp + sq) : 0.0;
}

}  // namespace

Shape::Shape(const ShapeParams& p) : params_(p) {
  check_semi_axis("a", p.a);
  check_semi_axis("b", p.b);
  check_semi_axis("c", p.c);
  check_blockiness("s1", p.s1);
  check_blockiness("s2", p.s2);
  is_ellipsoid_ = p.s1 == 2.0 && p.s2 == 2.0;
  is_sphere_ = is_ellipsoid_ && p.a == p.b && p.b == p.c;
  axisymmetric_ = p.a == p.b && p.s2 == 2.0;

  // Volume and second moments (see body_moment). I_xx = rho int (y^2 + z^2) dV, etc.
  const double abc = p.a * p.b * p.c;
  volume_ = abc * body_moment(0, 0, 0, p.s1, p.s2);
  const double xx = abc * p.a * p.a * body_moment(2, 0, 0, p.s1, p.s2);
  const double yy = abc * p.b * p.b * body_moment(0, 2, 0, p.s1, p.s2);
  const double zz = abc * p.c * p.c * body_moment(0, 0, 2, p.s1, p.s2);
  inertia_per_density_ = Vec3(yy + zz, xx + zz, xx + yy);
  equivalent_diameter_ = std::cbrt(6.0 * volume_ / kPi);
  potential_ = SuperellipsoidPotential::make(p.a, p.b, p.c, p.s1, p.s2, 0.5 * equivalent_diameter_);

  // Surface area. Parametrise the surface by the direction omega of the scaled point
  // y = (x/a, y/b, z/c) from the centre (the scaled body is star-shaped with gauge N):
  //     dA = abc |grad_x h(x)| / h(x)^3 d(omega),   x = (a omega_1, b omega_2, c omega_3),
  // (the radial area element |grad N| / N^3 mapped by diag(a, b, c); for a sphere it is
  // r^2 d(omega)). One octant by symmetry, split where the integrand has its boundary layers:
  // at the rim (r = |w| in scaled coordinates) and, for s2 > 2, at the cross-section's corner
  // phi = pi/4. tanh-sinh crowds its nodes at those end points.
  if (is_sphere_) {
    surface_area_ = 4.0 * kPi * p.a * p.a;
  } else {
    const SuperellipsoidPotential unit =
        SuperellipsoidPotential::make(p.a, p.b, p.c, p.s1, p.s2, 1.0);
    auto integrand = [&](double theta, double phi) {
      const double st = std::sin(theta);
      const Vec3 x(p.a * st * std::cos(phi), p.b * st * std::sin(phi), p.c * std::cos(theta));
      Vec3 g;
      const double h = unit.value(x, g) + 1.0;
      return abc * g.norm() / (h * h * h) * st;
    };
    auto over_theta = [&](double phi) {
      const double cp = std::cos(phi), sp = std::sin(phi);
      const double rim_r =
          p.s2 == 2.0 ? 1.0 : std::pow(std::pow(cp, p.s2) + std::pow(sp, p.s2), 1.0 / p.s2);
      const double theta_rim = std::atan(1.0 / rim_r);
      auto f = [&](double theta) { return integrand(theta, phi); };
      return tanh_sinh(f, 0.0, theta_rim) + tanh_sinh(f, theta_rim, 0.5 * kPi);
    };
    if (axisymmetric_) {
      surface_area_ = 4.0 * kPi * over_theta(0.0);
    } else {
      surface_area_ = 8.0 * (tanh_sinh(over_theta, 0.0, 0.25 * kPi, 1e-12) +
                             tanh_sinh(over_theta, 0.25 * kPi, 0.5 * kPi, 1e-12));
    }
  }
  sphericity_ = kPi * equivalent_diameter_ * equivalent_diameter_ / surface_area_;

  // Bounding radius: the farthest surface point maximises |x|, a convex function, so the
  // support ascent x <- support(x / |x|) increases |x| monotonically
  // (|x_new| >= x_hat . x_new = h(x_hat) >= |x|). Start from the axes and the 20 other
  // directions of the 3x3x3 grid, keep the best, and round up by 1e-9 (the broad phase must
  // never see a radius too small).
  double far = std::max({p.a, p.b, p.c});
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      for (int k = 0; k <= 1; ++k) {
        if (i == 0 && j == 0 && k == 0) continue;
        Vec3 x = support(Vec3(i * p.a, j * p.b, k * p.c));
        double len = x.norm();
        for (int it = 0; it < 2000; ++it) {
          const Vec3 next = support(x);
          const double next_len = next.norm();
          if (!(next_len > len * (1.0 + 1e-15))) break;
          x = next;
          len = next_len;
        }
        far = std::max(far, len);
      }
    }
  }
  bounding_radius_ = far * (1.0 + 1e-9);

  compute_projected_area_table();
}

double Shape::projected_area_direct(const Vec3& n_body, double rel_tol) const {
  const Vec3 n = n_body.normalized();
  // Orthonormal basis (e1, e2) of the shadow plane.
  const Vec3 helper = std::fabs(n[0]) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  const Vec3 e1 = n.cross(helper).normalized();
  const Vec3 e2 = n.cross(e1);
  // The shadow is the convex outline traced by the projected support points of the in-plane
  // directions. We refine it by the sandwich algorithm (Rote 1992, Computing 48:337-361):
  // each span between two outline points p0, p1 is split at its apex, the support point in
  // the direction normal to the chord, which is the point of the arc farthest from the chord
  // wherever the curvature sits (on the rounded edge of a blocky particle or spread along a
  // nearly flat side). A span's area is the triangle (origin, p0, p1) plus 4/3 of the
  // triangle (p0, apex, p1) (Archimedes: exact for a parabolic arc, error O(chord^5)); a span
  // is accepted when splitting it changes that estimate by less than its share of rel_tol.
  struct Pt {
    double x, y;
  };
  auto at = [&](double c, double s) {
    const Vec3 p = support(c * e1 + s * e2);
    return Pt{e1.dot(p), e2.dot(p)};
  };
  auto cross = [](const Pt& a, const Pt& b) { return a.x * b.y - a.y * b.x; };
  // Apex of the span p0 -> p1 (counter-clockwise): outward normal of the chord (dy, -dx).
  auto apex = [&](const Pt& p0, const Pt& p1) {
    const double dx = p1.x - p0.x, dy = p1.y - p0.y;
    return at(dy, -dx);
  };
  auto estimate = [&](const Pt& p0, const Pt& p1, const Pt& a) {
    const double cap = 0.5 * ((a.x - p0.x) * (p1.y - p0.y) - (a.y - p0.y) * (p1.x - p0.x));
    return 0.5 * cross(p0, p1) + 4.0 / 3.0 * std::max(0.0, cap);
  };
  // Coarse pass over the half outline (the body is centrally symmetric).
  constexpr int kCoarse = 16;
  Pt coarse[kCoarse + 1];
  for (int k = 0; k < kCoarse; ++k) {
    coarse[k] = at(std::cos(kPi * k / kCoarse), std::sin(kPi * k / kCoarse));
  }
  coarse[kCoarse] = Pt{-coarse[0].x, -coarse[0].y};
  double rough = 0.0, perimeter = 0.0;
  for (int k = 0; k < kCoarse; ++k) {
    rough += 0.5 * cross(coarse[k], coarse[k + 1]);
    perimeter += std::hypot(coarse[k + 1].x - coarse[k].x, coarse[k + 1].y - coarse[k].y);
  }
  const double tol_total = rel_tol * rough;
  constexpr int kMaxDepth = 40;
  struct Span {
    Pt p0, p1, a;
    double est;
    int depth;
  };
  std::vector<Span> stack;
  stack.reserve(2 * kMaxDepth + kCoarse + 2);
  for (int k = kCoarse - 1; k >= 0; --k) {
    const Pt a = apex(coarse[k], coarse[k + 1]);
    stack.push_back({coarse[k], coarse[k + 1], a, estimate(coarse[k], coarse[k + 1], a), 0});
  }
  double area = 0.0;
  while (!stack.empty()) {
    const Span sp = stack.back();
    stack.pop_back();
    const double chord = std::hypot(sp.p1.x - sp.p0.x, sp.p1.y - sp.p0.y);
    const double bulge = 0.75 * (sp.est - 0.5 * cross(sp.p0, sp.p1));  // triangle (p0, a, p1)
    if (!(bulge > 1e-14 * chord * chord)) {  // straight to round-off: no apex to refine on
      area += 0.5 * cross(sp.p0, sp.p1);
      continue;
    }
    // The apex must lie beyond the chord and between its end points; round-off in the
    // direction of a chord of a few nanometres can break that, and the span is then final.
    const double dx = sp.p1.x - sp.p0.x, dy = sp.p1.y - sp.p0.y;
    const double t = ((sp.a.x - sp.p0.x) * dx + (sp.a.y - sp.p0.y) * dy) / (chord * chord);
    if (!(t > 0.0 && t < 1.0)) {
      area += sp.est;
      continue;
    }
    const Pt a0 = apex(sp.p0, sp.a), a1 = apex(sp.a, sp.p1);
    const double left = estimate(sp.p0, sp.a, a0), right = estimate(sp.a, sp.p1, a1);
    const double share = tol_total * chord / perimeter;
    if (std::fabs(left + right - sp.est) <= share || sp.depth >= kMaxDepth) {
      area += left + right;
      continue;
    }
    stack.push_back({sp.a, sp.p1, a1, right, sp.depth + 1});
    stack.push_back({sp.p0, sp.a, a0, left, sp.depth + 1});
  }
  return 2.0 * area;
}

void Shape::compute_projected_area_table() {
  if (is_ellipsoid_) return;  // exact formula in projected_area()
  // One outline costs ~20-80 us; the 1-D table takes ~5 ms, the 2-D one ~115 ms (at a
  // looser tolerance: interpolation, not the outline, dominates the table's error).
  area_polar_ = axisymmetric_ ? kAreaTablePolar : kAreaTablePolar2D;
  area_azimuth_ = axisymmetric_ ? 1 : kAreaTableAzimuth;
  area_table_.assign(static_cast<std::size_t>(area_polar_) * area_azimuth_, 0.0);
  for (int i = 0; i < area_polar_; ++i) {
    const double theta = grid_angle(static_cast<double>(i) / (area_polar_ - 1));
    for (int j = 0; j < area_azimuth_; ++j) {
      const double phi =
          area_azimuth_ > 1 ? grid_angle(static_cast<double>(j) / (area_azimuth_ - 1)) : 0.0;
      const Vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                   std::cos(theta));
      area_table_[static_cast<std::size_t>(i) * area_azimuth_ + j] =
          projected_area_direct(n, area_azimuth_ > 1 ? 1e-5 : 1e-8);
    }
  }
}

double Shape::projected_area(const Vec3& n_body) const {
  const ShapeParams& p = params_;
  if (is_ellipsoid_) {
    // Shadow of an ellipsoid: pi sqrt(b^2c^2 nx^2 + a^2c^2 ny^2 + a^2b^2 nz^2) for unit n.
    const double nx = n_body[0], ny = n_body[1], nz = n_body[2];
    const double s = p.b * p.b * p.c * p.c * nx * nx + p.a * p.a * p.c * p.c * ny * ny +
                     p.a * p.a * p.b * p.b * nz * nz;
    return kPi * std::sqrt(s / n_body.squaredNorm());
  }
  const double rxy = std::sqrt(n_body[0] * n_body[0] + n_body[1] * n_body[1]);
  const double ti = grid_tau(rxy, std::fabs(n_body[2])) * (area_polar_ - 1);
  const int i0 = std::min(static_cast<int>(ti), area_polar_ - 2);
  const double fi = ti - i0;
  if (area_azimuth_ == 1) {
    return (1.0 - fi) * area_table_[i0] + fi * area_table_[i0 + 1];
  }
  const double tj = grid_tau(std::fabs(n_body[1]), std::fabs(n_body[0])) * (area_azimuth_ - 1);
  const int j0 = std::min(static_cast<int>(tj), area_azimuth_ - 2);
  const double fj = tj - j0;
  auto at = [&](int i, int j) {
    return area_table_[static_cast<std::size_t>(i) * area_azimuth_ + j];
  };
  return (1.0 - fi) * ((1.0 - fj) * at(i0, j0) + fj * at(i0, j0 + 1)) +
         fi * ((1.0 - fj) * at(i0 + 1, j0) + fj * at(i0 + 1, j0 + 1));
}

double Shape::crosswise_sphericity(const Vec3& n_body) const {
  return crosswise_sphericity_of_area(projected_area(n_body));
}

double Shape::crosswise_sphericity_of_area(double area) const {
  return 0.25 * kPi * equivalent_diameter_ * equivalent_diameter_ / area;
}

std::vector<SubParticle> Shape::subparticles(int count) const {
  if (count < 1) {
    throw ShapeError(fmt::format(
        "sub-particle count = {}: expected an integer >= 1 (1 puts the whole particle at its "
        "centre); set the particle type's subparticles to 1 or more",
        count));
  }
  // The cross-section at scaled height w = z/c is the s2-superellipse scaled by
  // (1 - |w|^s1)^(1/s1), so its area goes as A(w) = (1 - |w|^s1)^(2/s1) (MODEL.md Eq. 1).
  const double s1 = params_.s1;
  auto area = [s1](double w) {
    const double base = std::max(0.0, 1.0 - std::pow(std::fabs(w), s1));
    return std::pow(base, 2.0 / s1);
  };
  auto moment0 = [&](double lo, double hi) { return tanh_sinh(area, lo, hi); };
  auto moment1 = [&](double lo, double hi) {
    return tanh_sinh([&](double w) { return w * area(w); }, lo, hi);
  };
  std::vector<SubParticle> out(static_cast<std::size_t>(count));
  double total = 0.0;
  for (int k = 0; k < count; ++k) {
    const double lo = -1.0 + 2.0 * k / count, hi = -1.0 + 2.0 * (k + 1) / count;
    double m0 = 0.0, m1 = 0.0;
    if (lo < 0.0 && hi > 0.0) {  // |w|^s1 is not smooth at 0 for non-integer s1: split there
      m0 = moment0(lo, 0.0) + moment0(0.0, hi);
      m1 = moment1(lo, 0.0) + moment1(0.0, hi);
    } else {
      m0 = moment0(lo, hi);
      m1 = moment1(lo, hi);
    }
    out[k].z = params_.c * m1 / m0;
    out[k].volume_fraction = m0;
    total += m0;
  }
  for (SubParticle& s : out) s.volume_fraction /= total;
  return out;
}

}  // namespace bedsim::dem
