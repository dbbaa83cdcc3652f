// Narrow phase of the particle-particle contact: point, normal and overlap of two
// super-ellipsoids (MODEL.md section 2). The protocol, for the engine:
//   - the broad phase (bounding spheres, then obb_overlap) hands over a candidate pair A, B;
//   - the engine keeps one WarmStart per persisting pair, always with the same A, and passes
//     it in; particle_particle updates it;
//   - each thread owns a NarrowPhaseStats; the engine sums them (add) and reports.
// The algorithm (docs/contact.md): the midway point of Podlozhnyuk, Pirker & Kloss (2017,
// Comp. Part. Mech. 4:101-118) on the normalised potentials G = R (F^(1/s1) - 1), solved by
// damped Newton from the warm start, else from a cold start on the line of centres, else along
// a homotopy from the equal-volume spheres; if all fail, the ellipsoid-method minimisation of
// max(G_A, G_B), which cannot fail to bracket the answer. The overlap is measured along the
// midway normal through the midway point: to each particle's support plane where it is
// curved, by a ray cast where it is flat.
#pragma once

#include <cstdint>

#include "contact/contact_point.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// What the engine stores per persisting contact between two steps.
struct WarmStart {
  Vec3 x_body_a = Vec3::Zero();  ///< last midway point, A's body frame, m
  double mu = 1.0;               ///< last multiplier of the midway conditions
  bool valid = false;            ///< false: cold start
  /// The same point in B's body frame, m, and how much it follows B (0: moves with A, 1:
  /// with B): the next start is predicted between the two, weighted by the curvatures.
  Vec3 x_body_b = Vec3::Zero();
  double follow_b = 0.5;
  /// Tangential curvature of the midway conditions at the last touching solve (finish()
  /// takes it with the curvatures it needs anyway), 1/m (< 0: unknown): lets a persisting
  /// contact be accepted without recomputing Hessians.
  double kappa = -1.0;
  /// The last common normal (A's body frame) and whether it holds one: a persisting contact
  /// then re-solves only the two-dimensional common-normal problem from it.
  Vec3 n_body_a = Vec3::UnitZ();
  bool normal_valid = false;
};

/// Tolerances of the narrow phase (docs/contact.md, "Tolerances"). L is the smallest
/// semi-axis of the pair.
struct NarrowPhaseOptions {
  /// Newton accepts a point when e_n = |grad G_A + mu^2 grad G_B| / (|grad G_A| +
  /// mu^2 |grad G_B|) (~ the angle between the two surface normals, rad) and
  /// e_g = |G_A - G_B| / L are below this ...
  double tolerance = 1e-6;
  /// ... and the overlap error it predicts for stopping there, e_n x (distance to the exact
  /// point: e_n / curvature, at most the contact's extent on flat faces), is below
  /// overlap_tolerance x L.
  double overlap_tolerance = 1e-8;
  int max_iterations = 30;            ///< Newton iterations per solve
  double step_cap = 0.5;              ///< largest Newton step, in units of L
  double damping = 1e-6;              ///< Levenberg-Marquardt lambda = damping / L
  double ray_tolerance = 1e-10;       ///< ray casts to the surfaces, in units of L
  int homotopy_stages = 4;            ///< sphere -> shape stages after a failed cold start
  int fallback_iterations = 3000;     ///< ellipsoid-method iterations
  double fallback_tolerance = 1e-12;  ///< bracket on min max(G_A, G_B), in units of L
  bool analytic_spheres = true;       ///< sphere pairs by the closed form (false: general solver)
};

/// Counters, per thread; all counts are of particle_particle calls unless stated.
struct NarrowPhaseStats {
  std::uint64_t calls = 0;                ///< every call
  std::uint64_t analytic = 0;             ///< sphere pairs done by the closed form
  std::uint64_t converged_warm = 0;       ///< Newton converged from the warm start
  std::uint64_t converged_cold = 0;       ///< ... from the cold start (line of centres)
  std::uint64_t homotopy = 0;             ///< cold start failed, homotopy run
  std::uint64_t fallback = 0;             ///< homotopy failed, ellipsoid-method fallback run
  std::uint64_t fallback_contact = 0;     ///< fallback runs that found the pair touching
  std::uint64_t failures = 0;             ///< fallback could not decide (best estimate returned)
  std::uint64_t flat = 0;                 ///< converged on a flat contact (face or line)
  std::uint64_t touching = 0;             ///< calls that returned Touching
  std::uint64_t iterations = 0;           ///< Newton iterations, all solves and stages
  std::uint64_t common_normal_warm = 0;   ///< persisting contacts solved from the last normal
  std::uint64_t common_normal = 0;        ///< midway results refined to the common normal
  std::uint64_t fallback_iterations = 0;  ///< ellipsoid-method iterations

  void add(const NarrowPhaseStats& o) {
    calls += o.calls;
    analytic += o.analytic;
    converged_warm += o.converged_warm;
    converged_cold += o.converged_cold;
    homotopy += o.homotopy;
    fallback += o.fallback;
    fallback_contact += o.fallback_contact;
    failures += o.failures;
    flat += o.flat;
    touching += o.touching;
    iterations += o.iterations;
    common_normal_warm += o.common_normal_warm;
    common_normal += o.common_normal;
    fallback_iterations += o.fallback_iterations;
  }
};

/// Contact between particles A and B.
/// [in] A, pa: shape and pose of A; [in] B, pb: of B; [in,out] warm: the pair's warm start
/// (read if valid, always rewritten); [out] out: the unit normal n from A into B (the midway
/// normal), the overlap (m, > 0) along n through the midway point X, the sum of each
/// particle's depth below X (to its support plane normal to n where the particle is curved,
/// by a ray cast where it is flat), and the contact point midway between the two surface
/// points on that line; on Separated the normal, the midpoint between the two support planes
/// and minus the gap between them as the overlap (<= 0); [in,out] stats; [in] opt.
/// Never returns Separated for a pair it has not shown to be apart (converged Newton, or the
/// fallback's bracket); a fallback that cannot decide returns its best estimate and counts a
/// failure. Pairs whose overlap is below ~ tolerance x L may come back either way.
/// No allocation, no virtual calls; deterministic.
ContactStatus particle_particle(const Shape& A, const Pose& pa, const Shape& B, const Pose& pb,
                                WarmStart& warm, ContactPoint& out, NarrowPhaseStats& stats,
                                const NarrowPhaseOptions& opt = {});

}  // namespace bedsim::dem
