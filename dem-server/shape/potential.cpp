#include "shape/potential.hpp"

#include <algorithm>

namespace bedsim::dem {
namespace {

// Support point and dual norm of the 2-D p-ball for a direction g = (g1, g2) >= 0: the
// maximiser of g . y over ||y||_p <= 1 is y_i = (g_i / ||g||_q)^(1/(p-1)), 1/p + 1/q = 1
// (Hoelder). With m = max g_i, r = min/max and t = r^(1/(p-1)), so that r^q = r t:
//   y_max = (1 + r^q)^(-1/p),  y_min = t y_max,  ||g||_q = m (1 + r^q)^(1/q) = m (1 + r^q) y_max,
// two powers instead of four. `root` and `root_m` (may be null: std::pow): the fixed-exponent
// tables of p and p - 1.
void ball2_support(double g1, double g2, double p, const FixedRoots* root, const FixedRoots* root_m,
                   double& y1, double& y2, double& dual) {
  const double m = std::max(g1, g2);
  if (!(m > 0.0)) {
    y1 = y2 = dual = 0.0;
    return;
  }
  if (p == 2.0) {
    dual = std::sqrt(g1 * g1 + g2 * g2);
    y1 = g1 / dual;
    y2 = g2 / dual;
    return;
  }
  const double ratio = std::min(g1, g2) / m;
  const double t = root_m != nullptr ? root_m->nth_root(ratio) : std::pow(ratio, 1.0 / (p - 1.0));
  const double rq = ratio * t;
  const double ymax = root != nullptr ? root->inverse_root(rq) : std::pow(1.0 + rq, -1.0 / p);
  dual = m * (1.0 + rq) * ymax;
  y1 = g1 >= g2 ? ymax : t * ymax;
  y2 = g1 >= g2 ? t * ymax : ymax;
}

// The dual norm ||(g1, g2)||_q of g >= 0 for the p-ball.
double dual_norm(double g1, double g2, double p, const FixedRoots* root, const FixedRoots* root_m) {
  double y1, y2, dual;
  ball2_support(g1, g2, p, root, root_m, y1, y2, dual);
  return dual;
}

}  // namespace

Vec3 SuperellipsoidPotential::support(const Vec3& d) const {
  double su, sv, dr, rho, wz, hval;
  ball2_support(a * std::fabs(d[0]), b * std::fabs(d[1]), s2, roots2, roots2m, su, sv, dr);
  ball2_support(dr, c * std::fabs(d[2]), s1, roots1, roots1m, rho, wz, hval);
  return Vec3(std::copysign(a * rho * su, d[0]), std::copysign(b * rho * sv, d[1]),
              std::copysign(c * wz, d[2]));
}

double SuperellipsoidPotential::support_value(const Vec3& d) const {
  return dual_norm(dual_norm(a * std::fabs(d[0]), b * std::fabs(d[1]), s2, roots2, roots2m),
                   c * std::fabs(d[2]), s1, roots1, roots1m);
}

}  // namespace bedsim::dem
