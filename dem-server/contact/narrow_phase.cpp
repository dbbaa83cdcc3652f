#include "contact/narrow_phase.hpp"

#include <algorithm>
#include <cmath>

#include "contact/midway_newton.hpp"
#include "contact/minimax_fallback.hpp"
#include "contact/pair_potential.hpp"

namespace bedsim::dem {
namespace {

MidwayOptions midway_options(const NarrowPhaseOptions& o, double length, double extent) {
  return MidwayOptions{
      o.tolerance, o.overlap_tolerance * length, extent, o.max_iterations, o.step_cap, o.damping};
}

// Largest extent of a contact region between A and B: the diameter of the smaller one.
double contact_extent(const Shape& A, const Shape& B) {
  return 2.0 * std::min(A.bounding_radius(), B.bounding_radius());
}

// Cold start: the point of the line of centres where G_A = G_B (exact for two spheres), and
// mu^2 = the ratio of the slopes of G_A and G_B along that line.
void cold_start(const PairPotential& P, Vec3& x0, double& mu0) {
  const double dist = P.pos.norm();
  const Vec3 u = dist > 0.0 ? Vec3(P.pos / dist) : Vec3::UnitZ();
  const double rho_a = 1.0 / P.a.gauge(u);  // centre of A to its surface along u, m
  const double rho_b = 1.0 / P.b.gauge(-(P.rot.transpose() * u));
  const double ka = P.a.scale / rho_a, kb = P.b.scale / rho_b;  // slopes of G_A, -G_B
  const double s = (P.a.scale - P.b.scale + kb * dist) / (ka + kb);
  x0 = s * u;
  mu0 = std::sqrt(ka / kb);
}

// The potential of the homotopy stage t in [0, 1]: semi-axes from the equal-volume radius r to
// (a, b, c) linearly, blockiness from 2 to s geometrically (2 (s/2)^t: the shape changes about
// evenly per stage), the same scale R. t = 1 is the shape itself.
SuperellipsoidPotential stage_potential(const Shape& S, double t) {
  if (t >= 1.0) return S.potential();
  const ShapeParams& p = S.params();
  const double r = 0.5 * S.equivalent_diameter();
  return SuperellipsoidPotential::make(r + t * (p.a - r), r + t * (p.b - r), r + t * (p.c - r),
                                       2.0 * std::pow(0.5 * p.s1, t), 2.0 * std::pow(0.5 * p.s2, t),
                                       S.potential().scale);
}

bool normals_oppose(const PairEval& e) {
  const double na = e.grad_a.norm(), nb = e.grad_b.norm();
  if (!(na > 0.0 && nb > 0.0)) return false;
  return e.grad_a.dot(e.grad_b) < -0.99 * na * nb;
}

// Homotopy from the equal-volume spheres (whose midway point is the exact cold start) to the
// shapes, each stage's solution starting the next.
bool homotopy(const Shape& A, const Shape& B, const PairPotential& P, double length,
              const NarrowPhaseOptions& opt, MidwayResult& res, NarrowPhaseStats& stats) {
  PairPotential stage = P;
  stage.a = stage_potential(A, 0.0);
  stage.b = stage_potential(B, 0.0);
  Vec3 x;
  double mu;
  cold_start(stage, x, mu);
  const MidwayOptions mo = midway_options(opt, length, contact_extent(A, B));
  bool ok = false;
  for (int k = 1; k <= opt.homotopy_stages; ++k) {
    const double t = static_cast<double>(k) / opt.homotopy_stages;
    stage.a = stage_potential(A, t);
    stage.b = stage_potential(B, t);
    ok = solve_midway(stage, x, mu, -1.0, length, mo, res);
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    x = res.x;
    mu = res.mu;
  }
  return ok && normals_oppose(res.at);
}

// Writes the contact from the midway point x (A's frame) with its evaluation e; H (may be
// null) are Hessians near x, used to start the ray casts and to weigh the warm start.
ContactStatus finish(const PairPotential& P, const Pose& pa, const Vec3& x, double mu, double kappa,
                     const PairEval& e, const PairHessians* H, bool touching, double ray_tol,
                     WarmStart& warm, ContactPoint& out) {
  const Vec3 na = e.grad_a.normalized(), nb = e.grad_b.normalized();
  Vec3 n = na - nb;
  const double nn = n.norm();
  n = nn > 0.0 ? Vec3(n / nn) : Vec3(P.pos.normalized());
  warm.kappa = kappa;
  warm.x_body_a = x;
  warm.x_body_b = P.to_b(x);
  warm.mu = mu;
  warm.valid = true;
  if (H) {
    // A contact point moves with the more sharply curved surface: for two spheres it
    // follows B by r_A / (r_A + r_B) = kappa_B / (kappa_A + kappa_B) when B slides on A.
    const Vec3 helper = std::fabs(n[0]) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    const Vec3 t1 = n.cross(helper).normalized(), t2 = n.cross(t1);
    const double ka = (t1.dot(H->a * t1) + t2.dot(H->a * t2)) / e.grad_a.norm();
    const double kb = (t1.dot(H->b * t1) + t2.dot(H->b * t2)) / e.grad_b.norm();
    if (ka + kb > 0.0) warm.follow_b = std::clamp(kb / (ka + kb), 0.0, 1.0);
  }
  out.normal = pa.rotation * n;
  if (!touching) {
    // Gap to first order: each G is ~ |grad G| times the distance to its surface.
    const double gap =
        e.ga / std::max(e.grad_a.dot(n), 1e-300) + e.gb / std::max(-e.grad_b.dot(n), 1e-300);
    out.point = pa.position + pa.rotation * x;
    out.overlap = -gap;
    return ContactStatus::Separated;
  }
  // Overlap by ray casts along the normal from the midway point (inside both) to each
  // surface; the contact point is midway between the two surface points.
  const double ca = H ? std::max(0.0, n.dot(H->a * n)) : 0.0;
  const double cb = H ? std::max(0.0, n.dot(H->b * n)) : 0.0;
  const double ta = ray_to_surface(P.a, x, n, e.ga, e.grad_a.dot(n), ca, ray_tol);
  const Vec3 nb_body = P.rot.transpose() * n;
  const double tb = ray_to_surface(P.b, P.to_b(x), -nb_body, e.gb, -e.grad_b.dot(n), cb, ray_tol);
  out.overlap = ta + tb;
  out.point = pa.position + pa.rotation * (x + (0.5 * (ta - tb)) * n);
  return ContactStatus::Touching;
}

ContactStatus finish(const PairPotential& P, const Pose& pa, const MidwayResult& res, bool touching,
                     double ray_tol, WarmStart& warm, ContactPoint& out) {
  return finish(P, pa, res.x, res.mu, res.kappa, res.at, res.hessians ? &res.hess : nullptr,
                touching, ray_tol, warm, out);
}

ContactStatus sphere_pair(const Shape& A, const Pose& pa, const Shape& B, const Pose& pb,
                          ContactPoint& out) {
  const double ra = A.params().a, rb = B.params().a;
  const Vec3 d = pb.position - pa.position;
  const double dist = d.norm();
  out.normal = dist > 0.0 ? Vec3(d / dist) : Vec3::UnitZ();
  out.overlap = ra + rb - dist;
  out.point = pa.position + (ra - 0.5 * out.overlap) * out.normal;
  return out.overlap > 0.0 ? ContactStatus::Touching : ContactStatus::Separated;
}

}  // namespace

ContactStatus particle_particle(const Shape& A, const Pose& pa, const Shape& B, const Pose& pb,
                                WarmStart& warm, ContactPoint& out, NarrowPhaseStats& stats,
                                const NarrowPhaseOptions& opt) {
  ++stats.calls;
  if (opt.analytic_spheres && A.is_sphere() && B.is_sphere()) {
    ++stats.analytic;
    const ContactStatus s = sphere_pair(A, pa, B, pb, out);
    if (s == ContactStatus::Touching) ++stats.touching;
    return s;
  }
  const PairPotential P{A.potential(), B.potential(), pa.rotation.transpose() * pb.rotation,
                        pa.rotation.transpose() * (pb.position - pa.position)};
  const ShapeParams& sa = A.params();
  const ShapeParams& sb = B.params();
  const double length = std::min({sa.a, sa.b, sa.c, sb.a, sb.b, sb.c});
  const MidwayOptions mo = midway_options(opt, length, contact_extent(A, B));
  const double ray_tol = opt.ray_tolerance * length;

  MidwayResult res;
  bool ok = false;
  if (warm.valid) {
    const Vec3 x_warm =
        (1.0 - warm.follow_b) * warm.x_body_a + warm.follow_b * (P.rot * warm.x_body_b + P.pos);
    ok = solve_midway(P, x_warm, warm.mu, warm.kappa, length, mo, res) && normals_oppose(res.at);
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    if (ok) ++stats.converged_warm;
  }
  Vec3 x0 = Vec3::Zero();
  double mu0 = 1.0;
  if (!ok) {
    cold_start(P, x0, mu0);
    ok = solve_midway(P, x0, mu0, -1.0, length, mo, res) && normals_oppose(res.at);
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    if (ok) ++stats.converged_cold;
  }
  if (!ok && opt.homotopy_stages > 0) {
    ++stats.homotopy;
    ok = homotopy(A, B, P, length, opt, res, stats);
  }
  if (ok) {
    if (res.flat) ++stats.flat;
    const bool touching = std::max(res.at.ga, res.at.gb) < 0.0;
    if (touching) ++stats.touching;
    return finish(P, pa, res, touching, ray_tol, warm, out);
  }

  // Fallback: bracket min max(G_A, G_B). Its minimiser lies in {G_A <= Phi(x0)}, a copy of A
  // scaled about its centre by h = 1 + Phi(x0)/R_A, and likewise in B's copy: start from the
  // smaller of the two balls that hold them.
  ++stats.fallback;
  const double phi0 = std::max(P.a.value(x0), P.b.value(P.to_b(x0)));
  const double reach_a = A.bounding_radius() * (1.0 + std::max(0.0, phi0) / P.a.scale);
  const double reach_b = B.bounding_radius() * (1.0 + std::max(0.0, phi0) / P.b.scale);
  const bool around_a = reach_a <= reach_b;
  MinimaxResult mm;
  minimise_max_potential(P, around_a ? Vec3::Zero() : P.pos, around_a ? reach_a : reach_b,
                         opt.fallback_tolerance * length, opt.fallback_iterations, mm);
  stats.fallback_iterations += static_cast<std::uint64_t>(mm.iterations);
  bool touching = mm.upper < 0.0;  // a point inside both: certified
  const bool apart = mm.lower > 0.0;
  if (!touching && !apart && !mm.bracketed) {
    // Undecided: count it, and report the best estimate (touching if the best point is inside
    // both to within the bracket).
    ++stats.failures;
    touching = mm.upper <= 0.5 * (mm.upper - mm.lower);
  }
  // Polish: Newton from the fallback's point gives the midway normal; keep it only if it
  // agrees with the certificate.
  PairEval e;
  P.evaluate(mm.x, e);
  const double gna = e.grad_a.norm(), gnb = e.grad_b.norm();
  const double mu_f = gna > 0.0 && gnb > 0.0 ? std::sqrt(gna / gnb) : 1.0;
  if (solve_midway(P, mm.x, mu_f, -1.0, length, mo, res) && normals_oppose(res.at) &&
      ((std::max(res.at.ga, res.at.gb) < 0.0) == touching)) {
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    if (touching) {
      ++stats.fallback_contact;
      ++stats.touching;
    }
    return finish(P, pa, res, touching, ray_tol, warm, out);
  }
  if (!touching) return finish(P, pa, mm.x, mu_f, -1.0, e, nullptr, false, ray_tol, warm, out);
  ++stats.fallback_contact;
  ++stats.touching;
  if (std::max(e.ga, e.gb) < 0.0) {
    return finish(P, pa, mm.x, mu_f, -1.0, e, nullptr, true, ray_tol, warm, out);
  }
  // Undecided and the best point not inside both: estimate the overlap from the bracket's
  // middle (each particle penetrated by about -Phi / |grad G| at the minimiser).
  finish(P, pa, mm.x, mu_f, -1.0, e, nullptr, false, ray_tol, warm, out);
  const double slope = 0.5 * (gna + gnb);
  out.overlap = slope > 0.0 ? std::max(0.0, -(mm.upper + mm.lower)) / slope : 0.0;
  return ContactStatus::Touching;
}

}  // namespace bedsim::dem
