// Small fixed-size algebra used throughout the DEM (Eigen types, SI units).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bedsim::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// Rotation quaternion for the rotation vector theta (axis theta/|theta|, angle |theta|).
/// Uses the Taylor series below |theta| = 1e-3 so small rotations keep full precision.
/// [in] theta: rotation vector, rad. Returns a unit quaternion.
inline Quat quat_exp(const Vec3& theta) {
  const double angle2 = theta.squaredNorm();
  double c = 0.0;
  double s_over_angle = 0.0;  // sin(angle/2) / angle
  if (angle2 < 1e-6) {
    // cos(x/2) = 1 - x^2/8 + x^4/384, sin(x/2)/x = 1/2 - x^2/48 + x^4/3840; error < 1e-19.
    c = 1.0 - angle2 / 8.0 + angle2 * angle2 / 384.0;
    s_over_angle = 0.5 - angle2 / 48.0 + angle2 * angle2 / 3840.0;
  } else {
    const double angle = std::sqrt(angle2);
    c = std::cos(0.5 * angle);
    s_over_angle = std::sin(0.5 * angle) / angle;
  }
  return Quat(c, s_over_angle * theta.x(), s_over_angle * theta.y(), s_over_angle * theta.z());
}

}  // namespace bedsim::dem
