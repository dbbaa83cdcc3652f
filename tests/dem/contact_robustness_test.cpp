// Robustness of the narrow phase: 1e5 random poses of blocky cylinders (s1 = 20 and 40,
// aspect ratios 1 to 10, pairs of equal and of different shapes) with overlaps and gaps up to
// 5 % of the minor semi-axis, each checked against an independent certificate of the truth,
// then moved by one DEM step and solved again from the warm start.
//
// Construction: random orientations, a random unit normal n, and B placed so that A's and
// B's surface points with normals n and -n (support points) are a distance delta apart along
// n: x_B = s_A(n) - s_B(-n) - delta n. Then
//   delta < 0: the plane between the two support points separates the particles: Separated;
//   delta > 0: the point midway between the two support points is inside both (checked here
//              with the inequality F < 1 written out): Touching; n is a stationary direction
//              of the support-function depth, so the penetration depth is delta.
// Poses: BEDSIM_SWEEP_POSES (default 1e5: ~1.2 s in Release, ~5 s under the sanitizers).
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "contact/narrow_phase.hpp"
#include "test_geometry.hpp"

namespace bedsim::dem {
namespace {

using testref::rotation;

double frac(std::uint64_t count, std::uint64_t total) {
  return static_cast<double>(count) / static_cast<double>(total);
}

int sweep_poses() {
  if (const char* env = std::getenv("BEDSIM_SWEEP_POSES")) return std::max(100, std::atoi(env));
  return 100000;
}

bool inside(const ShapeParams& p, const Pose& pose, const Vec3& x, double slack) {
  const Vec3 y = pose.rotation.transpose() * (x - pose.position);
  return testref::inside_outside(y, p.a, p.b, p.c, p.s1, p.s2) < 1.0 + slack;
}

struct PairCase {
  ShapeParams a, b;
};

TEST(NarrowPhaseRobustness, RandomPosesHaveNoSilentFailures) {
  const std::vector<PairCase> cases = {
      {{1e-3, 1e-3, 3e-3, 20, 2}, {1e-3, 1e-3, 3e-3, 20, 2}},          // the paper's cylinders
      {{1e-3, 1e-3, 3e-3, 40, 2}, {1e-3, 1e-3, 3e-3, 40, 2}},          // blunter edges
      {{1e-3, 1e-3, 1e-3, 20, 2}, {1e-3, 1e-3, 1e-3, 20, 2}},          // aspect ratio 1
      {{1e-3, 1e-3, 10e-3, 20, 2}, {1e-3, 1e-3, 10e-3, 20, 2}},        // aspect ratio 10
      {{0.5e-3, 0.5e-3, 3e-3, 40, 2}, {0.5e-3, 0.5e-3, 3e-3, 40, 2}},  // aspect 6, s1 = 40
      {{1e-3, 1e-3, 3e-3, 20, 2}, {1e-3, 1e-3, 3e-3, 40, 2}},          // mixed pairs
      {{1e-3, 1e-3, 3e-3, 20, 2}, {1e-3, 1e-3, 10e-3, 20, 2}},
      {{1e-3, 1e-3, 1e-3, 20, 2}, {0.5e-3, 0.5e-3, 3e-3, 40, 2}},
  };
  const int poses = sweep_poses();
  const int per_case = poses / static_cast<int>(cases.size());
  std::mt19937_64 rng(20250101);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  NarrowPhaseStats cold, warm;
  int silent = 0, wrong_certificate = 0, touching = 0, outside_point = 0, beyond_bound = 0;
  double worst_depth = 0.0, worst_normal = 0.0;
  for (const PairCase& pc : cases) {
    const Shape A(pc.a), B(pc.b);
    const double L = std::min({pc.a.a, pc.a.b, pc.a.c, pc.b.a, pc.b.b, pc.b.c});
    const double s1 = std::max(pc.a.s1, pc.b.s1);
    const double reach = std::max(A.bounding_radius(), B.bounding_radius()) / L;
    NarrowPhaseStats case_cold;
    double case_depth = 0.0;
    for (int k = 0; k < per_case; ++k) {
      const Mat3 Ra = rotation(Vec3(N(rng), N(rng), N(rng)), 3.2 * U(rng));
      const Mat3 Rb = rotation(Vec3(N(rng), N(rng), N(rng)), 3.2 * U(rng));
      const Vec3 n = Vec3(N(rng), N(rng), N(rng)).normalized();
      double delta = 0.05 * L * U(rng);
      delta = std::copysign(std::max(std::fabs(delta), 1e-9), delta);
      const Vec3 sa = Ra * A.support(Ra.transpose() * n);
      const Vec3 sb = Rb * B.support(Rb.transpose() * -n);
      const Pose pa{Vec3::Zero(), Ra}, pb{sa - sb - delta * n, Rb};
      // The certificate: for delta > 0 a point inside both.
      if (delta > 0.0) {
        const Vec3 mid = sa - 0.5 * delta * n;
        if (!inside(pc.a, pa, mid, 0.0) || !inside(pc.b, pb, mid, 0.0)) ++wrong_certificate;
      }
      WarmStart w;
      ContactPoint cp;
      const ContactStatus s = particle_particle(A, pa, B, pb, w, cp, case_cold);
      const bool expect_touching = delta > 0.0;
      if ((s == ContactStatus::Touching) != expect_touching) ++silent;
      if (s == ContactStatus::Touching && expect_touching) {
        ++touching;
        // Independent bounds: the point inside both, the overlap no more than the support
        // planes along the solver's own normal allow, and close to the depth delta. The
        // midway normal (of homothetic level sets through the midway point) differs from the
        // depth's normal by O(s1 delta / L) at sharp edges, more for long particles, which
        // makes the two overlaps differ by up to 0.02-0.03 s1 (r/L) delta^2 / L (measured,
        // r the larger bounding radius); the bound is 0.05 s1 (r/L) delta^2 / L + 2e-11 m.
        if (!inside(pc.a, pa, cp.point, 1e-9) || !inside(pc.b, pb, cp.point, 1e-9)) {
          ++outside_point;
        }
        const Vec3 m = cp.normal;
        const double planes = A.support_value(Ra.transpose() * m) +
                              B.support_value(Rb.transpose() * -m) - pb.position.dot(m);
        const double bound = 0.05 * s1 * reach * delta * delta / L + 2e-11;
        if (cp.overlap > planes + 1e-15 || std::fabs(cp.overlap - delta) > bound) ++beyond_bound;
        const double coef = std::fabs(cp.overlap - delta) / (s1 * reach * delta * delta / L);
        case_depth = std::max(case_depth, coef);
        worst_depth = std::max(worst_depth, coef);
        worst_normal = std::max(worst_normal, (m - n).norm() / (s1 * reach * delta / L));
      }
      // One DEM step later (1 um, 1e-4 rad each), from the warm start.
      const Vec3 t1 = 1e-6 * Vec3(N(rng), N(rng), N(rng)).normalized();
      const Vec3 t2 = 1e-6 * Vec3(N(rng), N(rng), N(rng)).normalized();
      const Pose qa{pa.position + t1, rotation(Vec3(N(rng), N(rng), N(rng)), 1e-4) * Ra};
      const Pose qb{pb.position + t2, rotation(Vec3(N(rng), N(rng), N(rng)), 1e-4) * Rb};
      particle_particle(A, qa, B, qb, w, cp, warm);
    }
    std::printf(
        "%.1fx%.1fx%.1f s1=%g vs %.1fx%.1fx%.1f s1=%g: cold Newton %.4f, homotopy %.4f, "
        "fallback %.5f, failures %lu; %.2f Newton iterations per cold call; |overlap - delta| <= "
        "%.3f s1 (r/L) "
        "delta^2/L\n",
        pc.a.a * 1e3, pc.a.b * 1e3, pc.a.c * 1e3, pc.a.s1, pc.b.a * 1e3, pc.b.b * 1e3, pc.b.c * 1e3,
        pc.b.s1, frac(case_cold.converged_cold, case_cold.calls),
        frac(case_cold.homotopy, case_cold.calls), frac(case_cold.fallback, case_cold.calls),
        case_cold.failures, frac(case_cold.iterations, case_cold.calls), case_depth);
    cold.add(case_cold);
  }
  const double calls = static_cast<double>(cold.calls);
  std::printf(
      "sweep: %lu poses, %d touching; cold: Newton %.5f, homotopy %.5f, fallback %.6f "
      "(%lu), failures %lu; warm: converged from the warm start %.5f, fallback %lu; "
      "|overlap - delta| <= %.3f s1 (r/L) delta^2/L, |n - n_delta| <= %.3f s1 (r/L) delta/L\n",
      cold.calls, touching, frac(cold.converged_cold, cold.calls), frac(cold.homotopy, cold.calls),
      frac(cold.fallback, cold.calls), cold.fallback, cold.failures,
      frac(warm.converged_warm + warm.common_normal_warm + warm.apart, warm.calls), warm.fallback, worst_depth,
      worst_normal);
  EXPECT_EQ(wrong_certificate, 0) << "the construction itself failed";
  EXPECT_EQ(silent, 0) << "Touching/Separated disagrees with the certificate";
  EXPECT_EQ(outside_point, 0) << "contact point outside a particle";
  EXPECT_EQ(beyond_bound, 0) << "overlap beyond its bounds";
  EXPECT_EQ(cold.failures + warm.failures, 0u);
  EXPECT_LE(cold.fallback, static_cast<std::uint64_t>(2e-3 * calls));
  EXPECT_LE(cold.homotopy, static_cast<std::uint64_t>(2e-2 * calls));
  // From the warm start: a Newton solve, the last common normal, or (the apart poses) the last
  // separating direction.
  EXPECT_GE(warm.converged_warm + warm.common_normal_warm + warm.apart,
            static_cast<std::uint64_t>(0.99 * static_cast<double>(warm.calls)));
  EXPECT_GT(touching, poses / 3);
}

}  // namespace
}  // namespace bedsim::dem
