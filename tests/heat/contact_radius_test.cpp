// Contact-radius models of conduction (MODEL.md Eq. 19-22, docs/heat.md).
#include <gtest/gtest.h>

#include <cmath>

#include "heat/conduction.hpp"

namespace bedsim::dem {
namespace {

// The paper's steel pin resting under its own weight on a neighbour (F_n = m g) with the DEM
// spring k_n = 7000 N/m: quantities computed here independently of the code under test.
struct RestingPin {
  double r = 0.5 * 3.2996e-3;          // equal-volume radius of a 2 x 6 mm cylinder, m
  double E = 194.02e9, nu = 0.3;       // real steel
  double F = 7874.0 * 18.56e-9 * 9.81;  // weight of a pin, N
  double delta = F / 7000.0;           // DEM overlap at that force, m
  double C() const { return (1.0 - nu * nu) / E; }
};

// Scenario: each model returns its own formula: Hertz on the equal-volume spheres with the real
// modulus (Eq. 22), the exact intersection circle of the spheres at the DEM overlap, and the
// Zhou-Yu-Zulli correction. The wall counts as a sphere of infinite radius.
TEST(ContactRadius, EachModelEqualsItsFormula) {
  const RestingPin p;
  const double r_star = p.r / 2.0;
  const double hertz = std::pow(0.75 * r_star * 2.0 * p.C() * p.F, 1.0 / 3.0);
  EXPECT_NEAR(contact_radius(ContactRadiusModel::HertzEquivalentSphere, p.r, p.r, 2.0 * p.C(), p.F, p.delta),
              hertz, 1e-12 * hertz);
  // Intersection circle of two equal spheres at centre distance 2r - delta, by the law of
  // cosines: the half-chord of a circle of radius r cut at distance (2r - delta)/2.
  const double half_distance = (2.0 * p.r - p.delta) / 2.0;
  const double circle = std::sqrt(p.r * p.r - half_distance * half_distance);
  EXPECT_NEAR(contact_radius(ContactRadiusModel::GeometricOverlap, p.r, p.r, 2.0 * p.C(), p.F, p.delta),
              circle, 1e-9 * circle);
  const double E_sim = 3.0 * p.F / (4.0 * std::sqrt(r_star) * std::pow(p.delta, 1.5));
  const double zyz = std::sqrt(r_star * p.delta) * std::pow(E_sim * 2.0 * p.C(), 0.2);
  EXPECT_NEAR(contact_radius(ContactRadiusModel::ZhouYuZulli, p.r, p.r, 2.0 * p.C(), p.F, p.delta),
              zyz, 1e-12 * zyz);
  // Wall: r* = r.
  const double hertz_wall = std::pow(0.75 * p.r * 2.0 * p.C() * p.F, 1.0 / 3.0);
  EXPECT_NEAR(contact_radius(ContactRadiusModel::HertzEquivalentSphere, p.r, 0.0, 2.0 * p.C(), p.F, p.delta),
              hertz_wall, 1e-12 * hertz_wall);
  const double wall_circle = std::sqrt(p.r * p.r - (p.r - p.delta) * (p.r - p.delta));
  EXPECT_NEAR(contact_radius(ContactRadiusModel::GeometricOverlap, p.r, 0.0, 2.0 * p.C(), p.F, p.delta),
              wall_circle, 1e-9 * wall_circle);
  // No force, no contact.
  EXPECT_EQ(contact_radius(ContactRadiusModel::HertzEquivalentSphere, p.r, p.r, 2.0 * p.C(), 0.0, 0.0), 0.0);
}

// Scenario: with the soft DEM spring of the cases the overlap is thousands of times the real
// one, so the overlap radius is far larger than the Hertz radius with the real modulus (the
// paper's point); the Zhou-Yu-Zulli correction, with its exponent 1/5 instead of Hertz's 1/3,
// lands in between. Static Hertz consistency: the Hertz radius at the force equals the Hertz
// radius at the overlap scaled by (E*_sim/E*_real)^(1/3) exactly.
TEST(ContactRadius, ModelsAreOrderedAsPhysicsSays) {
  const RestingPin p;
  const double h = contact_radius(ContactRadiusModel::HertzEquivalentSphere, p.r, p.r, 2.0 * p.C(), p.F, p.delta);
  const double o = contact_radius(ContactRadiusModel::GeometricOverlap, p.r, p.r, 2.0 * p.C(), p.F, p.delta);
  const double z = contact_radius(ContactRadiusModel::ZhouYuZulli, p.r, p.r, 2.0 * p.C(), p.F, p.delta);
  EXPECT_GT(o / h, 5.0);
  EXPECT_GT(z, h);
  EXPECT_LT(z, o);
  const double r_star = p.r / 2.0;
  const double E_sim = 3.0 * p.F / (4.0 * std::sqrt(r_star) * std::pow(p.delta, 1.5));
  EXPECT_NEAR(std::sqrt(r_star * p.delta) * std::cbrt(E_sim * 2.0 * p.C()), h, 1e-12 * h);
}

TEST(ContactRadius, ConductanceFactorIsTheHarmonicForm) {
  EXPECT_DOUBLE_EQ(conduction_factor(16.3, 16.3), 2.0 * 16.3);
  EXPECT_DOUBLE_EQ(conduction_factor(1.0, 3.0), 3.0);  // 4 * 3 / 4
}

}  // namespace
}  // namespace bedsim::dem
