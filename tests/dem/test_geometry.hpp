// Independent references for the shape and contact tests: the super-ellipsoid inequality
// written directly with std::pow, composite Gauss-Legendre quadrature, dense surface sampling
// with zoom refinement. None of it calls the code under test.
#pragma once

#include <cmath>
#include <functional>
#include <vector>

#include <Eigen/Dense>

namespace bedsim::dem::testref {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = 3.14159265358979323846;

/// MODEL.md Eq. 1 as written: F(x) = (|x/a|^s2 + |y/b|^s2)^(s1/s2) + |z/c|^s1.
inline double inside_outside(const Vec3& x, double a, double b, double c, double s1, double s2) {
  return std::pow(std::pow(std::fabs(x[0] / a), s2) + std::pow(std::fabs(x[1] / b), s2), s1 / s2) +
         std::pow(std::fabs(x[2] / c), s1);
}

/// Surface point of the super-ellipsoid in the direction (theta, phi) from the centre (polar
/// angle from z), found by scaling: F(t omega) = t^s1 F(omega).
inline Vec3 radial_surface_point(double theta, double phi, double a, double b, double c, double s1,
                                 double s2) {
  const Vec3 w(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
  return w / std::pow(inside_outside(w, a, b, c, s1, s2), 1.0 / s1);
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n; Golub-Welsch not needed).
inline void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.assign(n, 0.0);
  w.assign(n, 0.0);
  // P_n(z) and P_n'(z) by the three-term recurrence.
  auto legendre = [n](double z, double& p, double& dp) {
    double p0 = 1.0, p1 = z;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    p = p1;
    dp = n * (z * p1 - p0) / (z * z - 1.0);
  };
  for (int i = 0; i < n; ++i) {
    double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), p = 0.0, dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      legendre(z, p, dp);
      const double dz = p / dp;
      z -= dz;
      if (std::fabs(dz) < 1e-16) break;
    }
    legendre(z, p, dp);
    x[i] = z;
    w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

/// Composite 16-point Gauss-Legendre of f over [lo, hi] on `panels` equal panels.
inline double gauss(const std::function<double(double)>& f, double lo, double hi, int panels = 64) {
  static std::vector<double> x, w;
  if (x.empty()) gauss_legendre(16, x, w);
  const double h = (hi - lo) / panels;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double mid = lo + (p + 0.5) * h;
    for (std::size_t i = 0; i < x.size(); ++i) sum += w[i] * f(mid + 0.5 * h * x[i]);
  }
  return 0.5 * h * sum;
}

/// Integral over [0, 1] of f(u), where f behaves like (1 - u^s)^alpha at u = 1 (a root
/// singularity of its derivative): substitute u = 1 - (1 - t)^k with k = 2s, which makes the
/// integrand vanish smoothly at t = 1, then integrate with composite Gauss-Legendre.
inline double gauss_profile(const std::function<double(double)>& f, double s, int panels = 200) {
  const double k = 2.0 * s;
  return gauss(
      [&](double t) {
        const double one_minus = std::pow(1.0 - t, k);
        return f(1.0 - one_minus) * k * std::pow(1.0 - t, k - 1.0);
      },
      0.0, 1.0, panels);
}

/// Extreme of objective over the surface: a (theta, phi) grid of the radial parametrisation,
/// then repeated zooms (the grid shrunk around the best point). Returns the best value and
/// sets best_x. Sign: maximises.
inline double surface_max(const std::function<double(const Vec3&)>& objective, double a, double b,
                          double c, double s1, double s2, Vec3& best_x, int grid = 400,
                          int zooms = 12) {
  double t0 = 0.0, t1 = kPi, p0 = -kPi, p1 = kPi;
  double best = -INFINITY;
  double bt = 0.0, bp = 0.0;
  for (int z = 0; z <= zooms; ++z) {
    for (int i = 0; i <= grid; ++i) {
      const double t = t0 + (t1 - t0) * i / grid;
      for (int j = 0; j <= grid; ++j) {
        const double p = p0 + (p1 - p0) * j / grid;
        const Vec3 x = radial_surface_point(t, p, a, b, c, s1, s2);
        const double v = objective(x);
        if (v > best) {
          best = v;
          best_x = x;
          bt = t;
          bp = p;
        }
      }
    }
    const double dt = 4.0 * (t1 - t0) / grid, dp = 4.0 * (p1 - p0) / grid;
    t0 = bt - dt;
    t1 = bt + dt;
    p0 = bp - dp;
    p1 = bp + dp;
  }
  return best;
}

inline Mat3 rotation(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

}  // namespace bedsim::dem::testref
