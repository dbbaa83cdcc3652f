#include "contact/wall_contact.hpp"

#include <cmath>

namespace bedsim::dem {

ContactStatus plane_contact(const Shape& A, const Pose& pa, const Vec3& plane_point,
                            const Vec3& plane_normal, ContactPoint& out) {
  const Vec3 deepest =
      pa.position + pa.rotation * A.support(pa.rotation.transpose() * (-plane_normal));
  const double depth = plane_normal.dot(plane_point - deepest);
  out.normal = -plane_normal;
  out.overlap = depth;
  out.point = deepest + (0.5 * depth) * plane_normal;
  return depth > 0.0 ? ContactStatus::Touching : ContactStatus::Separated;
}

ContactStatus cylinder_inside_contact(const Shape& A, const Pose& pa, const Vec3& axis_point,
                                      const Vec3& axis_dir, double radius, ContactPoint& out) {
  Vec3 c = pa.position - axis_point;
  c -= c.dot(axis_dir) * axis_dir;
  const double cn = c.norm();
  // Start across the axis towards the centre (any direction if the centre is on the axis).
  Vec3 u;
  if (cn > 0.0) {
    u = c / cn;
  } else {
    const Vec3 helper = std::fabs(axis_dir[0]) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    u = axis_dir.cross(helper).normalized();
  }
  // Support ascent: x = support(u), u <- the radial direction of x. The distance of x from
  // the axis never decreases (|x_r| >= u_new . x_new = h(u_new) >= u_new . x_old = |x_r|), and
  // the offset of x across u shrinks by about (particle's radius of curvature) / radius per
  // step. Stop when offset^2 / (2 distance), the distance still to gain, is below tol.
  const double tol = 1e-12 * radius;
  Vec3 deepest = pa.position, radial = u;
  double dist = -INFINITY;
  for (int it = 0; it < 100; ++it) {
    const Vec3 x = pa.position + pa.rotation * A.support(pa.rotation.transpose() * u);
    Vec3 r = x - axis_point;
    r -= r.dot(axis_dir) * axis_dir;
    const double len = r.norm();
    if (!(len > 0.0)) break;
    if (len > dist) {
      dist = len;
      deepest = x;
      radial = r / len;
    }
    const double offset = (r - r.dot(u) * u).norm();
    if (offset * offset <= 2.0 * len * tol) break;
    u = r / len;
  }
  const double depth = dist - radius;
  out.normal = radial;
  out.overlap = depth;
  out.point = deepest - (0.5 * depth) * radial;
  return depth > 0.0 ? ContactStatus::Touching : ContactStatus::Separated;
}

}  // namespace bedsim::dem
