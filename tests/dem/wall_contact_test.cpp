// Particle-wall contacts (dem-server/contact/wall_contact): a plane by the support map, and
// the inside of a cylindrical column by support ascent, against closed forms and dense
// sampling of the particle's surface.
#include "contact/wall_contact.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "test_geometry.hpp"

namespace bedsim::dem {
namespace {

using testref::kPi;
using testref::rotation;

const ShapeParams kCylinder{1e-3, 1e-3, 3e-3, 20.0, 2.0};

TEST(PlaneContact, SphereAndEllipsoidLowestPointsAreExact) {
  // A sphere of radius r at height h over the plane z = 0: overlap r - h, normal -z, point
  // midway between the lowest point and the plane. An ellipsoid with axes R diag(a,b,c): its
  // lowest point is at depth sqrt(e_z^T R diag(a^2,b^2,c^2) R^T e_z) below the centre (1e-12).
  const double r = 1e-3;
  const Shape sphere(ShapeParams{r, r, r, 2.0, 2.0});
  ContactPoint cp;
  EXPECT_EQ(plane_contact(sphere, Pose{Vec3(0.1, 0.2, 0.99e-3), Mat3::Identity()}, Vec3::Zero(),
                          Vec3::UnitZ(), cp),
            ContactStatus::Touching);
  EXPECT_NEAR(cp.overlap, 1e-5, 1e-18);
  EXPECT_LT((cp.normal + Vec3::UnitZ()).norm(), 1e-15);
  EXPECT_LT((cp.point - Vec3(0.1, 0.2, -0.5e-5)).norm(), 1e-16);
  EXPECT_EQ(plane_contact(sphere, Pose{Vec3(0, 0, 1.01e-3), Mat3::Identity()}, Vec3::Zero(),
                          Vec3::UnitZ(), cp),
            ContactStatus::Separated);
  EXPECT_NEAR(cp.overlap, -1e-5, 1e-18);

  const double a = 1e-3, b = 2e-3, c = 3e-3;
  const Shape ell(ShapeParams{a, b, c, 2.0, 2.0});
  std::mt19937_64 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Mat3 R = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
    const Vec3 wall_n = Vec3(N(rng), N(rng), N(rng)).normalized();
    const Mat3 M = R * Vec3(a * a, b * b, c * c).asDiagonal() * R.transpose();
    const double reach = std::sqrt(wall_n.dot(M * wall_n));
    const Vec3 centre(0.01, -0.02, 0.03);
    const Vec3 plane_point = centre - (reach - 2e-5) * wall_n;  // 20 um deep
    ASSERT_EQ(plane_contact(ell, Pose{centre, R}, plane_point, wall_n, cp),
              ContactStatus::Touching);
    EXPECT_NEAR(cp.overlap, 2e-5, 1e-12 * c);
    const Vec3 lowest = centre - M * wall_n / reach;  // the support point in -n
    EXPECT_LT((cp.point - (lowest + 1e-5 * wall_n)).norm(), 1e-12 * c);
  }
}

TEST(PlaneContact, CylinderLowestPointMatchesDenseSampling) {
  // The paper's cylinder at tilts 0-90 deg above the floor: the depth of its lowest point
  // against the lowest of a dense sampling of its surface, refined by zooming (1e-12 m), and
  // between the sharp cylinder's corner and the centre's height: c cos t + a sin t bounds it.
  const Shape cyl(kCylinder);
  const ShapeParams& p = kCylinder;
  for (double tilt : {0.0, 0.05, 0.3, 0.7854, 1.2, 1.5, 0.5 * kPi}) {
    const Mat3 R = rotation(Vec3(0.6, 0.8, 0.0), tilt);
    const Vec3 centre(0, 0, 3.1e-3);
    ContactPoint cp;
    const ContactStatus s = plane_contact(cyl, Pose{centre, R}, Vec3::Zero(), Vec3::UnitZ(), cp);
    Vec3 low = Vec3::Zero();
    const double sampled = -testref::surface_max([&](const Vec3& x) { return -(R * x)[2]; }, p.a,
                                                 p.b, p.c, p.s1, p.s2, low, 100, 12);
    const double depth_expected = -(centre[2] + sampled);  // below z = 0
    SCOPED_TRACE(testing::Message() << "tilt " << tilt);
    EXPECT_NEAR(cp.overlap, depth_expected, 1e-12);
    EXPECT_EQ(s, depth_expected > 0 ? ContactStatus::Touching : ContactStatus::Separated);
    EXPECT_LE(-sampled, p.c * std::cos(tilt) + p.a * std::sin(tilt) + 1e-15);
    EXPECT_LT((cp.normal + Vec3::UnitZ()).norm(), 1e-15);
  }
}

TEST(CylinderInsideContact, DeepestPointMatchesDenseSampling) {
  // The paper's cylinder near the wall of the 80 mm column (radius 40 mm) at 12 orientations,
  // its centre 37.5-39 mm off the axis: the overlap against the farthest point from the axis
  // of a dense sampling of the surface refined by zooming (1e-11 m), the normal radial
  // through the deepest point, the point midway between it and the wall.
  const Shape cyl(kCylinder);
  const ShapeParams& p = kCylinder;
  const double radius = 0.04;
  const Vec3 axis_point(0.0, 0.0, -0.3), axis_dir = Vec3(0.1, 0.2, 1.0).normalized();
  std::mt19937_64 rng(2);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0375, 0.039);
  const Vec3 across = axis_dir.cross(Vec3::UnitX()).normalized();
  for (int k = 0; k < 12; ++k) {
    const Mat3 R = rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * N(rng));
    const Vec3 dir = rotation(axis_dir, 2.0 * kPi * k / 12.0) * across;
    const Vec3 centre = axis_point + 0.05 * axis_dir + U(rng) * dir;
    ContactPoint cp;
    const ContactStatus s =
        cylinder_inside_contact(cyl, Pose{centre, R}, axis_point, axis_dir, radius, cp);
    auto radial = [&](const Vec3& x_body) {
      Vec3 r = centre + R * x_body - axis_point;
      r -= r.dot(axis_dir) * axis_dir;
      return r.norm();
    };
    Vec3 far = Vec3::Zero();
    const double sampled = testref::surface_max(radial, p.a, p.b, p.c, p.s1, p.s2, far, 100, 12);
    SCOPED_TRACE(testing::Message() << "orientation " << k);
    EXPECT_NEAR(cp.overlap, sampled - radius, 1e-11);
    EXPECT_EQ(s, sampled > radius ? ContactStatus::Touching : ContactStatus::Separated);
    Vec3 r = centre + R * far - axis_point;
    r -= r.dot(axis_dir) * axis_dir;
    EXPECT_LT((cp.normal - r.normalized()).norm(), 1e-5);
    const Vec3 deepest = centre + R * far;
    EXPECT_LT((cp.point - (deepest - 0.5 * cp.overlap * cp.normal)).norm(), 1e-5 * p.c);
  }
}

TEST(CylinderInsideContact, SphereOnTheWallIsExact) {
  // A 1 mm sphere whose centre is 39.5 mm off the axis of a 40 mm column: overlap 0.5 mm,
  // normal radial, point midway between the deepest point and the wall; separated at 38.9 mm.
  const double r = 1e-3;
  const Shape sphere(ShapeParams{r, r, r, 2.0, 2.0});
  ContactPoint cp;
  const Vec3 u = Vec3(0.6, -0.8, 0.0);
  EXPECT_EQ(cylinder_inside_contact(sphere, Pose{0.0395 * u + Vec3(0, 0, 1), Mat3::Identity()},
                                    Vec3::Zero(), Vec3::UnitZ(), 0.04, cp),
            ContactStatus::Touching);
  EXPECT_NEAR(cp.overlap, 0.5e-3, 1e-15);
  EXPECT_LT((cp.normal - u).norm(), 1e-12);
  EXPECT_LT((cp.point - (0.04025 * u + Vec3(0, 0, 1))).norm(), 1e-14);
  EXPECT_EQ(cylinder_inside_contact(sphere, Pose{0.0389 * u, Mat3::Identity()}, Vec3::Zero(),
                                    Vec3::UnitZ(), 0.04, cp),
            ContactStatus::Separated);
  EXPECT_NEAR(cp.overlap, -0.1e-3, 1e-15);
}

}  // namespace
}  // namespace bedsim::dem
