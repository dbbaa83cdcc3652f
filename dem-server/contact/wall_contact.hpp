// Particle-wall contact: planes (the box walls, the beds' bottoms) and the inside of a
// cylinder (the fluidized bed's column), MODEL.md section 2. The wall is body B: the normal
// points from the particle into the wall, the force on the wall is along +normal.
#pragma once

#include "contact/contact_point.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// Particle A against the plane through plane_point with unit normal plane_normal pointing
/// into the domain. Analytic: the deepest point is the support point in -plane_normal.
/// [in] A, pa; [in] plane_point, m; [in] plane_normal (unit); [out] out: on Touching the
/// contact point (midway between the deepest point and the plane), normal = -plane_normal,
/// overlap = depth of the deepest point below the plane (m, > 0); on Separated the same with
/// overlap <= 0 (minus the gap).
ContactStatus plane_contact(const Shape& A, const Pose& pa, const Vec3& plane_point,
                            const Vec3& plane_normal, ContactPoint& out);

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
/// otherwise).
ContactStatus cylinder_inside_contact(const Shape& A, const Pose& pa, const Vec3& axis_point,
                                      const Vec3& axis_dir, double radius, ContactPoint& out);

}  // namespace bedsim::dem
