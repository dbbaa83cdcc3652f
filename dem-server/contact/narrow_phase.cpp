#include "contact/narrow_phase.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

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
  if (!(e.na > 0.0 && e.nb > 0.0)) return false;
  return e.grad_a.dot(e.grad_b) < -0.99 * e.na * e.nb;
}

// Homotopy from the equal-volume spheres (whose midway point is the exact cold start) to the
// shapes, each stage's solution starting the next.
bool homotopy(const Shape& A, const Shape& B, const PairPotential& P, double length,
              const NarrowPhaseOptions& opt, MidwayResult& res, NarrowPhaseStats& stats) {
  Vec3 x;
  double mu;
  {
    const SuperellipsoidPotential sa = stage_potential(A, 0.0), sb = stage_potential(B, 0.0);
    cold_start(PairPotential{sa, sb, P.rot, P.pos}, x, mu);
  }
  const MidwayOptions mo = midway_options(opt, length, contact_extent(A, B));
  bool ok = false;
  for (int k = 1; k <= opt.homotopy_stages; ++k) {
    const double t = static_cast<double>(k) / opt.homotopy_stages;
    const SuperellipsoidPotential sa = stage_potential(A, t), sb = stage_potential(B, t);
    ok = solve_midway(PairPotential{sa, sb, P.rot, P.pos}, x, mu, -1.0, length, mo, res);
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    x = res.x;
    mu = res.mu;
  }
  return ok && normals_oppose(res.at);
}

// The tangential Hessian of a support function at direction n (A's frame): the radii of
// curvature of the surface at the support point, |grad G| (P H P)^-1 in the tangent basis
// (t1, t2) of n, from differentiating grad G(s) = lambda n, G(s) = 0. [in] H, grad: Hessian
// and gradient of G at the support point (A's frame). False if the surface is flat there;
// [out] well_curved: curved by more than twice the flatness bound.
bool support_hessian(const Mat3& H, const Vec3& grad, const Vec3& t1, const Vec3& t2,
                     double length, Eigen::Matrix2d& W, bool& well_curved) {
  Eigen::Matrix2d M;
  M << t1.dot(H * t1), t1.dot(H * t2), t2.dot(H * t1), t2.dot(H * t2);
  // Flat at the support point (a face, a straight side: a tangential curvature below
  // kFlatCurvature / L, the midway solver's own criterion): the support point runs across the
  // flat for tilts below any tolerance and the common normal is ill-posed; the caller keeps
  // the midway point's result there.
  const double g = grad.norm();
  const double half_trace = 0.5 * M.trace();
  const double smallest = half_trace - std::sqrt(std::max(0.0, half_trace * half_trace - M.determinant()));
  const double bound = kFlatCurvature / length * g;
  if (!(smallest > bound)) return false;
  well_curved = smallest > 2.0 * bound;
  W = g * M.inverse();
  return true;
}

// Refines the contact normal of two curved surfaces from the midway normal to the common
// normal: the direction n* that makes the support-function overlap
//   D(n) = h_A(n) + h_B(-n) = n . (s_A(n) - s_B(-n))
// stationary on the unit sphere, where the two support points lie on one line along n*. By the
// envelope theorem dD/dx_B = -n* and dD/dtheta_B = -(s_B - x_B) x n*: a spring force k D n*
// through the support points is then the gradient of the elastic energy k D^2 / 2, and a
// collision with e = 1 returns the energy it took (the midway normal is off by O(D kappa) and
// leaks energy at curved contacts: an ellipsoid pair lost 0.2 % per impact).
// Newton on the sphere: g = P (s_A - s_B), Riemannian Hessian W_A + W_B - D I. Usually one or
// two steps from the midway normal, one from the last step's common normal. The result does
// not depend on the start (the same stationary point, the same flatness test), so a warm and a
// cold solve of one pose agree. [in] P, n0 (A's frame), length, max_iterations; [out] n, sa,
// sb (A's frame), D. False when a surface is flat at a support point or Newton does not
// settle: the caller then uses the midway result.
bool common_normal(const PairPotential& P, const Vec3& n0, double length, int max_iterations,
                   Vec3& n, Vec3& sa, Vec3& sb, double& D) {
  n = n0;
  bool well_curved = false;  // at the last iterate whose curvatures were taken
  double last_step = 0.0;    // its step, rad
  for (int it = 0; it <= max_iterations; ++it) {
    const Vec3 nb_body = P.rot.transpose() * n;
    sa = P.a.support(n);
    const Vec3 sb_body = P.b.support(-nb_body);
    sb = P.pos + P.rot * sb_body;
    const Vec3 d = sa - sb;
    D = n.dot(d);
    Vec3 t1, t2;
    tangent_basis(n, t1, t2);
    const Eigen::Vector2d g(t1.dot(d), t2.dot(d));
    // An iterate converged after a small step (below 1e-4 rad; from the last step's normal
    // typically 1e-6) from one curved by more than twice the flatness bound is accepted on its
    // support points alone: it cannot be flat (on the paper's cylinders the curvature at the
    // support point grows about linearly with the angle to a face's normal, 1.2 / L per rad,
    // and reaches the bound 0.04 rad from it: docs/contact.md), and its curvatures (two values
    // and Hessians, a quarter of a warm solve) would serve only a next step. Where the skipped
    // test would have passed, the result is the full test's to the bit (the poured fixed bed
    // is the same bed with and without the skip).
    if (it > 0 && well_curved && last_step <= 1e-4 && g.norm() <= 1e-9 * length) return true;
    Vec3 grad_a, grad_b_body;
    Mat3 Ha, Hb_body;
    P.a.value(sa, grad_a, Ha);
    P.b.value(sb_body, grad_b_body, Hb_body);
    const Mat3 Hb = P.rot * Hb_body * P.rot.transpose();
    Eigen::Matrix2d Wa, Wb;
    bool curved_a = false, curved_b = false;
    if (!support_hessian(Ha, grad_a, t1, t2, length, Wa, curved_a) ||
        !support_hessian(Hb, P.rot * grad_b_body, t1, t2, length, Wb, curved_b)) {
      return false;
    }
    well_curved = curved_a && curved_b;
    // Support points on one line along n to 1e-9 L: the torque arm is then exact to that.
    if (g.norm() <= 1e-9 * length) return true;
    if (it == max_iterations) return false;
    const Eigen::Matrix2d H = Wa + Wb - D * Eigen::Matrix2d::Identity();
    if (!(H.determinant() > 0.0) || !(H.trace() > 0.0)) return false;
    const Eigen::Vector2d step = -H.inverse() * g;
    last_step = step.norm();
    if (last_step > 0.1) return false;  // far from the start: not this contact's normal
    n = (n + step(0) * t1 + step(1) * t2).normalized();
  }
  return false;
}

// The tolerances a held contact keeps: the solver's own (m, rad), and the overlap below which
// a contact is too close to grazing to hold (m: ten times the solver's resolution there, the
// potentials' mismatch tolerance x L, within which a pair may come back either way).
struct HoldTolerances {
  double overlap, normal, grazing;
  bool enabled;  // hold_steps > 0: nothing is kept otherwise
};

// The curvatures a held contact's bounds take (1/m): `sum`, the largest of the two level
// surfaces' through the midway point added (K_A + K_B, M / |grad G_A|); `slide`, the largest of
// their harmonic combination K_A (K_A + K_B)^-1 K_B, the rate at which the normal turns as the
// two slide past each other (1 / (r_A + r_B) for two spheres, 0 for two straight sides crossed
// at right angles: the normal of the crossing does not turn as they slide along their axes).
struct HoldCurvatures {
  double sum = 0.0, slide = 0.0;
};

HoldCurvatures hold_curvatures(const TangentForm& fa, double slope_a, const TangentForm& fb,
                               double slope_b) {
  const double ia = 1.0 / slope_a, ib = 1.0 / slope_b;
  const double a11 = fa.m11 * ia, a12 = fa.m12 * ia, a22 = fa.m22 * ia;
  const double b11 = fb.m11 * ib, b12 = fb.m12 * ib, b22 = fb.m22 * ib;
  const double s11 = a11 + b11, s12 = a12 + b12, s22 = a22 + b22;
  auto largest = [](double m11, double m12, double m22) {
    const double mean = 0.5 * (m11 + m22), dif = 0.5 * (m11 - m22);
    return mean + std::sqrt(dif * dif + m12 * m12);
  };
  HoldCurvatures k;
  k.sum = largest(s11, s12, s22);
  const double det = s11 * s22 - s12 * s12;
  if (!(det > 0.0)) {
    k.slide = k.sum;
    return k;
  }
  // A S^-1 B with S^-1 = [s22, -s12; -s12, s11] / det, then its symmetric part.
  const double c11 = (a11 * s22 - a12 * s12) / det, c12 = (a12 * s11 - a11 * s12) / det;
  const double c21 = (a12 * s22 - a22 * s12) / det, c22 = (a22 * s11 - a12 * s12) / det;
  const double x11 = c11 * b11 + c12 * b12, x12 = c11 * b12 + c12 * b22;
  const double x21 = c21 * b11 + c22 * b12, x22 = c21 * b12 + c22 * b22;
  k.slide = std::max(0.0, largest(x11, 0.5 * (x12 + x21), x22));
  return k;
}

// Keeps a touching contact for the steps that may hold it (HeldContact): its point and normal
// (A's frame) in both bodies, its overlap, and how far its two material points may move past
// each other while the held contact stays within the solver's tolerances (docs/contact.md,
// "Held contacts"); k null: not holdable. Sliding by s turns the true normal by k.slide s,
// which the held one (turned with the bodies only) misses: s <= normal / k.slide. A common
// normal's overlap (stationary in the normal) errs by k.slide s^2 / 2 <= k.sum s^2 / 2: s^2 <=
// 2 overlap / k.sum; it follows the approach exactly. A midway point's overlap (midway = true),
// measured along the normal through a point that moves across it as the pair approaches,
// errs by about 1.4 depth k.sum per metre of slip or approach (measured in
// NarrowPhase.AHeldContactAgreesWithASolveWhileThePairBarelyMoves): both <= overlap /
// (2 depth k.sum midway), midway = 1. Where both surfaces are ray cast and meet the line at
// right angles (square_crossing below: two straight sides crossed, G a distance there), the overlap
// along the line is stationary in the line's place and the error is some 500 times smaller
// (0.0026 depth k.sum per metre, the worst of 254 crossed pins): midway = kSquareShare.
// Both ray casts meet their surfaces at right angles to within kSquareCrossing (the sum of the
// two slopes tan(phi) across the line, to which the overlap's change with the line's place is
// proportional): 1.8e-6 at most for 254 pins crossed side on side at 5-90 degrees, 0.03
// typical for curved partners.
constexpr double kSquareCrossing = 1e-4;
constexpr double kSquareShare = 0.01;
// ... and its point well determined: the conditions' smallest curvature at least this many
// times the flatness bound. Pins crossed at small angles, nearly parallel, come closer to it:
// their point runs along the axes as the pair turns, and with the looser bound their held
// normals were off a solve by up to 1.1e-5 rad in the settled bed (3.2e-6 with this margin).
constexpr double kSquareUnique = 10.0;
bool square_crossing(double cos_a, double cos_b) {
  const auto slope = [](double c) {
    return c > 0.0 ? std::sqrt(std::max(0.0, 1.0 - c * c)) / c : std::numeric_limits<double>::infinity();
  };
  return slope(cos_a) + slope(cos_b) <= kSquareCrossing;
}

// The held contact's point, normal and overlap from a solve (A's frame), its bounds as they were.
void place(const PairPotential& P, const Vec3& point, const Vec3& n, double overlap,
           HeldContact& h) {
  h.point_a = point;
  h.point_b = P.to_b(point);
  h.normal_a = n;
  h.normal_b = P.rot.transpose() * n;
  h.overlap = overlap;
  h.steps = 0;
}

void keep(const PairPotential& P, const Vec3& point, const Vec3& n, double overlap,
          const HoldCurvatures* k, double midway, const HoldTolerances& t, HeldContact& h) {
  place(P, point, n, overlap, h);
  if (!k || !(k->sum > 0.0) || !(overlap > t.grazing)) {
    h.slip2 = 0.0;
    return;
  }
  h.slip2 = 2.0 * t.overlap / k->sum;
  if (k->slide > 0.0) h.slip2 = std::min(h.slip2, (t.normal / k->slide) * (t.normal / k->slide));
  h.approach2 = std::numeric_limits<double>::max();
  if (midway > 0.0) {
    const double s = t.overlap / (2.0 * overlap * k->sum * midway);
    h.slip2 = std::min(h.slip2, s * s);
    h.approach2 = s * s;
  }
}

// The held contact in the pair's present pose, where it may be taken (docs/contact.md, "Held
// contacts"): the two bodies' copies of the normal within hold_tilt of each other, the slip of
// A's material point past B's within the curvature's bound, and still overlapping. The overlap
// changes by the approach of the two points along the normal (the gap's first variation), the
// normal is the bisector of the two copies, the point midway between the two.
bool take_held(const PairPotential& P, const Pose& pa, double tilt, HeldContact& h,
               ContactPoint& out) {
  const Vec3 nb = P.rot * h.normal_b;
  if ((h.normal_a - nb).squaredNorm() > tilt * tilt) return false;
  const Vec3 pb = P.pos + P.rot * h.point_b;
  const Vec3 n = (h.normal_a + nb).normalized();
  const Vec3 d = h.point_a - pb;
  const double approach = n.dot(d);
  if (approach * approach > h.approach2 || (d - approach * n).squaredNorm() > h.slip2) return false;
  const double overlap = h.overlap + approach;
  if (!(overlap > 0.0)) return false;
  ++h.steps;
  out.normal = pa.rotation * n;
  out.overlap = overlap;
  out.point = pa.position + pa.rotation * (0.5 * (h.point_a + pb));
  return true;
}

// The slab between the two support planes normal to n (A's frame, unit): the normal, minus
// the gap between the planes as the overlap (< 0: they leave a gap, and the pair is apart), and
// the slab's midpoint on the line through x along n.
void support_slab(const PairPotential& P, const Pose& pa, const Vec3& n, const Vec3& x,
                  ContactPoint& out) {
  const double ha = P.a.support_value(n), hb = P.b.support_value(-(P.rot.transpose() * n));
  const double np = n.dot(P.pos);
  out.normal = pa.rotation * n;
  out.overlap = ha + hb - np;
  out.point = pa.position + pa.rotation * (x + (0.5 * (ha - hb + np) - n.dot(x)) * n);
}

// Writes the contact from the midway point x (A's frame) with its evaluation e and returns the
// status (touching: x is inside both). H (may be null): Hessians near x, for the ray casts and
// to weigh the warm start.
//
// The overlap along the midway normal n through x is the sum of two depths, one per particle.
// Where the particle is curved at the contact (its support point s(n) lies on, or within
// 0.1 L of, the line through x along n), its depth is the distance from x to its support
// plane n . y = h(n): exact at the deepest point, stationary in n. A ray cast along n to its
// surface would land beside the deepest point (the midway point of homothetic level sets sits
// off the line through the deepest points) and come up short by up to ~1 % at overlaps of 2 %
// of the size. Where it is flat (a face, or a straight side: the support point jumps across
// the flat for a tilt of n as small as the solver's tolerance), the plane would move by that
// jump times the tilt, and the ray cast, exact to second order in the tilt, is used instead.
// The contact point is midway through the overlap: beside the deepest point of a curved
// particle (an edge on a face touches at the edge), on the line through x between two flats.
// docs/contact.md, "Overlap".
ContactStatus finish(const PairPotential& P, const Pose& pa, const Vec3& x, double mu, double kappa,
                     const PairEval& e, const PairHessians* H, bool touching, double length,
                     double ray_tol, const HoldTolerances& hold, WarmStart& warm,
                     ContactPoint& out) {
  const Vec3 n = contact_normal(e, P.pos);
  warm.hold.slip2 = 0.0;
  warm.kappa = kappa;
  warm.x_body_a = x;
  warm.x_body_b = P.to_b(x);
  warm.mu = mu;
  warm.valid = true;
  const Vec3 nb_body = P.rot.transpose() * n;
  out.normal = pa.rotation * n;
  if (!touching) {
    // The two support planes normal to n and the gap between them; n kept to show the pair
    // apart at the next steps without a solve while they still leave a gap.
    support_slab(P, pa, n, x, out);
    warm.n_body_a = n;
    warm.normal_valid = false;
    warm.apart_valid = out.overlap < 0.0 ? 1 : 0;
    return ContactStatus::Separated;
  }
  warm.apart_valid = 0;
  Vec3 t1, t2;
  tangent_basis(n, t1, t2);
  // The Hessians projected on the tangent plane: from H where the solver left them, otherwise
  // from each potential's own (B's in its body frame, with t1, t2 turned there: cheaper than
  // turning its Hessian into A's frame).
  Mat3 ha, hb;
  TangentForm fa, fb;
  if (H) {
    fa = tangent_form(H->a, t1, t2);
    fb = tangent_form(H->b, t1, t2);
  } else {
    P.a.hessian(e.cache_a, ha);
    P.b.hessian(e.cache_b, hb);
    fa = tangent_form(ha, t1, t2);
    fb = tangent_form(hb, P.rot.transpose() * t1, P.rot.transpose() * t2);
  }
  const Curvatures ka = curvatures(fa, e.na);
  const Curvatures kb = curvatures(fb, e.nb);
  // The curvature of the midway conditions here (M = H_A + mu^2 H_B over |grad G_A|, as the
  // solver's acceptance test takes it), for the next step's warm start: the solver itself
  // takes it only where its test needs it.
  const double m2 = mu * mu;
  const Curvatures km = curvatures(TangentForm{fa.m11 + m2 * fb.m11, fa.m12 + m2 * fb.m12,
                                               fa.m22 + m2 * fb.m22}, e.na);
  warm.kappa = km.smallest;
  // The slip a held contact may take (docs/contact.md, "Held contacts"); flat (the point not
  // unique: the conditions' smallest curvature below the flatness bound): never held. Both
  // surfaces curved: held (the point is the common normal's, unique however flat M is).
  const bool unique = km.smallest * length >= kFlatCurvature;
  // A contact point moves with the more sharply curved surface: for two spheres it follows B
  // by r_A / (r_A + r_B) = kappa_B / (kappa_A + kappa_B) when B slides on A.
  if (ka.mean + kb.mean > 0.0) {
    warm.follow_b = std::clamp(kb.mean / (ka.mean + kb.mean), 0.0, 1.0);
  }
  // Flat: the level surface through x has a tangential curvature below 0.05 / L in some
  // direction (a face, a straight side), or its support point lies more than 0.1 L off the
  // line (it has jumped along a flat). The support point is computed for curved ones only.
  const double reach = 0.1 * length, flat_curvature = kFlatCurvature / length;
  Vec3 sa = Vec3::Zero(), sb = Vec3::Zero();  // support points from x, A's frame
  bool flat_a = ka.smallest < flat_curvature;
  bool flat_b = kb.smallest < flat_curvature;
  double ta = 0.0, tb = 0.0;
  if (!flat_a) {
    sa = P.a.support(n) - x;
    ta = n.dot(sa);
    flat_a = (sa - ta * n).norm() > reach;
  }
  if (!flat_b) {
    sb = P.pos + P.rot * P.b.support(-nb_body) - x;
    tb = -n.dot(sb);
    flat_b = (sb + tb * n).norm() > reach;
  }
  double cos_a = 0.0, cos_b = 0.0;  // how squarely the surfaces meet the ray casts
  if (flat_a) {
    const double ca = std::max(0.0, H ? n.dot(H->a * n) : n.dot(ha * n));
    ta = ray_to_surface(P.a, x, n, e.ga, e.grad_a.dot(n), ca, ray_tol, &cos_a);
  }
  if (flat_b) {
    const double cb = std::max(0.0, H ? n.dot(H->b * n) : nb_body.dot(hb * nb_body));
    tb = ray_to_surface(P.b, warm.x_body_b, -nb_body, e.gb, -e.grad_b.dot(n), cb, ray_tol, &cos_b);
  }
  out.overlap = ta + tb;
  if (!flat_a && !flat_b) {
    // Both curved: the common normal, its overlap and the midpoint of its support points. (On
    // a face or a straight side the support point runs across the flat for tilts of the normal
    // below any tolerance, the common-normal problem is ill-posed there, and the midway
    // point's ray casts stay: docs/contact.md.)
    Vec3 n_star, s_a, s_b;
    double D = 0.0;
    if (common_normal(P, n, length, 4, n_star, s_a, s_b, D) && D > 0.0) {
      const Vec3 point = 0.5 * (s_a + s_b);
      out.normal = pa.rotation * n_star;
      out.overlap = D;
      out.point = pa.position + pa.rotation * point;
      warm.n_body_a = n_star;
      warm.normal_valid = true;
      if (hold.enabled) {
        const HoldCurvatures hk = hold_curvatures(fa, e.na, fb, e.nb);
        keep(P, point, n_star, D, &hk, 0.0, hold, warm.hold);
      }
      return ContactStatus::Touching;
    }
  }
  warm.normal_valid = false;
  Vec3 point;
  if (!flat_a && !flat_b) {
    point = x + 0.5 * (sa + sb);
  } else if (!flat_a) {
    point = x + sa - (0.5 * out.overlap) * n;
  } else if (!flat_b) {
    point = x + sb + (0.5 * out.overlap) * n;
  } else {
    point = x + (0.5 * (ta - tb)) * n;
  }
  out.point = pa.position + pa.rotation * point;
  if (hold.enabled && unique) {
    const HoldCurvatures hk = hold_curvatures(fa, e.na, fb, e.nb);
    const bool square = flat_a && flat_b && square_crossing(cos_a, cos_b) &&
                        km.smallest * length >= kSquareUnique * kFlatCurvature;
    keep(P, point, n, out.overlap, &hk, square ? kSquareShare : 1.0, hold, warm.hold);
  }
  return ContactStatus::Touching;
}

ContactStatus finish(const PairPotential& P, const Pose& pa, const MidwayResult& res, bool touching,
                     double length, double ray_tol, const HoldTolerances& hold, WarmStart& warm,
                     ContactPoint& out) {
  return finish(P, pa, res.x, res.mu, res.kappa, res.at, res.hessians ? &res.hess : nullptr,
                touching, length, ray_tol, hold, warm, out);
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

std::string describe(const NarrowPhaseStats& s) {
  if (s.calls == 0) return "contact solver: no calls";
  const double c = static_cast<double>(s.calls);
  auto pct = [c](std::uint64_t k) { return 100.0 * static_cast<double>(k) / c; };
  // The calls that went to the midway solve (the rest took the closed form, a held contact or
  // the last common normal); `iterations` counts theirs, every start and stage.
  const std::uint64_t solves = s.calls - s.analytic - s.held - s.apart - s.common_normal_warm;
  return fmt::format(
      "contact solver: {} calls, {:.1f} % touching; answered by the closed form {:.1f} %, "
      "held {:.1f} %, apart along the last separating direction {:.1f} %, the last common "
      "normal {:.1f} %, warm midway {:.1f} %, cold midway "
      "{:.1f} %, homotopy {:.2f} %, fallback {:.3f} % ({} undecided); {:.2f} Newton iterations "
      "per call that went to the midway solve",
      s.calls, pct(s.touching), pct(s.analytic), pct(s.held), pct(s.apart),
      pct(s.common_normal_warm),
      pct(s.converged_warm), pct(s.converged_cold), pct(s.homotopy), pct(s.fallback), s.failures,
      solves > 0 ? static_cast<double>(s.iterations) / static_cast<double>(solves) : 0.0);
}

void see_from_the_other_side(WarmStart& w, const Mat3& R_first, const Mat3& R_second) {
  std::swap(w.x_body_a, w.x_body_b);
  w.follow_b = 1.0 - w.follow_b;
  if (w.mu != 0.0) {
    w.mu = 1.0 / w.mu;
  } else {
    w.valid = false;
  }
  w.n_body_a = -(R_first.transpose() * (R_second * w.n_body_a));
  std::swap(w.hold.point_a, w.hold.point_b);
  const Vec3 normal_a = w.hold.normal_a;
  w.hold.normal_a = -w.hold.normal_b;
  w.hold.normal_b = -normal_a;
}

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
  const HoldTolerances hold_tol{opt.overlap_tolerance * length, opt.tolerance,
                                10.0 * opt.tolerance * length, opt.hold_steps > 0};

  // A contact held from the last solve (docs/contact.md, "Held contacts").
  if (warm.hold.slip2 > 0.0 && opt.hold_steps > 0 &&
      warm.hold.steps < static_cast<std::uint32_t>(opt.hold_steps) &&
      take_held(P, pa, opt.hold_tilt, warm.hold, out)) {
    ++stats.held;
    ++stats.touching;
    return ContactStatus::Touching;
  }

  // Apart at the last solve: still apart if the support planes normal to the direction that
  // showed it leave a gap (any direction with a gap proves it: a separating axis). The gap is
  // a lower bound on the distance, as the engine's clearance needs.
  if (warm.apart_valid == 1) {
    support_slab(P, pa, warm.n_body_a, warm.x_body_a, out);
    if (out.overlap < 0.0) {
      ++stats.apart;
      warm.hold.slip2 = 0.0;  // apart: nothing to hold (whatever an old checkpoint's byte said)
      return ContactStatus::Separated;
    }
    warm.apart_valid = 0;
  }

  // A persisting contact: the common normal from the last one (two unknowns instead of the
  // midway point's four). D(n) < 0 for any n proves the pair apart (a separating axis).
  if (warm.normal_valid) {
    Vec3 n, s_a, s_b;
    double D = 0.0;
    if (common_normal(P, warm.n_body_a, length, 3, n, s_a, s_b, D)) {
      ++stats.common_normal_warm;
      warm.n_body_a = n;
      const Vec3 point = 0.5 * (s_a + s_b);
      out.normal = pa.rotation * n;
      out.overlap = D;
      out.point = pa.position + pa.rotation * point;
      if (D > 0.0) {
        ++stats.touching;
        // Curved on both sides: held with the bounds of the solve that found it.
        if (warm.hold.slip2 > 0.0) place(P, point, n, D, warm.hold);
        if (!(D > hold_tol.grazing)) warm.hold.slip2 = 0.0;
        return ContactStatus::Touching;
      }
      warm.hold.slip2 = 0.0;
      return ContactStatus::Separated;
    }
    warm.normal_valid = false;
  }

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
    const bool touching = std::max(res.at.ga, res.at.gb) < 0.0;
    if (touching) ++stats.touching;
    const ContactStatus st = finish(P, pa, res, touching, length, ray_tol, hold_tol, warm, out);
    // Flat by the curvature finish() took at the contact (the solver takes its own only where
    // its acceptance test needs it).
    if (touching ? warm.kappa * length < kFlatCurvature : res.flat) ++stats.flat;
    if (warm.normal_valid) ++stats.common_normal;
    return st;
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
  // min max(G_A, G_B) < 0: a point inside both, touching; > 0: apart; bracketed around 0 to
  // within the tolerance: grazing, reported as apart. Otherwise the method ran out of
  // iterations: count a failure and take the support-function depth's sign as the estimate.
  PairEval e;
  P.evaluate(mm.x, e);
  bool touching = mm.upper < 0.0;
  if (!touching && !(mm.lower > 0.0) && !mm.bracketed) {
    ++stats.failures;
    ContactPoint probe;
    WarmStart scratch;
    finish(P, pa, mm.x, 1.0, -1.0, e, nullptr, false, length, ray_tol, hold_tol, scratch, probe);
    touching = probe.overlap > 0.0;
  }
  if (touching) {
    ++stats.fallback_contact;
    ++stats.touching;
  }
  // Polish: Newton from the fallback's point gives the midway normal; keep it if it agrees.
  const double gna = e.na, gnb = e.nb;
  const double mu_f = gna > 0.0 && gnb > 0.0 ? std::sqrt(gna / gnb) : 1.0;
  if (solve_midway(P, mm.x, mu_f, -1.0, length, mo, res) && normals_oppose(res.at) &&
      ((std::max(res.at.ga, res.at.gb) < 0.0) == touching)) {
    stats.iterations += static_cast<std::uint64_t>(res.iterations);
    return finish(P, pa, res, touching, length, ray_tol, hold_tol, warm, out);
  }
  return finish(P, pa, mm.x, mu_f, -1.0, e, nullptr, touching, length, ray_tol, hold_tol, warm,
                out);
}

}  // namespace bedsim::dem
