// Rigid-body time integration of the particles (MODEL.md Eq. 2-3).
//
// Translation: velocity Verlet (kick-drift-kick), second order, symplectic for conservative
// forces. Rotation: the angular momentum L is kept in the world frame and kicked by the torque
// like the linear momentum; between the kicks the body rotates freely over dt with the angular
// velocity omega = R I_b^-1 R^T L taken at the mid-step orientation (an explicit
// predictor-corrector midpoint rule), which makes the rotation second order as well and
// conserves L exactly in torque-free motion. Euler's equations of the body frame are implied:
// dL/dt = T in the world frame is d(I w)/dt + w x (I w) = T in the body frame (Eq. 3).
// Velocity-dependent forces (damping, friction) see the half-step velocities, as in
// LAMMPS/LIGGGHTS. Reference: Allen & Tildesley, "Computer Simulation of Liquids", 2nd ed.,
// sections 3.2-3.3; Omelyan (1998) for the splitting of free rotation.
#pragma once

#include "engine/math.hpp"

namespace bedsim::dem {

/// The world angular velocity of a body with principal moments inv_inertia^-1 (body frame),
/// orientation q (body -> world) and world angular momentum L.
/// [in] q, inv_inertia (1/(kg m^2)), L (kg m^2/s). Returns omega, rad/s.
inline Vec3 angular_velocity(const Quat& q, const Vec3& inv_inertia, const Vec3& L) {
  const Mat3 R = q.toRotationMatrix();
  const Vec3 L_body = R.transpose() * L;
  return R * inv_inertia.cwiseProduct(L_body);
}

/// Half kick: v += dt/2 F/m, L += dt/2 T.
/// [in,out] v (m/s), L (kg m^2/s); [in] F (N), T (N m), inv_mass (1/kg), half_dt (s).
inline void half_kick(Vec3& v, Vec3& L, const Vec3& F, const Vec3& T, double inv_mass,
                      double half_dt) {
  v += (half_dt * inv_mass) * F;
  L += half_dt * T;
}

/// Drift: x += dt v, and the free rotation of q over dt with omega at the mid-step orientation.
/// [in,out] x (m), q (unit); [in] v (m/s), L (world), inv_inertia (body principal), dt (s).
/// Returns the angular velocity at the end of the step (for contact velocities).
/// The same with [in,out] R, the rotation matrix of q (q.toRotationMatrix() on entry and on
/// return): the engine keeps it per particle, which saves two of the four matrices.
inline Vec3 drift(Vec3& x, Quat& q, Mat3& R, const Vec3& v, const Vec3& L,
                  const Vec3& inv_inertia, double dt) {
  x += dt * v;
  const Vec3 omega_start = R * inv_inertia.cwiseProduct(R.transpose() * L);
  const Quat q_mid = (quat_exp(0.5 * dt * omega_start) * q).normalized();
  const Vec3 omega_mid = angular_velocity(q_mid, inv_inertia, L);
  q = (quat_exp(dt * omega_mid) * q).normalized();
  R = q.toRotationMatrix();
  return R * inv_inertia.cwiseProduct(R.transpose() * L);
}
/// The drift of a body with equal principal moments I (a sphere, a superball): omega = L / I
/// in every frame and constant while L is, so the mid-step orientation gives the start's
/// omega and the free rotation is the one step q <- exp(dt omega) q: drift() in closed form,
/// with one rotation instead of two and no matrix products. [in] inv_inertia: 1 / I.
inline Vec3 drift_isotropic(Vec3& x, Quat& q, Mat3& R, const Vec3& v, const Vec3& L,
                            double inv_inertia, double dt) {
  x += dt * v;
  const Vec3 omega = inv_inertia * L;
  q = (quat_exp(dt * omega) * q).normalized();
  R = q.toRotationMatrix();
  return omega;
}

inline Vec3 drift(Vec3& x, Quat& q, const Vec3& v, const Vec3& L, const Vec3& inv_inertia,
                  double dt) {
  Mat3 R = q.toRotationMatrix();
  return drift(x, q, R, v, L, inv_inertia, dt);
}

/// Kinetic energy (translation + rotation), J.
inline double kinetic_energy(const Vec3& v, const Quat& q, const Vec3& L, double mass,
                             const Vec3& inv_inertia) {
  const Vec3 omega = angular_velocity(q, inv_inertia, L);
  return 0.5 * mass * v.squaredNorm() + 0.5 * omega.dot(L);
}

}  // namespace bedsim::dem
