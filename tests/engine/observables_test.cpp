// The top view an infrared camera over the bed sees (MODEL.md 7.1; docs/validation.md):
// surface_view and top_surface_height against analytic silhouettes and heights; and the line
// the logs and the bench give of where the DEM steps' time went.
#include <gtest/gtest.h>

#include <cmath>

#include "io/observables.hpp"
#include "scene_support.hpp"

namespace bedsim::dem::test {
namespace {

// A sphere of radius 1 mm (type 0) and the paper's cylinder (type 1), no walls, no gravity.
Engine two_shapes() {
  ParticleType sphere{Shape(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0})};
  sphere.name = "sphere";
  ParticleType cylinder{Shape(pin())};
  cylinder.name = "pin";
  const DemSettings s = settings(1e-5, Vec3::Zero(), law(7000, 2000, 0.9, 0.3), law(7000, 2000, 0.9, 0.3),
                                 Vec3(-0.01, -0.01, -0.01), Vec3(0.01, 0.01, 0.01));
  return Engine({steel()}, {sphere, cylinder}, {}, s);
}

// Area of the super-ellipse |x/p|^n + |y/q|^n <= 1: 4 p q Gamma(1 + 1/n)^2 / Gamma(1 + 2/n).
double superellipse_area(double p, double q, double n) {
  return 4.0 * p * q * std::pow(std::tgamma(1.0 + 1.0 / n), 2) / std::tgamma(1.0 + 2.0 / n);
}

// Scenario: vertical lines through a sphere meet it at z0 + sqrt(r^2 - rho^2) (1e-9 m), and
// miss it beyond r; through a tilted cylinder the height is on its surface (F = 1) and no
// point of the cylinder on that line is higher (a dense scan of the line).
TEST(SurfaceView, HeightsOnTheLineAreTheHighestSurfacePoints) {
  const Shape sphere(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0});
  const Vec3 x(1e-3, -2e-3, 5e-3);
  for (double rho : {0.0, 0.3e-3, 0.7e-3, 0.99e-3}) {
    double z = 0.0;
    ASSERT_TRUE(top_surface_height(sphere, x, Mat3::Identity(), x.x() + rho, x.y(), z)) << rho;
    EXPECT_NEAR(z, x.z() + std::sqrt(1e-6 - rho * rho), 1e-9) << rho;
  }
  double z = 0.0;
  EXPECT_FALSE(top_surface_height(sphere, x, Mat3::Identity(), x.x() + 1.01e-3, x.y(), z));

  const Shape cyl(pin());
  const Mat3 R = Eigen::AngleAxisd(0.6, Vec3(1.0, 0.5, 0.2).normalized()).toRotationMatrix();
  const ShapeParams& s = cyl.params();
  const auto F = [&](const Vec3& w) {
    const Vec3 b = R.transpose() * (w - x);
    return std::pow(std::pow(std::abs(b.x() / s.a), s.s2) + std::pow(std::abs(b.y() / s.b), s.s2), s.s1 / s.s2) +
           std::pow(std::abs(b.z() / s.c), s.s1);
  };
  int hits = 0;
  for (double dx : {-2e-3, -0.5e-3, 0.0, 0.8e-3, 2.2e-3}) {
    for (double dy : {-1e-3, 0.0, 0.4e-3}) {
      const double X = x.x() + dx, Y = x.y() + dy;
      const bool hit = top_surface_height(cyl, x, R, X, Y, z);
      double highest = -1.0;
      for (int k = 0; k <= 200000; ++k) {
        const double t = x.z() - 4e-3 + 8e-3 * k / 200000.0;
        if (F(Vec3(X, Y, t)) <= 1.0) highest = t;
      }
      EXPECT_EQ(hit, highest > 0.0) << dx << " " << dy;
      if (!hit || highest < 0.0) continue;
      ++hits;
      EXPECT_NEAR(F(Vec3(X, Y, z)), 1.0, 1e-6) << dx << " " << dy;
      EXPECT_NEAR(z, highest, 4e-8 + 1e-9) << dx << " " << dy;  // the scan's spacing
    }
  }
  EXPECT_GE(hits, 6);
}

// Scenario: a sphere (T 310 K) and a cylinder lying along x (T 350 K) side by side under a
// camera over [-8, 8] x [-8, 8] mm with 0.04 mm pixels. The covered fraction is the two
// silhouettes' area over the view's (the sphere's disc, pi r^2, and the lying cylinder's
// super-ellipse of semi-axes c and a with exponent s1 = 20, since its round section is widest
// at its middle height) within 0.5 %; the mean is their area-weighted temperature (0.05 K);
// the maximum is the cylinder's; both particles are seen. A third, colder particle under the
// sphere is hidden: nothing changes.
TEST(SurfaceView, CoverageAndMeanAreTheAreaWeightedSilhouettes) {
  Engine e = two_shapes();
  const Quat along_x(Eigen::AngleAxisd(0.5 * M_PI, Vec3::UnitY()));  // body z -> world x
  e.add_particle(0, Vec3(-4e-3, 0.0, 0.0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 310.0);
  e.add_particle(1, Vec3(3e-3, 2e-3, 0.0), along_x, Vec3::Zero(), Vec3::Zero(), 350.0);
  const Vec3 lo(-8e-3, -8e-3, 0.0), hi(8e-3, 8e-3, 0.0);
  const SurfaceView v = surface_view(e, lo, hi, 0.04e-3);
  const double a_sphere = M_PI * 1e-6;
  const double a_pin = superellipse_area(3e-3, 1e-3, 20.0);
  const double view = 16e-3 * 16e-3;
  EXPECT_NEAR(v.covered, (a_sphere + a_pin) / view, 0.005 * (a_sphere + a_pin) / view);
  EXPECT_NEAR(v.mean, (310.0 * a_sphere + 350.0 * a_pin) / (a_sphere + a_pin), 0.05);
  EXPECT_EQ(v.max, 350.0);
  EXPECT_EQ(v.visible_particles, 2u);

  e.add_particle(0, Vec3(-4e-3, 0.0, -2.5e-3), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 280.0);
  const SurfaceView hidden = surface_view(e, lo, hi, 0.04e-3);
  EXPECT_EQ(hidden.covered, v.covered);
  EXPECT_EQ(hidden.mean, v.mean);
  EXPECT_EQ(hidden.visible_particles, 2u);
}

// Scenario: a cylinder standing upright (axis vertical) under a hotter one lying across its
// top: the camera sees the standing one's flat end only where the lying one does not cover
// it. Its visible area is its end disc less the circular segment the lying one's silhouette
// covers; the covered area is that plus the lying one's whole silhouette, within 1 %.
TEST(SurfaceView, AParticleOnTopHidesWhatIsUnderIt) {
  Engine e = two_shapes();
  const Quat along_x(Eigen::AngleAxisd(0.5 * M_PI, Vec3::UnitY()));
  e.add_particle(1, Vec3(0.0, 0.0, 0.0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);  // top at 3 mm
  // Lying across, its centre 1.5 mm off the standing one's axis in y: it covers the part of
  // the end disc with y > 0.5 mm (its round section, radius 1 mm, spans y in [0.5, 2.5] mm).
  e.add_particle(1, Vec3(0.0, 1.5e-3, 4.5e-3), along_x, Vec3::Zero(), Vec3::Zero(), 360.0);
  const SurfaceView v = surface_view(e, Vec3(-4e-3, -4e-3, 0.0), Vec3(4e-3, 4e-3, 0.0), 0.02e-3);
  const double r = 1e-3;  // the end disc (the super-ellipse of exponent s2 = 2: a circle)
  const double h = 0.5e-3;
  // The circular segment of the disc above y = h: r^2 acos(h / r) - h sqrt(r^2 - h^2).
  const double segment = r * r * std::acos(h / r) - h * std::sqrt(r * r - h * h);
  const double seen_standing = M_PI * r * r - segment;
  const double seen_lying = superellipse_area(3e-3, 1e-3, 20.0);
  const double view = 8e-3 * 8e-3;
  EXPECT_NEAR(v.covered * view, seen_standing + seen_lying, 0.01 * (seen_standing + seen_lying));
  EXPECT_NEAR(v.mean, (300.0 * seen_standing + 360.0 * seen_lying) / (seen_standing + seen_lying), 0.2);
  EXPECT_EQ(v.visible_particles, 2u);
}

// Scenario: a simple cubic lattice of 1 mm spheres (spacing 2 mm, 10 x 10 in a 20 x 20 mm
// domain, 12 layers), then the same spheres inside a cylinder wall of radius 10 mm.
// Expectation: the packing fraction of the lattice is pi/6 (the solid of the layers
// between the percentile heights over the section times their span) to 1e-12, and with the
// cylinder wall the section is the wall's circle; the bed height is the 95th percentile's layer.
TEST(PackingFraction, SimpleCubicLatticeIsPiOverSix) {
  ParticleType sphere{Shape(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0})};
  sphere.name = "sphere";
  const DemSettings s = settings(1e-5, Vec3::Zero(), law(7000, 2000, 0.9, 0.3), law(7000, 2000, 0.9, 0.3),
                                 Vec3(0, 0, 0), Vec3(0.02, 0.02, 0.03));
  Engine e({steel()}, {sphere}, {}, s);
  for (int k = 0; k < 12; ++k) {
    for (int j = 0; j < 10; ++j) {
      for (int i = 0; i < 10; ++i) {
        e.add_particle(0, Vec3(1e-3 + 2e-3 * i, 1e-3 + 2e-3 * j, 1e-3 + 2e-3 * k), Quat::Identity(),
                       Vec3::Zero(), Vec3::Zero(), 300.0);
      }
    }
  }
  EXPECT_NEAR(packing_fraction(e), M_PI / 6.0, 1e-12);
  // 1200 centres on 12 layers: the 95th percentile (index 1139) is on layer 11, z = 23 mm.
  EXPECT_NEAR(bed_height(e), 23e-3, 1e-15);
  Wall w;
  w.kind = Wall::Kind::CylinderInside;
  w.point = Vec3(0.01, 0.01, 0.0);
  w.radius = 0.01;
  Engine c({steel()}, {sphere}, {w}, s);
  for (std::size_t i = 0; i < e.size(); ++i) {
    c.add_particle(0, e.particles().x[i], Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
  }
  EXPECT_NEAR(packing_fraction(c), M_PI / 6.0 * (0.02 * 0.02) / (M_PI * 0.01 * 0.01), 1e-12);
}

TEST(DescribeTimes, GivesTheTotalAndEachPhasesShare) {
  EngineCounters k;
  k.seconds_pairs = 6.0;
  k.seconds_particles = 2.0;
  k.seconds_list = 1.5;
  k.seconds_integration = 0.5;
  k.list_builds = 42;
  const std::string line = describe_times(k);
  for (const char* part : {"DEM steps 10.0 s", "fluid forcing) 60.0 %", "walls) 20.0 %",
                           "list rebuilds 15.0 % (42 builds)", "integration 5.0 %"}) {
    EXPECT_NE(line.find(part), std::string::npos) << part << " not in: " << line;
  }
  EXPECT_NE(describe_times(EngineCounters{}).find("DEM steps 0.0 s"), std::string::npos);
}

}  // namespace
}  // namespace bedsim::dem::test
