// The multi-sphere (glued-sphere) representation of a particle: N equal spheres on the body
// axis, the classic approximation of a cylinder in DEM (Favier, Abbaspour-Fard, Kremmer &
// Raji 1999, Eng. Comput. 16:467-480; Kodam, Bharadwaj, Curtis, Hancock & Wassgren 2010, Chem.
// Eng. Sci. 65:5852-5862 for cylinders), the rival of the super-ellipsoid that issue 11 charts
// against it. Only the contact geometry changes: mass, inertia, drag, convection, voidage and
// the conduction model stay those of the particle type's shape (docs/dem.md, "Multi-sphere").
//
// Placement (body frame, axis z):
//   N = 1: the equal-volume sphere at the centroid (radius d_p / 2);
//   N >= 2: spheres of the cross-section radius a (= b) with centres evenly spaced on the
//           axis from -(c - a) to c - a, so that the end spheres touch the end faces and the
//           side spheres the side: the clump fits inside the cylinder's bounding box.
// Contacts between two clumps are the sphere pairs that overlap, each with the same contact
// law and its own tangential spring; only pairs whose sphere centres' axis positions lie within
// reach are tested (the projection onto the other axis bounds them), and two clumps whose axis
// segments are farther apart than the two radii are certified clear without any sphere test.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "contact/contact_point.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// The most spheres a clump may have (a uint16 indexes them in the contact history).
inline constexpr int kMaxClumpSpheres = 200;

/// A clump of equal spheres on the body z axis. count == 0: not a clump (super-ellipsoid).
struct MultiSphere {
  int count = 0;          ///< spheres, 0 .. kMaxClumpSpheres
  double radius = 0.0;    ///< sphere radius, m
  double z0 = 0.0;        ///< body-frame axis position of sphere 0, m
  double spacing = 0.0;   ///< between neighbouring centres, m (0 for one sphere)

  /// The clump of `n` spheres standing for `shape` (placement above). Throws
  /// std::invalid_argument when n is out of 1 .. kMaxClumpSpheres, or n >= 2 for a shape that
  /// is not a body of revolution about z (a != b) or not elongated along it (c <= a).
  static MultiSphere of(const Shape& shape, int n);

  bool active() const { return count > 0; }
  /// Axis position of sphere k, m (body frame).
  double z(int k) const { return z0 + spacing * k; }
  /// Half length of the segment holding the centres, m.
  double half_length() const { return 0.5 * spacing * (count - 1); }
  /// Radius of the smallest sphere about the centroid holding the clump, m.
  double bounding_radius() const { return half_length() + radius; }
  /// Half extents of the clump's box in the body frame, m.
  Vec3 half_extents() const { return Vec3(radius, radius, half_length() + radius); }
  /// Volume of the union of the spheres, m^3 (overlapping caps counted once): for the record;
  /// the dynamics use the represented shape's mass.
  double union_volume() const;
};

/// Squared distance between the segments [p0, p1] and [q0, q1] (world, m^2); degenerate
/// segments (points) allowed. Closest points by clamped parameters (the construction of
/// Ericson, Real-Time Collision Detection, 2005, section 5.1.9, written anew).
double segment_distance2(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1);

/// The overlapping sphere pairs of clumps A and B, in increasing (ia, ib) order. [in] xa, ea:
/// A's centroid and unit axis (world); likewise xb, eb. fn(ia, ib, centre_a, centre_b) is
/// called for each pair whose centres are closer than the sum of the radii; returns the
/// number of sphere pairs tested.
template <class Fn>
std::uint64_t for_each_sphere_contact(const MultiSphere& A, const Vec3& xa, const Vec3& ea,
                                      const MultiSphere& B, const Vec3& xb, const Vec3& eb, Fn&& fn) {
  const double rsum = A.radius + B.radius, rsum2 = rsum * rsum;
  std::uint64_t tests = 0;
  for (int ia = 0; ia < A.count; ++ia) {
    const Vec3 ca = xa + A.z(ia) * ea;
    const Vec3 rel = ca - xb;
    int lo = 0, hi = B.count - 1;
    if (B.count > 1) {
      // Sphere ib of B can reach ca only if its axis position lies within w of ca's
      // projection t, w^2 = rsum^2 - (distance of ca from B's axis)^2; one index of slack on
      // each side covers the round-off of the bounds (the exact test below decides).
      const double t = rel.dot(eb);
      const double perp2 = rel.squaredNorm() - t * t;
      if (perp2 >= rsum2 * (1.0 + 1e-12)) continue;
      const double w = std::sqrt(std::max(0.0, rsum2 - perp2));
      const double k_lo = std::ceil((t - w - B.z0) / B.spacing) - 1.0;
      const double k_hi = std::floor((t + w - B.z0) / B.spacing) + 1.0;
      if (k_hi < 0.0 || k_lo > B.count - 1) continue;
      lo = k_lo > 0.0 ? static_cast<int>(k_lo) : 0;
      hi = k_hi < B.count - 1 ? static_cast<int>(k_hi) : B.count - 1;
    }
    for (int ib = lo; ib <= hi; ++ib) {
      const Vec3 cb = xb + B.z(ib) * eb;
      ++tests;
      if ((cb - ca).squaredNorm() < rsum2) fn(ia, ib, ca, cb);
    }
  }
  return tests;
}

}  // namespace bedsim::dem
