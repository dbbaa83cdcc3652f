// Particle-wall contacts (dem-server/contact/wall_contact): a plane by the support map, and
// the inside of a cylindrical column by support ascent, against closed forms and dense
// sampling of the particle's surface.
#include "contact/wall_contact.hpp"

#include <cmath>
#include <cstdio>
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

// The paper's cylinder lying on its side on the floor z = 0 (axis along x), rocked about y
// through level in steps of 1e-6 rad, its deepest point kept 1 um deep. The deepest point
// leaps from one end of the straight side to the other (by 2 mm in one step: where the s1 = 20
// profile's slope equals the tilt, (tilt c / a)^(1/19) of the half-length out; the reference
// that the test can tell), the contact point must not: at level it is at the middle (1e-9 m, by
// symmetry), and it moves by less than 0.05 mm per step, to the deeper end as the other lifts
// out of the plane (a tilt of depth / length, ~2e-4 rad), staying over the part that
// penetrates. Its height is midway through the overlap.
TEST(PlaneContact, FlatSideActsAtItsPressuresResultantAndMovesContinuously) {
  const Shape cyl(kCylinder);
  const double depth = 1e-6;
  double last_x = NAN, last_overlap = NAN, last_deepest_x = NAN, largest_step = 0.0,
         deepest_jump = 0.0;
  for (int k = -500; k <= 500; ++k) {
    const double tilt = 1e-6 * k;
    const Mat3 R = rotation(Vec3::UnitY(), 0.5 * kPi + tilt);  // body z (the axis) near world x
    // The lowest point of the body at this tilt, then the centre set so that it is `depth` deep.
    const Vec3 low = R * cyl.support(R.transpose() * Vec3(0, 0, -1));
    const Vec3 centre(0.0, 0.0, -low[2] - depth);
    ContactPoint cp;
    ASSERT_EQ(plane_contact(cyl, Pose{centre, R}, Vec3::Zero(), Vec3::UnitZ(), cp),
              ContactStatus::Touching);
    SCOPED_TRACE(testing::Message() << "tilt " << tilt);
    // The foundation's mean depth: the deepest point's when level, less when tilted.
    EXPECT_LE(cp.overlap, depth * (1.0 + 1e-12));
    EXPECT_GT(cp.overlap, 0.0);
    EXPECT_NEAR(cp.point[2], -0.5 * depth, 1e-12);
    if (k == 0) {
      EXPECT_NEAR(cp.point[0], 0.0, 1e-9);
      EXPECT_NEAR(cp.overlap, depth, 1e-15);
    }
    // Over the part below the plane: where the side's depth, linear along it, is positive.
    const double deepest_x = low[0];
    const double slope = std::tan(std::fabs(tilt));  // depth lost per metre from the deep end
    if (slope > 0.0) {
      const double wet = depth / slope;  // length of the side below the plane from the deep end
      EXPECT_LE(std::fabs(cp.point[0] - deepest_x), wet + 1e-9);
    }
    if (k > -500) {
      EXPECT_LT(std::fabs(cp.overlap - last_overlap), 0.02 * depth);
      largest_step = std::max(largest_step, std::fabs(cp.point[0] - last_x));
      deepest_jump = std::max(deepest_jump, std::fabs(deepest_x - last_deepest_x));
    }
    last_x = cp.point[0];
    last_overlap = cp.overlap;
    last_deepest_x = deepest_x;
  }
  std::printf("  largest step of the deepest point %.3g m, of the contact point %.3g m\n",
              deepest_jump, largest_step);
  EXPECT_GT(deepest_jump, 1.5e-3);
  EXPECT_LT(largest_step, 5e-5);
}

// The cylinder standing on its flat end, tilted slightly in any direction, 1 um deep: the
// contact point lies on the face, at the axis when level (1e-12 m) and towards the deeper rim
// when tilted, never beyond the face's flat part (0.8 mm from the axis).
TEST(PlaneContact, FlatEndOnThePlaneActsInsideTheFace) {
  const Shape cyl(kCylinder);
  for (const Vec3& tilt_axis : {Vec3(1, 0, 0), Vec3(0.6, 0.8, 0), Vec3(-0.3, 0.4, 0)}) {
    for (double tilt : {0.0, 1e-5, 1e-4, 1e-3}) {
      const Mat3 R = rotation(tilt_axis, tilt);
      const Vec3 low = R * cyl.support(R.transpose() * Vec3(0, 0, -1));
      const Vec3 centre(0.01, 0.02, -low[2] - 1e-6);
      ContactPoint cp;
      ASSERT_EQ(plane_contact(cyl, Pose{centre, R}, Vec3::Zero(), Vec3::UnitZ(), cp),
                ContactStatus::Touching);
      SCOPED_TRACE(testing::Message() << "tilt " << tilt);
      const Vec3 off = cp.point - centre;
      const double r = std::hypot(off[0], off[1]);
      if (tilt == 0.0) {
        EXPECT_LT(r, 1e-12);
      } else {
        EXPECT_LT(r, 0.8e-3);
        // towards the deeper rim: the side of the axis where the tilted face dips
        EXPECT_GT(off[0] * low[0] + off[1] * low[1], 0.0);  // low: from the centre
      }
    }
  }
}

// The work of a wall's contact force and torque around a closed path of the particle's pose
// vanishes if they derive from an energy: otherwise a particle rocking on the wall gains (or
// loses) that work every cycle, whatever the damping. `contact(h, tilt)`: the contact of the
// paper's cylinder lying on the wall with its centre at height h above the wall's tangent plane
// and tilted about the horizontal axis across it; the force on the particle is k x overlap
// along the wall's normal at the contact point. Around the rectangle h in [r - 1.5 um, r - 0.5
// um], tilt in [0, 5e-4] rad (one end of the side lifts out of the wall at about 2e-4 rad), by
// the trapezoidal rule with 2000 steps a side, the net work must be below 1e-4 of the work
// done along the path's parts (sum of |dW|). Measured (2026-12-24): the foundation 8e-10; the
// single deepest point 3.6e-5 (it derives from k_n / 2 x depth^2, but its torque switches sign
// at level, where the quadrature cannot follow); the deepest point's depth acting at the
// resultant of corners taken in directions fixed in the world, 0.30 (tried: it rocked pins on
// the floor of the poured bed instead of resting them).
template <class Contact>
void expect_loop_work_vanishes(const Contact& contact) {
  const double k = 7000.0, r = 1e-3;
  const double h0 = r - 1.5e-6, h1 = r - 0.5e-6, t0 = 0.0, t1 = 5e-4;
  const int n = 2000;
  // The path's corners in (h, tilt), counter-clockwise.
  const double path[5][2] = {{h0, t0}, {h1, t0}, {h1, t1}, {h0, t1}, {h0, t0}};
  auto generalized = [&](double h, double tilt, double& fh, double& ft) {
    Vec3 centre, normal;
    ContactPoint cp;
    contact(h, tilt, centre, normal, cp);
    const Vec3 f = cp.overlap > 0.0 ? Vec3(-k * cp.overlap * cp.normal) : Vec3::Zero();
    fh = f.dot(normal);                                 // along the height
    ft = ((cp.point - centre).cross(f)).dot(Vec3::UnitY());  // about the tilt's axis
  };
  double work = 0.0, gross = 0.0;
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < n; ++i) {
      const double s0 = double(i) / n, s1 = double(i + 1) / n;
      const double ha = path[side][0] + s0 * (path[side + 1][0] - path[side][0]);
      const double ta = path[side][1] + s0 * (path[side + 1][1] - path[side][1]);
      const double hb = path[side][0] + s1 * (path[side + 1][0] - path[side][0]);
      const double tb = path[side][1] + s1 * (path[side + 1][1] - path[side][1]);
      double fha, fta, fhb, ftb;
      generalized(ha, ta, fha, fta);
      generalized(hb, tb, fhb, ftb);
      const double dw = 0.5 * (fha + fhb) * (hb - ha) + 0.5 * (fta + ftb) * (tb - ta);
      work += dw;
      gross += std::fabs(dw);
    }
  }
  std::printf("  net work around the loop %.3g J of %.3g J done along it (%.2g)\n", work, gross,
              work / gross);
  EXPECT_LT(std::fabs(work), 1e-4 * gross);
}

TEST(PlaneContact, FlatSideOnTheFloorDoesNoWorkAroundAClosedPath) {
  const Shape cyl(kCylinder);
  expect_loop_work_vanishes([&](double h, double tilt, Vec3& centre, Vec3& normal, ContactPoint& cp) {
    const Mat3 R = rotation(Vec3::UnitY(), 0.5 * kPi + tilt);
    centre = Vec3(0.0, 0.0, h);
    normal = Vec3::UnitZ();
    plane_contact(cyl, Pose{centre, R}, Vec3::Zero(), Vec3::UnitZ(), cp);
  });
}

// The same against the column of the fluidized bed (radius 40 mm, axis vertical): the pin lies
// on its side along the wall, vertically (the wall straight along it), its centre 39 mm + h off
// the axis, h measured inwards from the wall.
TEST(CylinderInsideContact, FlatSideAlongTheWallDoesNoWorkAroundAClosedPath) {
  const Shape cyl(kCylinder);
  const double radius = 0.04;
  expect_loop_work_vanishes([&](double h, double tilt, Vec3& centre, Vec3& normal, ContactPoint& cp) {
    // body z (the axis) vertical, tilted about world y; the wall at x = +radius.
    const Mat3 R = rotation(Vec3::UnitY(), tilt);
    centre = Vec3(radius - h, 0.0, 0.0);
    normal = Vec3(-1.0, 0.0, 0.0);
    cylinder_inside_contact(cyl, Pose{centre, R}, Vec3::Zero(), Vec3::UnitZ(), radius, cp);
  });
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
