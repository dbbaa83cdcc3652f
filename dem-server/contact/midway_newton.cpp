#include "contact/midway_newton.hpp"

#include <cmath>

namespace bedsim::dem {
namespace {

// Cholesky factor of a symmetric positive definite 3x3 matrix (lower triangle, reciprocal
// diagonal). Plain code: Eigen's LLT is general-purpose and several times slower at 3x3.
struct Cholesky3 {
  double l00 = 0.0, l10 = 0.0, l11 = 0.0, l20 = 0.0, l21 = 0.0, l22 = 0.0;  // l_ii as 1/l_ii

  bool factor(const Mat3& m) {
    const double d0 = m(0, 0);
    if (!(d0 > 0.0)) return false;
    l00 = 1.0 / std::sqrt(d0);
    l10 = m(1, 0) * l00;
    l20 = m(2, 0) * l00;
    const double d1 = m(1, 1) - l10 * l10;
    if (!(d1 > 0.0)) return false;
    l11 = 1.0 / std::sqrt(d1);
    l21 = (m(2, 1) - l20 * l10) * l11;
    const double d2 = m(2, 2) - l20 * l20 - l21 * l21;
    if (!(d2 > 0.0)) return false;
    l22 = 1.0 / std::sqrt(d2);
    return true;
  }

  Vec3 solve(const Vec3& b) const {
    const double y0 = b[0] * l00;
    const double y1 = (b[1] - l10 * y0) * l11;
    const double y2 = (b[2] - l20 * y0 - l21 * y1) * l22;
    const double x2 = y2 * l22;
    const double x1 = (y1 - l21 * x2) * l11;
    const double x0 = (y0 - l10 * x1 - l20 * x2) * l00;
    return Vec3(x0, x1, x2);
  }
};

struct Residual {
  Vec3 r1 = Vec3::Zero();
  double r2 = 0.0;
  double merit = 0.0;
  double e_n = 0.0, e_g = 0.0;
};

Residual residual(const PairEval& e, double mu, double inv_len) {
  Residual r;
  const double m = mu * mu;
  r.r1 = e.grad_a + m * e.grad_b;
  r.r2 = e.ga - e.gb;
  const double rn = r.r1.norm();
  const double denom = e.na + m * e.nb;
  r.e_n = denom > 0.0 ? rn / denom : 1.0;
  r.e_g = std::fabs(r.r2) * inv_len;
  r.merit = rn * rn + r.r2 * r.r2 * inv_len * inv_len;
  return r;
}

// Smallest curvature of M = H_A + mu^2 H_B across the common normal (1/m): where it is ~ 0
// both surfaces are flat in some tangential direction and the midway point slides freely.
double tangential_curvature(const PairEval& e, const PairHessians& H, double mu) {
  // Relative to A's slope, so that it is a curvature of the level surfaces (2/r for two
  // spheres of radius r).
  Vec3 t1, t2;
  tangent_basis(contact_normal(e, Vec3::UnitZ()), t1, t2);
  return tangential_curvatures(H.a + mu * mu * H.b, e.na, t1, t2).smallest;
}

}  // namespace

bool solve_midway(const PairPotential& P, const Vec3& x0, double mu0, double kappa0, double length,
                  const MidwayOptions& opt, MidwayResult& out) {
  const double inv_len = 1.0 / length;
  // Levenberg-Marquardt: the damping rises (x100, up to 1e-2 / L) after a step the line
  // search had to shorten and falls back (/100, down to damping / L) after a full step.
  const double lambda_min = opt.damping * inv_len, lambda_max = 1e-2 * inv_len;
  double lambda = 100.0 * lambda_min;
  const double cap = opt.step_cap * length;
  Vec3 x = x0;
  double mu = mu0;
  PairEval& e = out.at;  // iterated in place: no copy out at the end
  P.evaluate(x, e);
  Residual r = residual(e, mu, inv_len);
  out.converged = false;
  out.flat = false;
  out.hessians = false;
  PairHessians& H = out.hess;
  double kappa = kappa0;   // tangential curvature at (or next to) x, 1/m; < 0: not known
  bool hess_here = false;  // H holds the Hessians at x
  int it = 0;
  for (;; ++it) {
    if (r.e_n <= opt.tol_normal && r.e_g <= opt.tol_normal) {
      // The curvature (and so the Hessians) matter only if the flat-face bound fails.
      if (kappa < 0.0 && r.e_n * opt.extent > opt.tol_overlap) {
        P.hessians(e, H);
        hess_here = true;
        out.hessians = true;
        kappa = tangential_curvature(e, H, mu);
      }
      const double reach = kappa > 0.0 ? std::min(r.e_n / kappa, opt.extent) : opt.extent;
      if (r.e_n * reach <= opt.tol_overlap) {
        out.converged = true;
        out.flat = kappa >= 0.0 && kappa * length < kFlatCurvature;
        break;
      }
    }
    if (it >= opt.max_iterations) break;
    // Hessians only where a step is taken (trial points need values and gradients only).
    if (!hess_here) {
      P.hessians(e, H);
      hess_here = true;
      // The curvature at the next point is not known: the acceptance test there takes it
      // (with the Hessians, which a further step would need anyway) only if the flat-face
      // bound needs it, which a step converged quadratically (e_n ~ 1e-12) does not. Taking
      // it here, at the point the step leaves, cost 2 % of the settled fixed bed's step.
      kappa = -1.0;
    }
    out.hessians = true;

    // Newton step by the Schur complement of M:
    //   M dx + b dmu = -r1,  g . dx = -r2,  b = 2 mu grad G_B,  g = grad G_A - grad G_B.
    Mat3 M = H.a + (mu * mu) * H.b;
    M(0, 0) += lambda;
    M(1, 1) += lambda;
    M(2, 2) += lambda;
    Cholesky3 chol;
    if (!chol.factor(M)) {
      // Round-off made the (semi-definite) sum slightly indefinite: damp harder once.
      const double extra = 1e-6 * (std::fabs(M.trace()) + inv_len);
      M(0, 0) += extra;
      M(1, 1) += extra;
      M(2, 2) += extra;
      if (!chol.factor(M)) break;
    }
    const Vec3 b = (2.0 * mu) * e.grad_b;
    const Vec3 g = e.grad_a - e.grad_b;
    const Vec3 y1 = chol.solve(r.r1), y2 = chol.solve(b);
    const double schur = g.dot(y2);
    if (!(std::fabs(schur) > 0.0)) break;
    double dmu = (r.r2 - g.dot(y1)) / schur;
    Vec3 dx = -y1 - y2 * dmu;
    const double step = dx.norm();
    if (step > cap) {
      const double s = cap / step;
      dx *= s;
      dmu *= s;
    }
    // mu stays away from zero (mu = 0 drops B from the conditions).
    if (mu + dmu < 0.1 * mu) dmu = -0.9 * mu;

    // Backtracking: full step, then at most 3 halvings; keep the best trial if none passes.
    // On a plateau of the merit (a flat face or straight side, where the normals differ by a
    // constant small tilt until an edge is reached) the full step is kept: it crosses the
    // plateau, where shorter steps and higher damping would crawl.
    double alpha = 1.0;
    Vec3 best_x = x;
    double best_mu = mu;
    PairEval best_e = e;
    Residual best_r = r;
    best_r.merit = INFINITY;
    bool full_step = false, plateau = false;
    for (int k = 0; k < 4; ++k, alpha *= 0.5) {
      const Vec3 xt = x + alpha * dx;
      const double mut = mu + alpha * dmu;
      PairEval et;
      P.evaluate(xt, et);
      const Residual rt = residual(et, mut, inv_len);
      if (rt.merit < best_r.merit || (k == 0 && rt.merit <= (1.0 + 1e-6) * r.merit)) {
        best_r = rt;
        best_x = xt;
        best_mu = mut;
        best_e = et;
      }
      if (rt.merit <= (1.0 - 1e-4 * alpha) * r.merit) {  // sufficient decrease
        full_step = k == 0;
        break;
      }
      if (k == 0 && rt.merit <= (1.0 + 1e-6) * r.merit) {
        plateau = true;
        break;
      }
    }
    if (full_step) {
      lambda = std::max(lambda_min, 0.01 * lambda);
    } else if (!plateau) {
      lambda = std::min(lambda_max, 100.0 * lambda);
      // No trial improved: reject the step and retry with the raised damping (a shorter, more
      // gradient-like step), unless the damping is at its cap, where the best trial is kept
      // anyway so that the iteration can leave a point where it stalls.
      if (!(best_r.merit < r.merit) && lambda < lambda_max) continue;
    }
    x = best_x;
    e = best_e;
    r = best_r;
    // mu^2 = |grad G_A| / |grad G_B| at the solution; an iterate far from that (mu collapsing
    // to 0 drops B from the conditions) is reset to it.
    const double ga = e.na, gb = e.nb;
    const double ratio = gb > 0.0 ? ga / gb : 1.0;
    mu = (best_mu * best_mu < 0.1 * ratio || best_mu * best_mu > 10.0 * ratio) ? std::sqrt(ratio)
                                                                               : best_mu;
    if (mu != best_mu) r = residual(e, mu, inv_len);
    hess_here = false;
  }
  out.x = x;
  out.mu = mu;
  out.kappa = kappa;
  out.iterations = it;
  out.e_n = r.e_n;
  out.e_g = r.e_g;
  return out.converged;
}

}  // namespace bedsim::dem
