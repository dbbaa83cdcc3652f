// The contact force as the gradient of the elastic energy (docs/contact.md, "Common normal").
#include <gtest/gtest.h>

#include <cmath>

#include "contact/narrow_phase.hpp"

namespace bedsim::dem {
namespace {

Mat3 axis_to(const Vec3& axis) {
  return Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
}

// For a spring force k delta n through the contact point c to be conservative, the overlap
// must change with B's pose as d delta / dx_B = -n and d delta / dtheta_B = -(c - x_B) x n.
// Returns the worst mismatch of central finite differences against those, translation (-) and
// rotation (per metre of lever arm).
void gradient_mismatch(const Shape& S, const Pose& pa, const Pose& pb, double& translation,
                       double& rotation) {
  NarrowPhaseStats st;
  ContactPoint c0;
  WarmStart w;
  ASSERT_EQ(particle_particle(S, pa, S, pb, w, c0, st), ContactStatus::Touching);
  auto overlap = [&](const Pose& p) {
    WarmStart ww = w;
    ContactPoint c;
    particle_particle(S, pa, S, p, ww, c, st);
    return c.overlap;
  };
  const double h = 1e-8;
  translation = rotation = 0.0;
  for (int k = 0; k < 3; ++k) {
    Vec3 e = Vec3::Zero();
    e[k] = 1.0;
    Pose p1 = pb, p2 = pb;
    p1.position += h * e;
    p2.position -= h * e;
    translation = std::max(translation, std::abs((overlap(p1) - overlap(p2)) / (2 * h) + c0.normal.dot(e)));
    Pose r1 = pb, r2 = pb;
    r1.rotation = Eigen::AngleAxisd(h, e).toRotationMatrix() * pb.rotation;
    r2.rotation = Eigen::AngleAxisd(-h, e).toRotationMatrix() * pb.rotation;
    const double expected = -((c0.point - pb.position).cross(c0.normal)).dot(e);
    rotation = std::max(rotation, std::abs((overlap(r1) - overlap(r2)) / (2 * h) - expected) / 1e-3);
  }
}

// Scenario: curved contacts (ellipsoids in several poses, the rims and sides of the paper's
// cylinder crossing) at overlaps of 1-2 % of the minor semi-axis: the overlap's derivatives
// equal the normal and the lever arm of the contact point to 1e-6 (finite differences with
// h = 1e-8 m are good to ~1e-7), so the contact force does no net work over an elastic
// collision. With the midway normal and the ray-cast overlap alone they were off by 1e-3.
TEST(ContactEnergy, CurvedContactForceIsTheEnergyGradient) {
  const Shape ellipsoid(ShapeParams{1e-3, 1e-3, 3e-3, 2, 2});
  const Shape cylinder(ShapeParams{1e-3, 1e-3, 3e-3, 20, 2});
  struct Case {
    const char* name;
    const Shape* shape;
    Pose a, b;
  };
  const Case cases[] = {
      {"ellipsoids crossed", &ellipsoid, {Vec3::Zero(), axis_to(Vec3::UnitX())},
       {Vec3(0.1e-3, 0.2e-3, 1.98e-3), axis_to(Vec3::UnitY())}},
      {"ellipsoids T", &ellipsoid, {Vec3::Zero(), axis_to(Vec3::UnitZ())},
       {Vec3(0.2e-3, 0.1e-3, 3.98e-3), axis_to(Vec3::UnitX())}},
      {"ellipsoids tilted", &ellipsoid, {Vec3::Zero(), axis_to(Vec3(1, 0, 0.3))},
       {Vec3(0.3e-3, 0.2e-3, 1.97e-3), axis_to(Vec3(0.2, 1, 0.1))}},
      {"cylinders crossed", &cylinder, {Vec3::Zero(), axis_to(Vec3::UnitX())},
       {Vec3(0.1e-3, 0.2e-3, 1.98e-3), axis_to(Vec3::UnitY())}},
      {"cylinders tilted", &cylinder, {Vec3::Zero(), axis_to(Vec3(1, 0, 0.3))},
       {Vec3(0.3e-3, 0.2e-3, 1.97e-3), axis_to(Vec3(0.2, 1, 0.1))}},
  };
  for (const Case& c : cases) {
    double t = 0.0, r = 0.0;
    gradient_mismatch(*c.shape, c.a, c.b, t, r);
    EXPECT_LT(t, 1e-6) << c.name;
    EXPECT_LT(r, 1e-6) << c.name;
  }
}

}  // namespace
}  // namespace bedsim::dem
