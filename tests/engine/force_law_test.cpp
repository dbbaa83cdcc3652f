// Linear spring-dashpot law: restitution, friction cone, tangential spring rotation.
#include "contact/force_law.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace bedsim::dem {
namespace {

// The fixed bed's law (MODEL.md 7.1: k_n = 7000 N/m, k_t = 2000 N/m, friction 0.3) with
// restitution e.
ContactLaw fixed_bed_law(double e) {
  ContactLaw law;
  law.k_n = 7000.0;
  law.k_t = 2000.0;
  law.restitution = e;
  law.friction = 0.3;
  law.derive();
  return law;
}

// Scenario: two point masses collide head on under the law, integrated with velocity Verlet
// (the damping sees the half-step velocity, as in the engine). The rebound speed over the
// approach speed tends to e as the step shrinks (zeta(e) makes e exact for the continuous
// oscillator); the discrete error is first order in dt, largest for strong damping.
double rebound_ratio(double e, int steps_per_contact) {
  const ContactLaw law = fixed_bed_law(e);
  const double m = 1.46e-4, m_eff = 0.5 * m;
  const double t_contact = M_PI / std::sqrt(law.k_n / m_eff);
  const double dt = t_contact / steps_per_contact;
  double xa = 0.0, xb = 0.0011, va = 0.5, vb = -0.5;  // centres 1 mm apart when touching
  const double contact_distance = 0.001;
  auto force_on_b = [&]() {
    const double delta = contact_distance - (xb - xa);
    if (delta <= 0.0) return 0.0;
    Vec3 xi = Vec3::Zero();
    double fn = 0.0;
    return spring_dashpot(law, m_eff, Vec3::UnitX(), delta, Vec3(vb - va, 0, 0), dt, xi, fn).x();
  };
  double f = force_on_b();
  for (int s = 0; s < 100 * steps_per_contact; ++s) {
    va -= 0.5 * dt * f / m;
    vb += 0.5 * dt * f / m;
    xa += dt * va;
    xb += dt * vb;
    f = force_on_b();
    va -= 0.5 * dt * f / m;
    vb += 0.5 * dt * f / m;
  }
  return (vb - va) / 1.0;
}

TEST(ForceLaw, HeadOnCollisionRestitution) {
  EXPECT_NEAR(rebound_ratio(1.0, 20), 1.0, 1e-3);
  EXPECT_NEAR(rebound_ratio(0.9, 20), 0.9, 0.02 * 0.9);
  EXPECT_NEAR(rebound_ratio(0.9, 40), 0.9, 0.01 * 0.9);
  // First-order convergence for strong damping: halving dt halves the error.
  const double err40 = std::abs(rebound_ratio(0.5, 40) - 0.5);
  const double err80 = std::abs(rebound_ratio(0.5, 80) - 0.5);
  EXPECT_LT(err80, 0.012 * 0.5);
  EXPECT_GT(err40 / err80, 1.7);
  EXPECT_LT(err40 / err80, 2.3);
}

// Scenario: a sliding contact whose spring force exceeds the friction cone is cut back to
// mu |F_n| and the spring truncated consistently: recomputing with zero tangential motion
// gives the same capped force.
TEST(ForceLaw, FrictionConeAndTruncation) {
  const ContactLaw law = fixed_bed_law(0.9);
  const Vec3 n = Vec3::UnitZ();
  Vec3 xi(1e-3, 0.0, 0.0);  // large spring: 2 N against a normal force of 0.7 N
  double fn = 0.0;
  const Vec3 f = spring_dashpot(law, 1e-4, n, 1e-4, Vec3::Zero(), 1e-5, xi, fn);
  EXPECT_NEAR(fn, 0.7, 1e-12);
  const Vec3 ft = f - f.dot(n) * n;
  EXPECT_NEAR(ft.norm(), 0.3 * 0.7, 1e-12);
  EXPECT_LT(ft.x(), 0.0);  // opposes the spring extension
  double fn2 = 0.0;
  const Vec3 f2 = spring_dashpot(law, 1e-4, n, 1e-4, Vec3::Zero(), 1e-5, xi, fn2);
  EXPECT_LT((f2 - f).norm(), 1e-12);
}

// Scenario: the contact normal turns by 30 degrees between steps; the stored spring is turned
// into the new tangent plane with its length kept (frame indifference of the history).
TEST(ForceLaw, SpringRotatesIntoNewTangentPlane) {
  ContactLaw law;
  law.k_n = 1000.0;
  law.k_t = 1.0;  // tiny: no sliding
  law.restitution = 1.0;
  law.friction = 10.0;
  law.derive();
  Vec3 xi(2e-5, 0.0, 0.0);
  const Vec3 n = Eigen::AngleAxisd(M_PI / 6.0, Vec3::UnitY()) * Vec3::UnitZ();
  double fn = 0.0;
  spring_dashpot(law, 1e-4, n, 1e-4, Vec3::Zero(), 1e-5, xi, fn);
  EXPECT_NEAR(xi.norm(), 2e-5, 1e-18);
  EXPECT_NEAR(xi.dot(n), 0.0, 1e-18);
}

TEST(ForceLaw, DampingRatioFromRestitution) {
  ContactLaw law;
  law.restitution = 0.9;
  law.derive();
  // zeta = -ln e / sqrt(pi^2 + ln^2 e), independently evaluated: e = 0.9 -> 0.03351
  EXPECT_NEAR(law.zeta, 0.0335184, 1e-6);
  law.restitution = 1.0;
  law.derive();
  EXPECT_EQ(law.zeta, 0.0);
}

// Scenario: the engine takes each pairing's dashpots from a table (dashpot(law, m_eff)) instead
// of forming them per contact. Over a sliding, rotating contact history the forces, the normal
// force and the tangential spring must be bit for bit those of the per-contact form, and the
// coefficients the damped oscillator's 2 zeta sqrt(m_eff k).
TEST(ForceLaw, TabulatedDashpotsGiveTheSameForcesBitForBit) {
  const ContactLaw law = fixed_bed_law(0.9);
  const double m_eff = 7.4e-5;
  const Dashpot d = dashpot(law, m_eff);
  EXPECT_NEAR(d.c_n, 2.0 * law.zeta * std::sqrt(m_eff * law.k_n), 1e-15);
  EXPECT_NEAR(d.c_t, 2.0 * law.zeta * std::sqrt(m_eff * law.k_t), 1e-15);
  Vec3 xi_a = Vec3::Zero(), xi_b = Vec3::Zero();
  for (int s = 0; s < 400; ++s) {
    const double a = 0.01 * s;
    const Vec3 n = Vec3(std::cos(a), std::sin(a), 0.2).normalized();
    const Vec3 v_rel(0.05 * std::sin(3.0 * a), -0.02, 0.01 * std::cos(a));
    const double delta = 1e-6 * (1.0 + std::sin(a));
    double fn_a = 0.0, fn_b = 0.0;
    const Vec3 f_a = spring_dashpot(law, m_eff, n, delta, v_rel, 2e-5, xi_a, fn_a);
    const Vec3 f_b = spring_dashpot(law, d, n, delta, v_rel, 2e-5, xi_b, fn_b);
    ASSERT_EQ(f_a, f_b) << "step " << s;
    ASSERT_EQ(fn_a, fn_b);
    ASSERT_EQ(xi_a, xi_b);
  }
}

}  // namespace
}  // namespace bedsim::dem
