// What every contact detector returns: the pose of a particle, the contact point, normal and
// overlap, and whether the pair touches (MODEL.md section 2: the force law needs the point for
// the torque, the normal for the direction, the overlap for the spring).
#pragma once

#include <cstdint>

#include <Eigen/Dense>

namespace bedsim::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Rigid pose of a particle: world position of its centroid (m) and the rotation matrix that
/// maps body-frame vectors to world-frame vectors (x_world = position + rotation x_body).
struct Pose {
  Vec3 position;
  Mat3 rotation;
};

/// One contact, in the world frame.
struct ContactPoint {
  Vec3 point = Vec3::Zero();    ///< contact point, m: midway between the two surface points
  Vec3 normal = Vec3::UnitZ();  ///< unit normal from A into B: the force on B is along +normal
  double overlap = 0.0;         ///< penetration depth, m (> 0 when touching)
};

enum class ContactStatus : std::uint8_t { Separated, Touching };

}  // namespace bedsim::dem
