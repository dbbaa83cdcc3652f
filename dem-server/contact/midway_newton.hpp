// Newton's method on the midway-point conditions of a super-ellipsoid pair (Podlozhnyuk,
// Pirker & Kloss 2017, Comp. Part. Mech. 4:101-118, section 3.2), on the normalised potentials
// of shape/potential.hpp:
//     grad G_A(X) + mu^2 grad G_B(X) = 0,     G_A(X) - G_B(X) = 0,
// unknowns X (A's body frame) and mu. These are the optimality conditions of the convex
// problem min_X max(G_A(X), G_B(X)), so every solution with mu != 0 is its global minimiser:
// no spurious roots. Internal to the contact room; docs/contact.md explains every choice.
#pragma once

#include "contact/pair_potential.hpp"

namespace bedsim::dem {

/// Tangential curvature x L below which a contact surface counts as flat (a face, or a side
/// along its straight direction): a blocky face curves like (distance/size)^(s1-2).
constexpr double kFlatCurvature = 0.05;

struct MidwayOptions {
  double tol_normal;   ///< accept when e_n <= tol_normal and e_g <= tol_normal ...
  double tol_overlap;  ///< ... and the predicted overlap error <= tol_overlap (m)
  double extent;       ///< size of the pair's contact region at most (m), see below
  int max_iterations;  ///< Newton iterations
  double step_cap;     ///< largest |dX| per iteration, in units of L
  double damping;      ///< Levenberg-Marquardt term lambda = damping / L added to M
};

/// The outcome of one solve.
struct MidwayResult {
  Vec3 x = Vec3::Zero();  ///< midway point, A's body frame, m
  double mu = 1.0;        ///< multiplier (mu^2 = |grad G_A| / |grad G_B| at the solution)
  double kappa = -1.0;    ///< tangential curvature of the level surfaces near x, 1/m (< 0: unknown)
  PairEval at;            ///< potentials and gradients at x
  PairHessians hess;      ///< Hessians at x or at the last point a step was taken from
  bool hessians = false;  ///< hess is set
  int iterations = 0;     ///< Newton steps taken
  bool converged = false;
  bool flat = false;  ///< the contact is flat (tangential curvature x L < 1e-3)
  double e_n = 0.0;   ///< |grad G_A + mu^2 grad G_B| / (|grad G_A| + mu^2 |grad G_B|)
  double e_g = 0.0;   ///< |G_A - G_B| / L
};

/// Solves the midway conditions from (x0, mu0).
/// Each iteration: the 4x4 Newton system [M, 2 mu g_B; (g_A - g_B)^T, 0] with
/// M = H_A + mu^2 H_B + lambda I (M is positive semi-definite because both G are convex; the
/// small lambda makes it definite where flat faces make it singular), solved by Cholesky of M
/// and the Schur complement; the step is capped at step_cap L; a backtracking line search on
/// |r_1|^2 + (r_2/L)^2 halves the step at most 3 times and then keeps the best trial point
/// (plain backtracking stalls on flat faces). Converged when e_n, e_g <= tol_normal and the
/// overlap the remaining Newton steps could still change, e_n times the distance to the
/// solution (e_n / kappa for a tangential curvature kappa of the level surfaces, at most the
/// extent where flat faces make the point slide), is <= tol_overlap: curved contacts stop as
/// soon as the normal is good, flat ones (where the point is not unique but the overlap
/// varies with it if the faces are tilted) iterate until the overlap is.
/// [in] P: the pair; [in] x0, mu0: start; [in] kappa0: tangential curvature near x0 if known
/// (1/m; < 0: unknown), e.g. from the last step, for the test at x0 (elsewhere it is computed
/// from the Hessians where the test needs it); [in] length: L, m (smallest semi-axis of the
/// pair); [in] opt; [out] out. Returns out.converged.
bool solve_midway(const PairPotential& P, const Vec3& x0, double mu0, double kappa0, double length,
                  const MidwayOptions& opt, MidwayResult& out);

}  // namespace bedsim::dem
