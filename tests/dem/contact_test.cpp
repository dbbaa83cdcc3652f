// Particle-particle narrow phase (dem-server/contact/narrow_phase) on configurations whose
// overlap, normal and contact point are known in closed form, its invariances, the warm
// start, the homotopy and the fallback; and the oriented-box filter (contact/obb).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "contact/midway_newton.hpp"
#include "contact/narrow_phase.hpp"
#include "contact/obb.hpp"
#include "test_geometry.hpp"

namespace bedsim::dem {
namespace {

using testref::kPi;
using testref::rotation;

const ShapeParams kCylinder{1e-3, 1e-3, 3e-3, 20.0, 2.0};  // the paper's particle
// Where the solver stops (NarrowPhaseOptions defaults): the normals agree to 1e-6 and the
// overlap it could still gain is below 1e-8 L (1e-11 m for L = 1 mm); two solves of the same
// contact (swapped, moved) agree to twice that.
constexpr double kNormalTol = 2e-6;
constexpr double kOverlapTol = 2e-11;  // m

struct Result {
  ContactStatus status = ContactStatus::Separated;
  ContactPoint cp;
  NarrowPhaseStats stats;
};

Result solve(const Shape& A, const Pose& pa, const Shape& B, const Pose& pb,
             const NarrowPhaseOptions& opt = {}, WarmStart* warm = nullptr) {
  Result r;
  WarmStart local;
  WarmStart& w = warm ? *warm : local;
  r.status = particle_particle(A, pa, B, pb, w, r.cp, r.stats, opt);
  return r;
}

Pose at(const Vec3& x, const Mat3& R = Mat3::Identity()) {
  return Pose{x, R};
}

// A random pose of the pair whose support points for the normals n and -n (n random) are d
// apart along n: overlapping by d (d > 0) or separated by -d. The sweep's construction.
std::pair<Pose, Pose> kissing_pose(const Shape& A, const Shape& B, double d, std::mt19937_64& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  const Mat3 Ra = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
  const Mat3 Rb = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
  const Vec3 n = Vec3(N(rng), N(rng), N(rng)).normalized();
  const Vec3 xb = Ra * A.support(Ra.transpose() * n) - Rb * B.support(Rb.transpose() * -n) - d * n;
  return {at(Vec3::Zero(), Ra), at(xb, Rb)};
}

TEST(NarrowPhase, SpheresThroughTheGeneralSolverMatchTheClosedForm) {
  // Super-ellipsoid spheres (s1 = s2 = 2, a = b = c) of radii 1 and 1.7 mm at random
  // relative positions with overlaps 1e-7 to 1e-4 m, solved by the midway-point Newton
  // (analytic path off): overlap r_A + r_B - d, normal (x_B - x_A)/d, point midway between the
  // two surface points, all to relative 1e-9 (the point relative to the radius).
  const double ra = 1e-3, rb = 1.7e-3;
  const Shape A(ShapeParams{ra, ra, ra, 2.0, 2.0}), B(ShapeParams{rb, rb, rb, 2.0, 2.0});
  NarrowPhaseOptions general;
  general.analytic_spheres = false;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(-7.0, -4.0);
  for (int k = 0; k < 200; ++k) {
    const Vec3 u = Vec3(N(rng), N(rng), N(rng)).normalized();
    const double overlap = std::pow(10.0, U(rng));
    const Vec3 xa(N(rng) * 1e-3, N(rng) * 1e-3, N(rng) * 1e-3);
    const Pose pa = at(xa, rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng)));
    const Pose pb = at(xa + (ra + rb - overlap) * u, rotation(Vec3(N(rng), N(rng), N(rng)), 3.0));
    const Vec3 point = 0.5 * ((xa + ra * u) + (pb.position - rb * u));
    for (bool analytic : {false, true}) {
      const Result r = solve(A, pa, B, pb, analytic ? NarrowPhaseOptions{} : general);
      ASSERT_EQ(r.status, ContactStatus::Touching);
      EXPECT_NEAR(r.cp.overlap / overlap, 1.0, 1e-9);
      EXPECT_LT((r.cp.normal - u).norm(), 1e-9);
      EXPECT_LT((r.cp.point - point).norm(), 1e-9 * ra);
      EXPECT_EQ(r.stats.analytic, analytic ? 1u : 0u);
    }
  }
}

TEST(NarrowPhase, SpheresFromAPerturbedWarmStartConvergeToTheClosedForm) {
  // The same spheres with the warm start moved 0.1 mm off the midway point: Newton must walk
  // back (normal to the 1e-6 tolerance, overlap to relative 1e-9) and count a warm success.
  const double r = 1e-3;
  const Shape S(ShapeParams{r, r, r, 2.0, 2.0});
  NarrowPhaseOptions general;
  general.analytic_spheres = false;
  const Vec3 u = Vec3(1.0, 2.0, -0.5).normalized();
  const double overlap = 2e-5;
  const Pose pa = at(Vec3::Zero()), pb = at((2.0 * r - overlap) * u);
  WarmStart warm;
  warm.valid = true;
  warm.x_body_a = (r - 0.5 * overlap) * u + Vec3(1e-4, -0.5e-4, 0.3e-4);
  warm.x_body_b = warm.x_body_a - pb.position;
  warm.mu = 1.3;
  const Result res = solve(S, pa, S, pb, general, &warm);
  ASSERT_EQ(res.status, ContactStatus::Touching);
  EXPECT_EQ(res.stats.converged_warm, 1u);
  EXPECT_NEAR(res.cp.overlap / overlap, 1.0, 1e-9);
  EXPECT_LT((res.cp.normal - u).norm(), 2e-6);
}

// The paper's cylinder A at the origin, axis z; B placed so that the overlap is known.
struct Known {
  const char* name;
  Pose b;
  Vec3 normal;  // from A into B
  Vec3 point;
};

std::vector<Known> known_configurations(double d) {
  const double a = kCylinder.a, c = kCylinder.c;
  const Mat3 axis_x = rotation(Vec3::UnitY(), 0.5 * kPi);  // B's axis along x
  const Mat3 axis_y = rotation(Vec3::UnitX(), 0.5 * kPi);  // B's axis along y
  return {
      // End faces on the common axis: the flat faces overlap by d.
      {"coaxial end to end", at(Vec3(0, 0, 2 * c - d)), Vec3::UnitZ(), Vec3(0, 0, c - 0.5 * d)},
      // Parallel axes, sides touching along a line (B shifted along the axis: the point is
      // anywhere on the common segment; normal and overlap are exact).
      {"parallel side by side", at(Vec3(2 * a - d, 0, 0)), Vec3::UnitX(), Vec3(a - 0.5 * d, 0, 0)},
      // Axes crossed at right angles, sides touching at a point.
      {"crossed", at(Vec3(2 * a - d, 0, 0), axis_y), Vec3::UnitX(), Vec3(a - 0.5 * d, 0, 0)},
      // B's end face on A's side (T).
      {"T, end on side", at(Vec3(a + c - d, 0, 0), axis_x), Vec3::UnitX(), Vec3(a - 0.5 * d, 0, 0)},
      // A's end face on B's side, B's axis along y above A.
      {"T, side on end", at(Vec3(0, 0, c + a - d), axis_y), Vec3::UnitZ(), Vec3(0, 0, c - 0.5 * d)},
  };
}

TEST(NarrowPhase, CylinderPairsWithKnownOverlaps) {
  // Coaxial end to end, parallel side by side, crossed, and the two T's, for overlaps
  // 1e-7 to 5e-5 m (1e-4 to 5 % of the minor semi-axis): the overlap along the common axis is
  // exactly d, the normal the common axis, the point midway in the overlap (relative 1e-9;
  // the point of the line contact is not unique and is checked only across the line).
  const Shape cyl(kCylinder);
  for (double d : {1e-7, 1e-6, 1e-5, 5e-5}) {
    for (const Known& k : known_configurations(d)) {
      SCOPED_TRACE(testing::Message() << k.name << ", d = " << d);
      const Result r = solve(cyl, at(Vec3::Zero()), cyl, k.b);
      ASSERT_EQ(r.status, ContactStatus::Touching);
      EXPECT_NEAR(r.cp.overlap / d, 1.0, 1e-9);
      EXPECT_LT((r.cp.normal - k.normal).norm(), 1e-9);
      EXPECT_LT(std::fabs((r.cp.point - k.point).dot(k.normal)), 1e-9 * d + 1e-15);
      EXPECT_EQ(r.stats.fallback, 0u);
    }
  }
}

TEST(NarrowPhase, EdgeOnFaceOverlapIsTheDepthOfTheLowestRimPoint) {
  // B tilted by 0.3-1.2 rad, its lowest rim point (from the support map) pushed d below A's
  // top face z = c near the face's centre, where the face is flat to 1e-20 m: the overlap is
  // d, the normal +z, the point d/2 above the rim point, to the solver's tolerances (overlap
  // 1e-11 m, normal 2e-6, point 2e-6 of the 0.1-2 mm lever of the tilt).
  const Shape cyl(kCylinder);
  for (double tilt : {0.3, 0.7, 1.2}) {
    for (double d : {1e-6, 2e-5}) {
      const Mat3 R = rotation(Vec3(1.0, 0.4, 0.0), tilt);
      const Vec3 low = R * cyl.support(R.transpose() * Vec3(0, 0, -1));
      const Vec3 target(0.1e-3, -0.2e-3, kCylinder.c - d);  // where the rim point goes
      const Result r = solve(cyl, at(Vec3::Zero()), cyl, at(target - low, R));
      SCOPED_TRACE(testing::Message() << "tilt " << tilt << ", d " << d);
      ASSERT_EQ(r.status, ContactStatus::Touching);
      EXPECT_NEAR(r.cp.overlap, d, kOverlapTol);
      EXPECT_LT((r.cp.normal - Vec3::UnitZ()).norm(), kNormalTol);
      EXPECT_LT((r.cp.point - (target + Vec3(0, 0, 0.5 * d))).norm(), kNormalTol * 2e-3);
    }
  }
}

TEST(NarrowPhase, RigidMotionOfThePairLeavesTheContactUnchanged) {
  // Each known configuration, and 50 random touching ones, under 20 random rigid motions of
  // the pair: the same overlap, the normal moved with the pair (solver tolerances) and the
  // point moved with it along the normal (1e-9 of the size); across the normal the point of
  // a face or line contact is not unique, so it is only required to lie inside both
  // particles (the super-ellipsoid inequality F < 1 + 1e-9, written out here).
  const Shape cyl(kCylinder);
  const ShapeParams& p = kCylinder;
  std::mt19937_64 rng(2);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<std::pair<Pose, Pose>> pairs;
  for (const Known& k : known_configurations(1e-5)) pairs.emplace_back(at(Vec3::Zero()), k.b);
  for (int i = 0; i < 50; ++i) pairs.push_back(kissing_pose(cyl, cyl, 2e-5, rng));
  auto inside = [&](const Pose& q, const Vec3& x) {
    return testref::inside_outside(q.rotation.transpose() * (x - q.position), p.a, p.b, p.c, p.s1,
                                   p.s2) < 1.0 + 1e-9;
  };
  for (const auto& [pa, pb] : pairs) {
    const Result ref = solve(cyl, pa, cyl, pb);
    ASSERT_EQ(ref.status, ContactStatus::Touching);
    for (int m = 0; m < 20; ++m) {
      const Mat3 Q = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
      const Vec3 t(N(rng) * 0.1, N(rng) * 0.1, N(rng) * 0.1);
      const Pose qa = at(Q * pa.position + t, Q * pa.rotation);
      const Pose qb = at(Q * pb.position + t, Q * pb.rotation);
      const Result r = solve(cyl, qa, cyl, qb);
      ASSERT_EQ(r.status, ContactStatus::Touching);
      EXPECT_NEAR(r.cp.overlap, ref.cp.overlap, kOverlapTol);
      EXPECT_LT((r.cp.normal - Q * ref.cp.normal).norm(), kNormalTol);
      EXPECT_NEAR((r.cp.point - (Q * ref.cp.point + t)).dot(r.cp.normal), 0.0, 1e-9 * p.c);
      EXPECT_TRUE(inside(qa, r.cp.point) && inside(qb, r.cp.point));
    }
  }
}

TEST(NarrowPhase, SwappingTheParticlesFlipsTheNormal) {
  // A cylinder and an ellipsoid in 100 random touching poses, solved as (A, B) and (B, A):
  // the same overlap and point, opposite normals (to the solver's tolerances).
  const Shape cyl(kCylinder), ell(ShapeParams{0.8e-3, 1.2e-3, 2e-3, 2.0, 2.0});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    const auto [pa, pb] = kissing_pose(cyl, ell, 1e-5, rng);
    const Result ab = solve(cyl, pa, ell, pb);
    const Result ba = solve(ell, pb, cyl, pa);
    ASSERT_EQ(ab.status, ContactStatus::Touching);
    ASSERT_EQ(ba.status, ContactStatus::Touching);
    EXPECT_NEAR(ab.cp.overlap, ba.cp.overlap, kOverlapTol);
    EXPECT_LT((ab.cp.normal + ba.cp.normal).norm(), kNormalTol);
    EXPECT_LT((ab.cp.point - ba.cp.point).norm(), kNormalTol * 2.0 * kCylinder.c);
  }
}

TEST(NarrowPhase, SeparatedPairsAreSeparatedWithTheGap) {
  // The known configurations pulled apart by a gap g = 1e-6 to 1e-4 m: Separated, and the
  // first-order gap estimate -overlap within 1 % of g (exact for the flat ones).
  const Shape cyl(kCylinder);
  for (double g : {1e-6, 1e-5, 1e-4}) {
    for (const Known& k : known_configurations(-g)) {
      SCOPED_TRACE(testing::Message() << k.name << ", gap " << g);
      const Result r = solve(cyl, at(Vec3::Zero()), cyl, k.b);
      EXPECT_EQ(r.status, ContactStatus::Separated);
      EXPECT_NEAR(-r.cp.overlap / g, 1.0, 1e-2);
      EXPECT_LT((r.cp.normal - k.normal).norm(), 1e-6);
    }
  }
}

TEST(NarrowPhase, IsDeterministic) {
  // Bit-identical results for the same inputs, cold and warm (replay tests depend on it).
  const Shape cyl(kCylinder);
  const Pose pa = at(Vec3(1e-4, 2e-4, 3e-4), rotation(Vec3(1, 2, 3), 0.7));
  const Pose pb = at(Vec3(1.1e-3, 1.5e-3, 2.9e-3), rotation(Vec3(-1, 0.5, 2), 1.9));
  WarmStart w1, w2;
  const Result r1 = solve(cyl, pa, cyl, pb, {}, &w1), r2 = solve(cyl, pa, cyl, pb, {}, &w2);
  EXPECT_EQ(r1.status, r2.status);
  EXPECT_EQ(r1.cp.overlap, r2.cp.overlap);
  EXPECT_EQ(r1.cp.normal, r2.cp.normal);
  EXPECT_EQ(r1.cp.point, r2.cp.point);
  EXPECT_EQ(w1.x_body_a, w2.x_body_a);
  const Pose pb2 = at(pb.position + Vec3(1e-6, 0, 0), pb.rotation);
  const Result s1 = solve(cyl, pa, cyl, pb2, {}, &w1), s2 = solve(cyl, pa, cyl, pb2, {}, &w2);
  EXPECT_EQ(s1.cp.overlap, s2.cp.overlap);
  EXPECT_EQ(s1.cp.point, s2.cp.point);
}

TEST(NarrowPhase, WarmStartFollowsAPersistingContact) {
  // Two cylinders rolling over each other for 2000 DEM steps (relative motion 1 um and
  // 1e-3 rad per step): every warm solve converges from the warm start and agrees with a cold
  // solve of the same pose (overlap relative 1e-6, normal 1e-5).
  const Shape cyl(kCylinder);
  WarmStart warm;
  NarrowPhaseStats total;
  int touching = 0;
  for (int step = 0; step < 2000; ++step) {
    const double t = 1e-3 * step;
    const Mat3 Rb = rotation(Vec3(0.3, 1.0, 0.2), 0.5 + t) * rotation(Vec3::UnitX(), 0.5 * kPi);
    const Vec3 n(std::cos(0.2 * t), std::sin(0.2 * t), 0.1 * std::sin(t));
    const Vec3 nn = n.normalized();
    const Vec3 pb = cyl.support(nn) - Rb * cyl.support(Rb.transpose() * -nn) -
                    (1e-5 + 5e-6 * std::sin(3.0 * t)) * nn;
    ContactPoint cp;
    NarrowPhaseStats st;
    const ContactStatus s = particle_particle(cyl, at(Vec3::Zero()), cyl, at(pb, Rb), warm, cp, st);
    total.add(st);
    ASSERT_EQ(s, ContactStatus::Touching);
    ++touching;
    const Result cold = solve(cyl, at(Vec3::Zero()), cyl, at(pb, Rb));
    EXPECT_NEAR(cp.overlap / cold.cp.overlap, 1.0, 1e-6);
    EXPECT_LT((cp.normal - cold.cp.normal).norm(), 1e-5);
  }
  // From the warm start: the midway point, or the common normal of the last step.
  EXPECT_EQ(total.converged_warm + total.common_normal_warm, total.calls - 1);
  EXPECT_EQ(total.fallback, 0u);
  std::printf("persisting contact: %.2f Newton iterations per warm step\n",
              static_cast<double>(total.iterations) / touching);
}

TEST(NarrowPhase, AnApartPairIsShownApartWithoutASolveUntilItTouches) {
  // Cylinder pairs apart by g = 1e-6 to 1e-4 m along a random direction n, B brought towards A
  // along n by g / 30 a step (and turned a little) until they overlap: at every step the warm call's status is a cold
  // solve's (pairs within 1e-9 m of grazing may come back either way), the steps that take
  // the last separating direction are most of the apart ones, and the gap such a step reports
  // is a lower bound on the distance: B moved by 0.99 of it towards A, along the reported
  // normal or along n, is still apart by a cold solve. When they first
  // touch, overlap and normal are the cold solve's to the solver's tolerances.
  const Shape cyl(kCylinder);
  std::mt19937_64 rng(20261224);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  constexpr double kGrazing = 1e-9;  // m
  std::uint64_t apart_calls = 0, shown_apart = 0, touching_calls = 0;
  for (int i = 0; i < 60; ++i) {
    const double gap = std::pow(10.0, -6.0 + 2.0 * U(rng));
    // kissing_pose's construction, keeping its direction n: B goes along -n.
    const Mat3 Ra = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
    const Mat3 Rb = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
    const Vec3 n = Vec3(N(rng), N(rng), N(rng)).normalized();
    const Pose pa = at(Vec3::Zero(), Ra);
    Pose pb = at(Ra * cyl.support(Ra.transpose() * n) - Rb * cyl.support(Rb.transpose() * -n) + gap * n, Rb);
    const Vec3 towards = -n;
    const double stride = gap / 30.0;
    // Turned about its centre by an angle that moves its surface by a fifth of the stride.
    const Mat3 turn = rotation(Vec3(N(rng), N(rng), N(rng)), 0.2 * stride / cyl.bounding_radius());
    WarmStart warm;
    for (int step = 0; step < 100; ++step) {
      SCOPED_TRACE(testing::Message() << "pair " << i << ", gap " << gap << ", step " << step);
      NarrowPhaseStats st;
      ContactPoint cp;
      const ContactStatus status = particle_particle(cyl, pa, cyl, pb, warm, cp, st);
      const Result ref = solve(cyl, pa, cyl, pb);
      if (std::abs(ref.cp.overlap) > kGrazing) {
        ASSERT_EQ(status, ref.status);
      }
      if (status == ContactStatus::Separated) {
        ++apart_calls;
        EXPECT_LT(cp.overlap, 0.0);
        if (st.apart == 1) {
          ++shown_apart;
          const double g = -cp.overlap;
          for (const Vec3& dir : {Vec3(-cp.normal), towards}) {
            const Result nearer = solve(cyl, pa, cyl, at(pb.position + 0.99 * g * dir, pb.rotation));
            EXPECT_TRUE(nearer.status == ContactStatus::Separated || nearer.cp.overlap < kGrazing)
                << "moved by 0.99 of the reported gap " << g << ": overlap " << nearer.cp.overlap;
          }
        }
      } else {
        // The first touching call starts from the warm start the apart steps left: it agrees
        // with a cold solve (the steps after it are a persisting contact, tested above).
        ++touching_calls;
        EXPECT_EQ(st.apart, 0u);
        EXPECT_NEAR(cp.overlap, ref.cp.overlap, kOverlapTol);
        EXPECT_LT((cp.normal - ref.cp.normal).norm(), kNormalTol);
        break;
      }
      pb.position += stride * towards;
      pb.rotation = turn * pb.rotation;
    }
  }
  // Every pair came to touch. The first call of each is a solve, and so is each after the pair
  // has come nearer than the last direction shows: most of the others take that direction.
  EXPECT_EQ(touching_calls, 60u);
  EXPECT_GT(static_cast<double>(shown_apart), 0.5 * static_cast<double>(apart_calls));
  std::printf("apart calls %llu, shown apart along the last separating direction %llu, touching %llu\n",
              static_cast<unsigned long long>(apart_calls),
              static_cast<unsigned long long>(shown_apart),
              static_cast<unsigned long long>(touching_calls));
}

TEST(NarrowPhase, TheLogLineGivesEachWayOfAnsweringAsAShareOfTheCalls) {
  EXPECT_EQ(describe(NarrowPhaseStats{}), "contact solver: no calls");
  NarrowPhaseStats s;
  s.calls = 1000;
  s.touching = 600;
  s.held = 250;
  s.apart = 300;
  s.common_normal_warm = 50;
  s.converged_warm = 380;
  s.converged_cold = 20;
  s.iterations = 600;  // over the 400 calls that went to the midway solve
  const std::string line = describe(s);
  for (const char* part : {"1000 calls", "60.0 % touching", "held 25.0 %",
                           "last separating direction 30.0 %", "common normal 5.0 %",
                           "warm midway 38.0 %", "cold midway 2.0 %", "1.50 Newton iterations"}) {
    EXPECT_NE(line.find(part), std::string::npos) << part << " not in: " << line;
  }
}

TEST(NarrowPhase, AHeldContactAgreesWithASolveWhileThePairBarelyMoves) {
  // Held contacts (docs/contact.md): 200 random touching poses of the paper's cylinders, 100
  // pins lying across each other and the known configurations, each then moved 16 steps by
  // small random rigid motions of B (per step: a turn about the contact, a slip and an
  // approach, each a twentieth of the hold's bound; the approach at most 2e-9 m). Where the
  // contact is held (no solve), it must agree with a cold solve of the same pose: the overlap
  // to the solver's own tolerance (kOverlapTol: 2e-11 m), the normal to half the tilt bound
  // plus the solver's (the slip's share) and kNormalTol (two solves' agreement), the point to
  // twice the slip bound plus the tilt over the flatness bound's curvature. Flat-on-flat contacts (the point not unique) are never held; a
  // pose turned past the tilt bound, slid past the slip bound or brought closer than the
  // approach bound from the pose the contact was kept in is solved. (With steps of a sixth of
  // the bounds instead, the worst overlap difference was 2.8e-12 m.)
  const Shape cyl(kCylinder);
  const NarrowPhaseOptions opt;
  const double L = kCylinder.a;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<std::pair<Pose, Pose>> pairs;
  for (const Known& k : known_configurations(1e-5)) pairs.emplace_back(at(Vec3::Zero()), k.b);
  for (int i = 0; i < 200; ++i) pairs.push_back(kissing_pose(cyl, cyl, 1e-6 + 2e-5 * std::abs(N(rng)), rng));
  // Pins lying across each other, side on side (the settled beds' commonest contact: each side
  // straight along its axis, a midway point with ray casts), crossed at 5 to 90 degrees, off
  // their centres, slightly tilted, overlapping by 1e-7 to 3e-5 m.
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    const Mat3 lying = rotation(Vec3::UnitY(), 0.5 * kPi);
    const double phi = (5.0 + 85.0 * U(rng)) * kPi / 180.0;
    const Mat3 Ra = rotation(Vec3(N(rng), N(rng), N(rng)), 0.01 * N(rng)) * lying;
    const Mat3 Rb = rotation(Vec3(N(rng), N(rng), N(rng)), 0.01 * N(rng)) *
                    rotation(Vec3::UnitZ(), phi) * lying;
    const double d = std::pow(10.0, -7.0 + 2.5 * U(rng));
    // Crossing off both centres, then lowered onto A along z until the overlap is d (the
    // cold solver's overlap, or minus its gap, two corrections).
    Vec3 xb = (kCylinder.c * (U(rng) - 0.5)) * (Ra * Vec3::UnitZ()) +
              (kCylinder.c * (U(rng) - 0.5)) * (Rb * Vec3::UnitZ()) + Vec3(0.0, 0.0, 2.0 * kCylinder.a);
    for (int k = 0; k < 3; ++k) xb.z() -= d - solve(cyl, at(Vec3::Zero(), Ra), cyl, at(xb, Rb)).cp.overlap;
    pairs.emplace_back(at(Vec3::Zero(), Ra), at(xb, Rb));
  }
  int holdable = 0, flat = 0, evaluations = 0, midway = 0, at_bound = 0;
  std::uint64_t held = 0;
  double worst_overlap = 0.0, worst_normal = 0.0, worst_at_bound = 0.0;
  for (const auto& [pa, pb0] : pairs) {
    WarmStart warm;
    NarrowPhaseStats st;
    ContactPoint cp;
    ASSERT_EQ(particle_particle(cyl, pa, cyl, pb0, warm, cp, st, opt), ContactStatus::Touching);
    if (warm.hold.slip2 == 0.0) {
      // Not holdable: the same pose again is solved, not held.
      ++flat;
      particle_particle(cyl, pa, cyl, pb0, warm, cp, st, opt);
      EXPECT_EQ(st.held, 0u);
      continue;
    }
    ++holdable;
    if (!warm.normal_valid) ++midway;
    const double slip = std::sqrt(warm.hold.slip2);
    const double approach = std::min(2e-9, std::sqrt(warm.hold.approach2) / 20.0);
    const WarmStart start = warm;
    Pose pb = pb0;
    for (int step = 0; step < 16; ++step) {
      const Vec3 axis(N(rng), N(rng), N(rng));
      const Mat3 turn = rotation(axis, opt.hold_tilt / 20.0);
      const Vec3 tangent = cp.normal.cross(Vec3(N(rng), N(rng), N(rng))).normalized();
      // B turns about the contact point and slides along the tangent, and approaches.
      pb.rotation = turn * pb.rotation;
      pb.position = cp.point + turn * (pb.position - cp.point) + (slip / 20.0) * tangent +
                    approach * N(rng) * cp.normal;
      NarrowPhaseStats s;
      ContactPoint c;
      const ContactStatus status = particle_particle(cyl, pa, cyl, pb, warm, c, s, opt);
      const Result ref = solve(cyl, pa, cyl, pb);
      ++evaluations;
      if (s.held == 0) continue;
      ++held;
      ASSERT_EQ(status, ContactStatus::Touching);
      ASSERT_EQ(ref.status, ContactStatus::Touching);
      const double err = std::abs(c.overlap - ref.cp.overlap);
      worst_overlap = std::max(worst_overlap, err);
      EXPECT_LT(err, kOverlapTol) << "overlap " << ref.cp.overlap << " at step " << step;
      worst_normal = std::max(worst_normal, (c.normal - ref.cp.normal).norm());
      EXPECT_LT((c.normal - ref.cp.normal).norm(), 0.5 * opt.hold_tilt + opt.tolerance + kNormalTol);
      EXPECT_LT((c.point - ref.cp.point).norm(),
                2.0 * slip + opt.hold_tilt / (kFlatCurvature / L) + kNormalTol * kCylinder.c);
    }
    // At the bounds: slid by just under the slip bound (or brought closer by just under the
    // approach bound, at most 2e-8 m) from the pose the contact was kept in, in one step, the
    // contact is held and its overlap still within the solver's tolerance of a cold solve.
    for (int k = 0; k < 2; ++k) {
      WarmStart w = start;
      Pose q = pb0;
      if (k == 0) {
        q.position += 0.999 * slip * cp.normal.cross(Vec3(N(rng), N(rng), N(rng))).normalized();
      } else {
        q.position -= std::min(2e-8, 0.999 * std::sqrt(start.hold.approach2)) * cp.normal;
      }
      NarrowPhaseStats s;
      ContactPoint c;
      particle_particle(cyl, pa, cyl, q, w, c, s, opt);
      if (s.held == 0) continue;  // (a slip also turns the normal: the tilt may refuse it)
      ++at_bound;
      const double err = std::abs(c.overlap - solve(cyl, pa, cyl, q).cp.overlap);
      worst_at_bound = std::max(worst_at_bound, err);
      EXPECT_LT(err, kOverlapTol) << (k == 0 ? "slid" : "approached") << " to the bound";
    }
    // Past the bounds: turned by twice the tilt bound, or slid by twice the slip bound, from
    // the pose the contact was kept in, the next call solves.
    for (int k = 0; k < 3; ++k) {
      if (k == 2 && !(warm.hold.approach2 < 1.0)) continue;
      WarmStart w = start;
      Pose q = pb0;
      if (k == 0) {
        const Mat3 turn = rotation(cp.normal.cross(Vec3(N(rng), N(rng), N(rng))), 2.0 * opt.hold_tilt);
        q.rotation = turn * q.rotation;
        q.position = cp.point + turn * (q.position - cp.point);
      } else if (k == 1) {
        q.position += 2.0 * slip * cp.normal.cross(Vec3(N(rng), N(rng), N(rng))).normalized();
      } else {
        q.position -= 2.0 * std::sqrt(start.hold.approach2) * cp.normal;
      }
      NarrowPhaseStats s;
      ContactPoint c;
      particle_particle(cyl, pa, cyl, q, w, c, s, opt);
      EXPECT_EQ(s.held, 0u) << (k == 0 ? "turned" : k == 1 ? "slid" : "approached") << " past the bound";
    }
  }
  std::printf("held contacts: %d of %zu poses holdable (%d flat, %d midway points), %llu of %d "
              "steps held, worst overlap difference %.3g m, normal %.3g rad; at the bounds %d "
              "held, worst overlap difference %.3g m\n",
              holdable, pairs.size(), flat, midway, static_cast<unsigned long long>(held),
              evaluations, worst_overlap, worst_normal, at_bound, worst_at_bound);
  // The hold must take most steps of the holdable poses (the motion is a tenth of its bounds).
  EXPECT_GT(held, static_cast<std::uint64_t>(evaluations) / 2);
  EXPECT_GT(holdable, static_cast<int>(pairs.size()) / 2);
  EXPECT_GT(midway, 50);
  EXPECT_GT(at_bound, holdable / 2);
  // Off: solved at every step.
  NarrowPhaseOptions off;
  off.hold_steps = 0;
  WarmStart w;
  NarrowPhaseStats s;
  ContactPoint c;
  for (int k = 0; k < 3; ++k) particle_particle(cyl, pairs[20].first, cyl, pairs[20].second, w, c, s, off);
  EXPECT_EQ(s.held, 0u);
}

TEST(NarrowPhase, AWarmStartSeenFromTheOtherSideHoldsTheSameContact) {
  // The spatial sort trades a pair's members (see_from_the_other_side): the turned warm start
  // must continue the same contact from B's side. 50 pins lying across each other, solved as
  // (A, B); B then moved within the hold's bounds; (A, B) with the warm start and (B, A) with
  // the turned one both hold (no solve) and agree: the same overlap and point, opposite
  // normals, to rounding (1e-12 relative).
  const Shape cyl(kCylinder);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const Mat3 lying = rotation(Vec3::UnitY(), 0.5 * kPi);
  int held_both = 0;
  for (int i = 0; i < 50; ++i) {
    const Mat3 Ra = rotation(Vec3(N(rng), N(rng), N(rng)), 0.01 * N(rng)) * lying;
    const Mat3 Rb = rotation(Vec3(N(rng), N(rng), N(rng)), 0.01 * N(rng)) *
                    rotation(Vec3::UnitZ(), (10.0 + 80.0 * U(rng)) * kPi / 180.0) * lying;
    Vec3 xb(0.0, 0.0, 2.0 * kCylinder.a);
    for (int k = 0; k < 3; ++k) xb.z() -= 1e-6 - solve(cyl, at(Vec3::Zero(), Ra), cyl, at(xb, Rb)).cp.overlap;
    const Pose pa = at(Vec3::Zero(), Ra);
    WarmStart warm;
    NarrowPhaseStats st;
    ContactPoint cp;
    ASSERT_EQ(particle_particle(cyl, pa, cyl, at(xb, Rb), warm, cp, st), ContactStatus::Touching);
    if (warm.hold.slip2 == 0.0) continue;  // flat or grazing: not held
    WarmStart turned = warm;
    see_from_the_other_side(turned, Rb, Ra);
    const Pose pb = at(xb + 0.1 * std::sqrt(warm.hold.slip2) * Vec3(1.0, 0.0, 0.0), Rb);
    NarrowPhaseStats s_ab, s_ba;
    ContactPoint ab, ba;
    particle_particle(cyl, pa, cyl, pb, warm, ab, s_ab);
    particle_particle(cyl, pb, cyl, pa, turned, ba, s_ba);
    EXPECT_EQ(s_ab.held, s_ba.held);
    if (s_ab.held == 1 && s_ba.held == 1) ++held_both;
    EXPECT_NEAR(ba.overlap, ab.overlap, 1e-12 * ab.overlap);
    EXPECT_LT((ba.normal + ab.normal).norm(), 1e-12);
    EXPECT_LT((ba.point - ab.point).norm(), 1e-12 * kCylinder.c);
  }
  std::printf("seen from the other side: %d of 50 held from both sides\n", held_both);
  EXPECT_GT(held_both, 30);
}

TEST(NarrowPhase, FallbackAgreesWithNewton) {
  // With Newton and the homotopy disabled (0 iterations, 0 stages) every call goes to the
  // ellipsoid-method fallback: on 100 random touching and 100 separated poses it must give
  // the same status as Newton, the overlap within 1e-3 of it (its point is the minimiser of
  // max(G_A, G_B) to 1e-12 L, the ray casts then measure), and count itself in the stats.
  const Shape cyl(kCylinder);
  NarrowPhaseOptions only_fallback;
  only_fallback.max_iterations = 0;
  only_fallback.homotopy_stages = 0;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(-5e-5, 5e-5);
  NarrowPhaseStats fb_stats;
  int touching = 0;
  for (int i = 0; i < 200; ++i) {
    const double d = i % 2 ? 1e-6 + std::fabs(U(rng)) : -1e-6 - std::fabs(U(rng));
    const auto [pa, pb] = kissing_pose(cyl, cyl, d, rng);
    const Result newton = solve(cyl, pa, cyl, pb);
    ContactPoint cp;
    WarmStart w;
    const ContactStatus s = particle_particle(cyl, pa, cyl, pb, w, cp, fb_stats, only_fallback);
    ASSERT_EQ(s, newton.status) << "pose " << i;
    EXPECT_EQ(s, d > 0 ? ContactStatus::Touching : ContactStatus::Separated);
    if (s == ContactStatus::Touching) {
      ++touching;
      EXPECT_NEAR(cp.overlap / newton.cp.overlap, 1.0, 1e-3);
    }
  }
  EXPECT_EQ(fb_stats.fallback, 200u);
  EXPECT_EQ(fb_stats.fallback_contact, static_cast<std::uint64_t>(touching));
  EXPECT_EQ(fb_stats.failures, 0u);
  std::printf("fallback: %.0f ellipsoid-method iterations per call\n",
              static_cast<double>(fb_stats.fallback_iterations) / 200.0);
}

TEST(NarrowPhase, HomotopyRescuesMostFailedColdStarts) {
  // Random touching poses of elongated s1 = 40 cylinders (c/a = 6), whose cold starts fail
  // most often (about 0.5 %), until 20 have failed: the homotopy from the equal-volume spheres
  // resolves at least half of them, the fallback the rest, and every answer agrees with the
  // fallback's independent one (overlap within 1e-3).
  const Shape cyl(ShapeParams{0.5e-3, 0.5e-3, 3e-3, 40.0, 2.0});
  NarrowPhaseOptions only_fallback;
  only_fallback.max_iterations = 0;
  only_fallback.homotopy_stages = 0;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  int found = 0, rescued = 0, tried = 0;
  while (found < 20 && tried < 200000) {
    ++tried;
    const auto [pa, pb] = kissing_pose(cyl, cyl, 2e-5, rng);
    const Result r = solve(cyl, pa, cyl, pb);
    if (r.stats.homotopy == 0) continue;
    ++found;
    rescued += r.stats.fallback == 0 ? 1 : 0;
    ASSERT_EQ(r.status, ContactStatus::Touching);
    const Result fb = solve(cyl, pa, cyl, pb, only_fallback);
    EXPECT_NEAR(r.cp.overlap / fb.cp.overlap, 1.0, 1e-3);
  }
  std::printf("homotopy: %d cold-start failures in %d poses, %d resolved by the homotopy\n", found,
              tried, rescued);
  EXPECT_EQ(found, 20);
  EXPECT_GE(2 * rescued, found);
}

// Reference separating-axis test from the boxes' vertices: project all 8 corners of each box
// on each of the 15 axes and compare the intervals (no closed-form radii).
bool boxes_overlap_by_vertices(const Vec3& ha, const Pose& pa, const Vec3& hb, const Pose& pb,
                               double margin) {
  auto corners = [](const Vec3& h, const Pose& p, double m) {
    std::vector<Vec3> v;
    v.reserve(8);
    for (int i = 0; i < 8; ++i) {
      const Vec3 s(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
      v.emplace_back(p.position + p.rotation * (s.cwiseProduct(h + Vec3::Constant(m))));
    }
    return v;
  };
  const std::vector<Vec3> va = corners(ha, pa, margin), vb = corners(hb, pb, margin);
  std::vector<Vec3> axes;
  axes.reserve(15);
  for (int i = 0; i < 3; ++i) axes.emplace_back(pa.rotation.col(i));
  for (int j = 0; j < 3; ++j) axes.emplace_back(pb.rotation.col(j));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Vec3 c = pa.rotation.col(i).cross(pb.rotation.col(j));
      if (c.norm() > 1e-9) axes.emplace_back(c.normalized());
    }
  }
  for (const Vec3& L : axes) {
    double a0 = INFINITY, a1 = -INFINITY, b0 = INFINITY, b1 = -INFINITY;
    for (const Vec3& v : va) a0 = std::min(a0, L.dot(v)), a1 = std::max(a1, L.dot(v));
    for (const Vec3& v : vb) b0 = std::min(b0, L.dot(v)), b1 = std::max(b1, L.dot(v));
    if (a1 < b0 - 1e-15 || b1 < a0 - 1e-15) return false;
  }
  return true;
}

TEST(ObbOverlap, NeverMissesAnOverlapAndAgreesWithTheVertexTest) {
  // 20000 random box pairs within reach of each other (half extents 0.2-3 mm, margin 0 or
  // 0.1 mm): whenever a point of a 7 x 7 x 7 grid inside box A lies inside box B, the test
  // must report an overlap (no false negatives, ever); and it agrees with the separating-axis
  // test done on projected vertices except within 1e-12 m of touching.
  std::mt19937_64 rng(6);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.2e-3, 3e-3), V(0.0, 1.0);
  int sampled_hits = 0, overlaps = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 ha(U(rng), U(rng), U(rng)), hb(U(rng), U(rng), U(rng));
    const double margin = k % 4 == 0 ? 1e-4 : 0.0;
    const double reach = ha.norm() + hb.norm() + 2.0 * std::sqrt(3.0) * margin;
    const Pose pa = at(Vec3(N(rng), N(rng), N(rng)) * 1e-3,
                       rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng)));
    const Pose pb = at(pa.position + Vec3(N(rng), N(rng), N(rng)).normalized() * reach * V(rng),
                       rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng)));
    std::uint8_t axis = static_cast<std::uint8_t>(k % 15);
    const bool hit = obb_overlap(ha, pa, hb, pb, axis, margin);
    overlaps += hit;
    EXPECT_LT(axis, 15);
    // Sampled reference: grid points of A (inflated) inside B (inflated).
    bool found = false;
    const Vec3 ea = ha + Vec3::Constant(margin), eb = hb + Vec3::Constant(margin);
    for (int i = 0; i < 7 && !found; ++i) {
      for (int j = 0; j < 7 && !found; ++j) {
        for (int l = 0; l < 7 && !found; ++l) {
          const Vec3 s(-1.0 + i / 3.0, -1.0 + j / 3.0, -1.0 + l / 3.0);
          const Vec3 x = pa.position + pa.rotation * s.cwiseProduct(ea);
          const Vec3 y = pb.rotation.transpose() * (x - pb.position);
          found = (y.cwiseAbs() - eb).maxCoeff() <= 0.0;
        }
      }
    }
    if (found) {
      ++sampled_hits;
      EXPECT_TRUE(hit) << "false negative at pair " << k;
    }
    EXPECT_EQ(hit, boxes_overlap_by_vertices(ha, pa, hb, pb, margin)) << "pair " << k;
  }
  std::printf("obb: %d of 20000 overlap, %d found by sampling\n", overlaps, sampled_hits);
  EXPECT_GT(sampled_hits, 1000);
}

TEST(ObbOverlap, MarginClosesAGapAndTheCachedAxisSeparates) {
  // Two aligned boxes 0.2 mm apart along x: separated with margin 0 (and the cached axis is
  // then x, which separates them), overlapping with margin 0.1 mm (each box grows by it).
  const Vec3 h(1e-3, 1e-3, 3e-3);
  const Pose pa = at(Vec3::Zero()), pb = at(Vec3(2.2e-3, 0.3e-3, 0.0));
  std::uint8_t axis = 7;
  double gap = -1.0;
  EXPECT_FALSE(obb_overlap(h, pa, h, pb, axis, 0.0, &gap));
  EXPECT_EQ(axis, 0);
  EXPECT_NEAR(gap, 0.2e-3, 1e-14);  // less the 1e-12 guard on |R| times the half extents
  EXPECT_FALSE(obb_overlap(h, pa, h, pb, axis, 0.099e-3));
  EXPECT_TRUE(obb_overlap(h, pa, h, pb, axis, 0.101e-3));
}


TEST(ObbOverlap, GapIsTheSlabAlongTheSeparatingAxis) {
  // For 20000 random separated pairs the reported gap equals the gap between the boxes'
  // projected vertex intervals on the (normalised) axis the test names (relative 1e-9, less the
  // test's round-off guard), and it
  // never exceeds the distance between any corner of one box and any point of the other's
  // sampled surface: it is a lower bound on the distance (what the engine's clearance needs).
  std::mt19937_64 rng(9);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.2e-3, 3e-3), V(0.0, 1.5);
  int separated = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 ha(U(rng), U(rng), U(rng)), hb(U(rng), U(rng), U(rng));
    const double reach = ha.norm() + hb.norm();
    const Pose pa = at(Vec3(N(rng), N(rng), N(rng)) * 1e-3,
                       rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng)));
    const Pose pb = at(pa.position + Vec3(N(rng), N(rng), N(rng)).normalized() * reach * V(rng),
                       rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng)));
    std::uint8_t axis = static_cast<std::uint8_t>(k % 15);
    double gap = -1.0;
    if (obb_overlap(ha, pa, hb, pb, axis, 0.0, &gap)) continue;
    ++separated;
    Vec3 L;
    double L0 = 1.0;  // the test's axis length (sin of the edge angle)
    if (axis < 3) {
      L = pa.rotation.col(axis);
    } else if (axis < 6) {
      L = pb.rotation.col(axis - 3);
    } else {
      L = pa.rotation.col((axis - 6) / 3).cross(pb.rotation.col((axis - 6) % 3));
      L0 = L.norm();
      if (L0 < 1e-6) {
        EXPECT_GE(gap, 0.0);
        continue;
      }
      L.normalize();
    }
    double a0 = INFINITY, a1 = -INFINITY, b0 = INFINITY, b1 = -INFINITY;
    std::vector<Vec3> vb;
    for (int c = 0; c < 8; ++c) {
      const Vec3 s(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1);
      const Vec3 x = pa.position + pa.rotation * s.cwiseProduct(ha);
      const Vec3 y = pb.position + pb.rotation * s.cwiseProduct(hb);
      a0 = std::min(a0, L.dot(x)), a1 = std::max(a1, L.dot(x));
      b0 = std::min(b0, L.dot(y)), b1 = std::max(b1, L.dot(y));
    }
    const double slab = std::max(b0 - a1, a0 - b1);
    ASSERT_GT(gap, 0.0) << "pair " << k;
    // Equal but for the test's 1e-12 guard on |R| (times the half extents, over the axis length):
    // never above the slab.
    EXPECT_LE(gap, slab * (1.0 + 1e-12)) << "pair " << k << ", axis " << int(axis);
    EXPECT_GE(gap, slab * (1.0 - 1e-9) - 2e-14 / L0) << "pair " << k << ", axis " << int(axis);
    // Lower bound: no point of B's sampled faces is closer than the gap to a corner of A.
    for (int c = 0; c < 8; ++c) {
      const Vec3 s(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1);
      const Vec3 x = pa.position + pa.rotation * s.cwiseProduct(ha);
      for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 5; ++j) {
          for (int f = 0; f < 6; ++f) {
            Vec3 u(-1.0 + i / 2.0, -1.0 + j / 2.0, f % 2 ? 1.0 : -1.0);
            std::swap(u[2], u[f / 2]);
            const Vec3 y = pb.position + pb.rotation * u.cwiseProduct(hb);
            EXPECT_LE(gap, (x - y).norm() * (1.0 + 1e-12)) << "pair " << k;
          }
        }
      }
    }
  }
  std::printf("obb gaps: %d of 20000 pairs separated\n", separated);
  EXPECT_GT(separated, 5000);
}

}  // namespace
}  // namespace bedsim::dem
