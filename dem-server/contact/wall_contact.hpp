// Particle-wall contact: planes (the box walls, the beds' bottoms) and the inside of a
// cylinder (the fluidized bed's column), MODEL.md section 2. The wall is body B: the normal
// points from the particle into the wall, the force on the wall is along +normal.
#pragma once

#include "contact/contact_point.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// What a flat face or straight side lying on a wall adds to its contact point (wall_contact.cpp,
/// flat_on_wall: an elastic foundation over the flat): zero rocking and the overlap squared for
/// a curved contact.
struct WallPatch {
  /// Mean of depth^2 over the flat (m^2): the contact's elastic energy is k_n / 2 x this.
  double mean_square_depth = 0.0;
  /// J (m^2): the normal dashpot spread over the wet area adds the torque -c_n J omega on the
  /// particle (omega: its angular velocity, the wall at rest).
  Mat3 rocking = Mat3::Zero();
  /// The wet area's mean of |s|^2 about the point, in the wall's plane (m^2): the tangential
  /// dashpot spread over it adds the torque -c_t x twist x (omega . n) n, resisting a spin
  /// about the normal, which the point's own friction does not see.
  double twist = 0.0;
};

/// Particle A against the plane through plane_point with unit normal plane_normal pointing
/// into the domain. Analytic: the deepest point is the support point in -plane_normal.
/// [in] A, pa; [in] plane_point, m; [in] plane_normal (unit); [out] out: on Touching the
/// contact point (midway between the deepest point and the plane), normal = -plane_normal,
/// overlap = depth of the deepest point below the plane (m, > 0); where a flat face or straight
/// side lies on the plane (within 2e-3 rad), the point and overlap of an elastic foundation
/// over the flat: its resultant, at the same height, and its mean depth (continuous as the
/// particle rocks); on Separated the same with overlap <= 0 (minus the gap). [out] patch (if
/// given): the foundation's energy and rocking damping.
ContactStatus plane_contact(const Shape& A, const Pose& pa, const Vec3& plane_point,
                            const Vec3& plane_normal, ContactPoint& out,
                            WallPatch* patch = nullptr);

/// Particle A inside a cylindrical wall: axis through axis_point along the unit axis_dir,
/// radius (m). The deepest point is the particle's farthest point from the axis; that distance
/// is max over unit u across the axis of [h_A(u) + u . (centre - axis)] (h_A the support
/// function), a maximisation over one angle. Solved by support ascent from the direction of
/// the centre, u <- radial direction of support(u), which increases the distance monotonically
/// and converges linearly with ratio ~ (particle's radius of curvature) / radius (~ 0.03 for
/// the paper's particle in an 80 mm column: 3-4 steps). Stopped when the distance still to
/// gain, estimated as offset^2 / (2 distance) with offset the support point's distance from the
/// radial line, is below 1e-12 radius. When a flat face faces the wall, the distance is convex
/// across it and the ascent climbs to its deeper end. [in] A, pa; [in] axis_point, axis_dir,
/// radius; [out] out: contact point (midway between the deepest point and the wall), normal
/// (radial, outwards: from the particle into the wall), overlap (m, > 0 on Touching, <= 0
/// otherwise); a flat face or straight side against the wall gets the foundation's point and
/// overlap as in plane_contact, the wall's normal at the deepest point standing for it across
/// the flat; [out] patch (if given) as there.
ContactStatus cylinder_inside_contact(const Shape& A, const Pose& pa, const Vec3& axis_point,
                                      const Vec3& axis_dir, double radius, ContactPoint& out,
                                      WallPatch* patch = nullptr);

}  // namespace bedsim::dem
