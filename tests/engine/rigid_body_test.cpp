// Rigid-body integrator: free flight, torque-free rotation, second-order accuracy.
#include "engine/rigid_body.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace bedsim::dem {
namespace {

// Scenario: a body thrown under constant gravity; velocity Verlet is exact for a constant
// force, so the trajectory equals x0 + v0 t + g t^2 / 2 to round-off.
TEST(RigidBody, FreeFlightUnderGravityIsExact) {
  const Vec3 g(0.0, 0.0, -9.81);
  const double m = 2e-4;
  const double dt = 2e-5;
  Vec3 x(0.01, 0.02, 0.1), v(0.3, -0.1, 1.0), L = Vec3::Zero();
  const Vec3 x0 = x, v0 = v;
  Quat q = Quat::Identity();
  const Vec3 inv_I(1e8, 1e8, 2e8);
  const int steps = 5000;
  for (int s = 0; s < steps; ++s) {
    half_kick(v, L, m * g, Vec3::Zero(), 1.0 / m, 0.5 * dt);
    drift(x, q, v, L, inv_I, dt);
    half_kick(v, L, m * g, Vec3::Zero(), 1.0 / m, 0.5 * dt);
  }
  const double t = steps * dt;
  const Vec3 expected = x0 + v0 * t + 0.5 * g * t * t;
  EXPECT_LT((x - expected).norm(), 1e-12);
  EXPECT_LT((v - (v0 + g * t)).norm(), 1e-12);
}

// Scenario: a torque-free symmetric top (I1 = I2 != I3). Its symmetry axis precesses about the
// fixed angular momentum L at the rate |L| / I1 (Goldstein, Classical Mechanics, 5.6), and the
// kinetic energy is constant. The midpoint rotation is second order: halving dt quarters the
// axis error.
TEST(RigidBody, SymmetricTopPrecessesAtAnalyticRate) {
  const double I1 = 2.0e-9, I3 = 0.5e-9;  // kg m^2, an elongated body (a cylinder)
  const Vec3 inv_I(1.0 / I1, 1.0 / I1, 1.0 / I3);
  const Quat q0(Eigen::AngleAxisd(0.4, Vec3(1.0, 0.3, 0.0).normalized()));
  const Vec3 omega_body0(30.0, -10.0, 200.0);  // rad/s
  const Vec3 L = q0 * Vec3(I1 * omega_body0.x(), I1 * omega_body0.y(), I3 * omega_body0.z());
  const double T_end = 0.02;

  auto axis_error = [&](double dt) {
    Quat q = q0;
    Vec3 x = Vec3::Zero(), v = Vec3::Zero(), Lw = L;
    const int steps = static_cast<int>(std::lround(T_end / dt));
    const double e0 = kinetic_energy(v, q, Lw, 1.0, inv_I);
    for (int s = 0; s < steps; ++s) drift(x, q, v, Lw, inv_I, dt);
    EXPECT_NEAR(kinetic_energy(v, q, Lw, 1.0, inv_I), e0, 1e-8 * e0);
    // Analytic: the body axis e3 rotated about L by |L| t / I1.
    const Vec3 e3_0 = q0 * Vec3::UnitZ();
    const Quat precession(Eigen::AngleAxisd(L.norm() * T_end / I1, L.normalized()));
    const Vec3 e3_expected = precession * e3_0;
    return (q * Vec3::UnitZ() - e3_expected).norm();
  };
  const double err_coarse = axis_error(2e-5);
  const double err_fine = axis_error(1e-5);
  EXPECT_LT(err_fine, 1e-5);
  // Second order: ratio 4 for halving dt (tolerance for round-off and higher-order terms).
  EXPECT_GT(err_coarse / err_fine, 3.5);
  EXPECT_LT(err_coarse / err_fine, 4.5);
}

// Scenario: an asymmetric body spinning about its intermediate axis with a slight
// perturbation (the tennis-racket instability): L stays exactly constant and the energy stays
// within 1e-6 over 1e5 steps of dt = 2e-5 s, although the orientation tumbles.
TEST(RigidBody, AsymmetricBodyConservesMomentumAndEnergy) {
  const Vec3 inv_I(1.0 / 1.0e-9, 1.0 / 2.0e-9, 1.0 / 3.0e-9);
  Quat q = Quat::Identity();
  const Vec3 L0(1e-10, 2.0e-9 * 50.0, 1e-10);
  Vec3 L = L0, x = Vec3::Zero(), v = Vec3::Zero();
  const double e0 = kinetic_energy(v, q, L, 1.0, inv_I);
  double max_dev = 0.0;
  for (int s = 0; s < 100000; ++s) {
    drift(x, q, v, L, inv_I, 2e-5);
    max_dev = std::max(max_dev, std::abs(kinetic_energy(v, q, L, 1.0, inv_I) - e0) / e0);
  }
  EXPECT_EQ(L, L0);
  EXPECT_LT(max_dev, 1e-6);
  EXPECT_NEAR(q.norm(), 1.0, 1e-14);
}

TEST(RigidBody, QuatExpMatchesAngleAxisForSmallAndLargeAngles) {
  for (double angle : {1e-9, 1e-4, 9e-4, 1.1e-3, 0.5, 3.0}) {
    const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
    const Quat expected(Eigen::AngleAxisd(angle, axis));
    const Quat got = quat_exp(angle * axis);
    EXPECT_LT((got.coeffs() - expected.coeffs()).norm(), 1e-15) << "angle " << angle;
  }
}

// Scenario: a torque-free sphere (I1 = I2 = I3) spinning about a tilted axis. Its angular
// velocity omega = L / I is constant, so after N steps the orientation is the rotation by the
// angle N dt |omega| about omega (exact, not second order); drift_isotropic must give it to
// round-off, and agree with the general drift() step by step.
TEST(RigidBody, IsotropicDriftIsTheExactFreeRotationAndAgreesWithTheGeneralOne) {
  const double I = 3.1e-10;  // kg m^2, a 3.3 mm steel sphere
  const Vec3 inv_I = Vec3::Constant(1.0 / I);
  const Vec3 L = I * Vec3(120.0, -45.0, 300.0);  // omega in rad/s
  const double dt = 2e-5;
  const Quat q0(Eigen::AngleAxisd(0.7, Vec3(0.2, 1.0, -0.4).normalized()));
  Quat q_iso = q0, q_gen = q0;
  Mat3 R_iso = q0.toRotationMatrix(), R_gen = R_iso;
  Vec3 x_iso = Vec3::Zero(), x_gen = Vec3::Zero();
  const Vec3 v(0.1, 0.0, -0.2);
  const int steps = 20000;
  double worst = 0.0;
  for (int s = 0; s < steps; ++s) {
    const Vec3 w_iso = drift_isotropic(x_iso, q_iso, R_iso, v, L, 1.0 / I, dt);
    const Vec3 w_gen = drift(x_gen, q_gen, R_gen, v, L, inv_I, dt);
    EXPECT_LT((w_iso - w_gen).norm(), 1e-12 * w_gen.norm());
    worst = std::max(worst, (R_iso - R_gen).norm());
  }
  EXPECT_LT(worst, 1e-11);
  EXPECT_EQ(x_iso, x_gen);  // the translation is the same expression
  const Vec3 omega = L / I;
  const Quat exact =
      Quat(Eigen::AngleAxisd(steps * dt * omega.norm(), omega.normalized())) * q0;
  EXPECT_LT(q_iso.angularDistance(exact), 1e-11);
  EXPECT_NEAR(q_iso.norm(), 1.0, 1e-15);
}

}  // namespace
}  // namespace bedsim::dem
