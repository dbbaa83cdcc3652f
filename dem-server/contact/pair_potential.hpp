// The two potentials of a contact pair expressed in A's body frame: the frame in which every
// narrow-phase iteration works. A's potential is then evaluated without any transform, B's
// after one rotation; the warm start is kept in this frame (it moves with A).
// Internal to the contact room (narrow_phase.cpp, midway_newton.cpp, minimax_fallback.cpp).
#pragma once

#include <cmath>

#include "shape/potential.hpp"

namespace bedsim::dem {

/// Potentials and gradients of both particles at one point, A's body frame.
struct PairEval {
  double ga = 0.0, gb = 0.0;                          ///< G_A(x), G_B(x), m
  Vec3 grad_a = Vec3::Zero(), grad_b = Vec3::Zero();  ///< gradients (-), A's frame
  double na = 0.0, nb = 0.0;                          ///< |grad_a|, |grad_b| (-)
  PotentialCache cache_a{}, cache_b{};                ///< for the Hessians
};

/// Hessians of both potentials at one point, A's frame (1/m).
struct PairHessians {
  Mat3 a = Mat3::Zero(), b = Mat3::Zero();
};

struct PairPotential {
  // By reference: the shapes' own potentials (or a homotopy stage's), which outlive the pair;
  // copying two of them per narrow-phase call was a measurable share of it.
  const SuperellipsoidPotential& a;
  const SuperellipsoidPotential& b;
  Mat3 rot;  ///< B body -> A body: R_A^T R_B
  Vec3 pos;  ///< B's centroid in A's body frame, m

  /// The point x (A's frame) in B's body frame.
  Vec3 to_b(const Vec3& x) const { return rot.transpose() * (x - pos); }

  /// G and grad G of both at x (A's frame, m), and the caches for complete_hessians().
  void evaluate(const Vec3& x, PairEval& e) const {
    e.ga = a.value(x, e.grad_a, e.cache_a);
    Vec3 gb;
    e.gb = b.value(to_b(x), gb, e.cache_b);
    e.grad_b.noalias() = rot * gb;
    // Every user of an evaluation needs the slopes (the residual, the normal, the curvatures):
    // taken once here.
    e.na = e.grad_a.norm();
    e.nb = e.grad_b.norm();
  }

  /// [out] H: the Hessians at the point evaluate() filled e for.
  void hessians(const PairEval& e, PairHessians& H) const {
    a.hessian(e.cache_a, H.a);
    Mat3 hb;
    b.hessian(e.cache_b, hb);
    const Mat3 t = rot * hb;
    H.b.noalias() = t * rot.transpose();
  }
};

/// The contact normal at an evaluation: the bisector of the two unit gradients, from A into B
/// (the midway conditions make them opposite). [in] fallback: its direction is used if they
/// cancel (need not be unit; normalised only then).
inline Vec3 contact_normal(const PairEval& e, const Vec3& fallback) {
  const Vec3 ua = e.na > 0.0 ? Vec3(e.grad_a / e.na) : e.grad_a;
  const Vec3 ub = e.nb > 0.0 ? Vec3(e.grad_b / e.nb) : e.grad_b;
  const Vec3 n = ua - ub;
  const double nn = n.norm();
  return nn > 0.0 ? Vec3(n / nn) : Vec3(fallback.normalized());
}

/// An orthonormal basis (t1, t2) of the plane normal to the unit n.
inline void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2) {
  const Vec3 helper = std::fabs(n[0]) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  t1 = n.cross(helper).normalized();
  t2 = n.cross(t1);
}

/// Curvatures (1/m) across the normal of a level surface with Hessian H and gradient g: the
/// mean and the smaller principal one of H projected on the tangent plane (t1, t2), over
/// [in] slope = |g| (for a sphere of radius r with G the signed distance: 1/r and 1/r).
struct Curvatures {
  double mean, smallest;
};
/// H projected on the tangent plane (t1, t2): the symmetric 2 x 2 matrix t_i . H t_j.
struct TangentForm {
  double m11, m12, m22;
};
inline TangentForm tangent_form(const Mat3& H, const Vec3& t1, const Vec3& t2) {
  const Vec3 h1 = H * t1, h2 = H * t2;
  return {t1.dot(h1), t2.dot(h1), t2.dot(h2)};
}
inline Curvatures curvatures(const TangentForm& f, double slope) {
  const double inv = 1.0 / slope;
  const double mean = 0.5 * (f.m11 + f.m22), dif = 0.5 * (f.m11 - f.m22);
  return {mean * inv, (mean - std::sqrt(dif * dif + f.m12 * f.m12)) * inv};
}
inline Curvatures tangential_curvatures(const Mat3& H, double slope, const Vec3& t1,
                                        const Vec3& t2) {
  return curvatures(tangent_form(H, t1, t2), slope);
}

/// Distance t >= 0 along the unit direction d from x, a point inside, to the surface G = 0 of
/// `p` (x, d in p's body frame; 0 when x is not inside). g(t) = G(x + t d) is convex; the first
/// step solves its quadratic model g0 + s0 t + curv t^2 / 2 (g0 = G(x), s0 = grad G . d,
/// curv = d^T H d, any estimate >= 0: 0 gives a Newton step), then Newton steps follow, which
/// from beyond the root descend onto it monotonically and quadratically. Stops when the
/// predicted error of the next step is below tol (m); where the slope is not positive a
/// bracketing bisection takes over. Returns t (m). [out] cosine (may be null): grad G . d /
/// |grad G| at the last Newton iterate, beside the root by less than tol: how squarely the
/// surface meets the ray there (1: at right angles); 0 where the bisection took over.
double ray_to_surface(const SuperellipsoidPotential& p, const Vec3& x, const Vec3& d, double g0,
                      double s0, double curv, double tol, double* cosine = nullptr);

}  // namespace bedsim::dem
