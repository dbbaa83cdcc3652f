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
#include <string>

#include "contact/contact_point.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// A touching contact whose point is unique (both surfaces curved there, or a midway point
/// whose conditions curve in every tangential direction: not a flat on a flat), kept in both
/// bodies so that the next steps can take it without a solve while the pair has barely moved
/// relative to itself: the gap's first variation (docs/contact.md, "Held contacts").
struct HeldContact {
  Vec3 point_a = Vec3::Zero();    ///< the contact point at the last solve, A's body frame, m
  Vec3 point_b = Vec3::Zero();    ///< the same point in B's body frame, m
  Vec3 normal_a = Vec3::UnitZ();  ///< the normal at the last solve, A's body frame
  Vec3 normal_b = Vec3::UnitZ();  ///< the same normal in B's body frame
  double overlap = 0.0;           ///< at the last solve, m
  /// The largest slip^2 (m^2) of A's material point past B's in the tangent plane for which
  /// the overlap's second-order change, curvature x slip^2 / 2, stays below the solver's own
  /// overlap tolerance; 0: not holdable (flat, apart, or never solved).
  double slip2 = 0.0;
  /// The largest approach^2 (m^2) of the two points along the normal (a midway point's
  /// overlap follows the approach to first order only; a common normal's exactly).
  double approach2 = 0.0;
  std::uint32_t steps = 0;  ///< steps taken without a solve since the last one
  std::uint32_t pad = 0;    // explicit, so that checkpoints hold no uninitialised bytes
};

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
  /// Or (1; never both) n_body_a is the direction along which the last solve found the pair
  /// apart: while the two support planes normal to it still leave a gap, the pair is apart
  /// (a separating axis), shown without a solve. A byte that checkpoints of earlier builds
  /// left as padding: any direction's gap is a proof, so whatever they hold is safe.
  std::uint8_t apart_valid = 0;
  /// The last contact, for the steps that hold it instead of solving.
  HeldContact hold;
};

/// The warm start of a pair seen from the other side: first and second member traded places
/// (Engine::sort_spatially). R_first, R_second: the rotations of the new first and second
/// member. The midway conditions grad G_A + mu^2 grad G_B = 0, G_A = G_B hold for (B, A) with
/// 1 / mu; the point's two body-frame copies trade places, it follows the new second as it
/// followed the first; the common normal (A's frame, from A to B) turns; the held contact's
/// two copies of its point trade places, and of its normal, reversed.
void see_from_the_other_side(WarmStart& w, const Mat3& R_first, const Mat3& R_second);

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
  /// Held contacts (docs/contact.md): a touching contact with a unique point is taken from the
  /// last solve, moved with the two bodies and its overlap changed by the normal approach of
  /// its two material points, for at most this many steps (0: solve at every step) ...
  int hold_steps = 16;
  /// ... while the two bodies' copies of the normal differ by at most this angle (rad: the
  /// true normal lies between the two, so the held one, their bisector, is off by at most half
  /// of it, the solver's `tolerance`) and the points' slip and approach are within the
  /// curvature's bounds (HeldContact::slip2, approach2).
  double hold_tilt = 2e-6;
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
  std::uint64_t held = 0;                 ///< touching contacts taken from the last solve (no solve)
  std::uint64_t apart = 0;                ///< shown apart along the last separating direction (no solve)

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
    held += o.held;
    apart += o.apart;
  }
};

/// One line for a log: how the calls were answered (the closed form, held, apart along the
/// last separating direction, the last common normal, warm or cold midway solves, homotopy,
/// fallback), as shares of all calls, and the Newton iterations per call that went to the
/// midway solve. "contact solver: no calls" when there were none.
std::string describe(const NarrowPhaseStats& s);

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
