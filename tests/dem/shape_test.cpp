// Super-ellipsoid geometry (dem-server/shape): validation, integral properties against closed
// forms and an independent quadrature, the support map, the projected-area table, the
// sub-particles and the potential the contact solver uses.
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "shape/superellipsoid.hpp"
#include "test_geometry.hpp"

namespace bedsim::dem {
namespace {

using testref::gauss;
using testref::gauss_profile;
using testref::kPi;

const ShapeParams kPaperCylinder{1e-3, 1e-3, 3e-3, 20.0, 2.0};  // MODEL.md 7.1 / 7.2

// Volume and second moments by direct integration over slices z = c w: the cross-section is
// the s2-superellipse with semi-axes a rho, b rho, rho = (1 - |w|^s1)^(1/s1). For s2 = 2 its
// area and moments are the ellipse's (pi A B, pi A^3 B / 4); otherwise integrate across it.
struct Moments {
  double volume, xx, yy, zz;  // int dV, int x^2 dV, int y^2 dV, int z^2 dV
};

Moments quadrature_moments(const ShapeParams& p) {
  // Cross-section integrals for semi-axes A, B: {area, int x^2, int y^2}.
  auto section = [&](double A, double B, double out[3]) {
    if (p.s2 == 2.0) {
      out[0] = kPi * A * B;
      out[1] = kPi * A * A * A * B / 4.0;
      out[2] = kPi * A * B * B * B / 4.0;
      return;
    }
    // Quarter: x = A u, y in [0, B (1 - u^s2)^(1/s2)].
    auto ymax = [&](double u) {
      return B * std::pow(std::max(0.0, 1.0 - std::pow(u, p.s2)), 1.0 / p.s2);
    };
    out[0] = 4.0 * A * gauss_profile(ymax, p.s2, 40);
    out[1] = 4.0 * A * gauss_profile([&](double u) { return A * A * u * u * ymax(u); }, p.s2, 40);
    out[2] = 4.0 * A *
             gauss_profile(
                 [&](double u) {
                   const double y = ymax(u);
                   return y * y * y / 3.0;
                 },
                 p.s2, 40);
  };
  // One pass over the slices for all four moments (the slice integrals are the cost).
  std::vector<double> w_nodes, w_weights;
  {
    std::vector<double> x, w;
    testref::gauss_legendre(16, x, w);
    const int panels = p.s2 == 2.0 ? 200 : 60;
    const double k = 2.0 * p.s1, h = 1.0 / panels;
    for (int q = 0; q < panels; ++q) {
      for (std::size_t i = 0; i < x.size(); ++i) {
        const double t = (q + 0.5) * h + 0.5 * h * x[i];
        w_nodes.push_back(1.0 - std::pow(1.0 - t, k));
        w_weights.push_back(0.5 * h * w[i] * k * std::pow(1.0 - t, k - 1.0));
      }
    }
  }
  Moments m{0, 0, 0, 0};
  for (std::size_t i = 0; i < w_nodes.size(); ++i) {
    const double w = w_nodes[i];
    const double rho = std::pow(std::max(0.0, 1.0 - std::pow(w, p.s1)), 1.0 / p.s1);
    double sec[3];
    section(p.a * rho, p.b * rho, sec);
    const double z = p.c * w, f = 2.0 * p.c * w_weights[i];
    m.volume += f * sec[0];
    m.xx += f * sec[1];
    m.yy += f * sec[2];
    m.zz += f * z * z * sec[0];
  }
  return m;
}

// Surface of revolution (a = b, s2 = 2): S = 2 * 2 pi int r ds along the meridian
// (r/a)^s1 + (z/c)^s1 = 1, split at the corner r/a = z/c into the side (r as a function of z)
// and the end (z as a function of r), each smooth after the profile substitution.
double revolution_surface(const ShapeParams& p) {
  const double s = p.s1;
  const double corner = std::pow(0.5, 1.0 / s);  // r/a = z/c there
  auto side = [&](double w) {                    // z = c w, r = a (1 - w^s)^(1/s)
    const double base = 1.0 - std::pow(w, s);
    const double r = p.a * std::pow(base, 1.0 / s);
    const double drdz = -p.a / p.c * std::pow(w, s - 1.0) * std::pow(base, 1.0 / s - 1.0);
    return r * std::sqrt(1.0 + drdz * drdz) * p.c;
  };
  auto end = [&](double u) {  // r = a u, z = c (1 - u^s)^(1/s)
    const double base = 1.0 - std::pow(u, s);
    const double dzdr = -p.c / p.a * std::pow(u, s - 1.0) * std::pow(base, 1.0 / s - 1.0);
    return p.a * u * std::sqrt(1.0 + dzdr * dzdr) * p.a;
  };
  return 4.0 * kPi * (gauss(side, 0.0, corner, 400) + gauss(end, 0.0, corner, 400));
}

TEST(ShapeIntegrals, SphereVolumeAndInertiaAreExact) {
  // A sphere of radius 2 mm: V = 4/3 pi r^3 and I = 2/5 m r^2, i.e. 8/15 pi r^5 per density.
  const double r = 2e-3;
  const Shape s(ShapeParams{r, r, r, 2.0, 2.0});
  const double V = 4.0 / 3.0 * kPi * r * r * r, I = 8.0 / 15.0 * kPi * std::pow(r, 5);
  EXPECT_NEAR(s.volume() / V, 1.0, 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.inertia_per_density()[k] / I, 1.0, 1e-12);
  EXPECT_NEAR(s.surface_area() / (4.0 * kPi * r * r), 1.0, 1e-12);
  EXPECT_NEAR(s.equivalent_diameter() / (2.0 * r), 1.0, 1e-12);
  EXPECT_NEAR(s.sphericity(), 1.0, 1e-12);
  EXPECT_TRUE(s.is_sphere());
  EXPECT_TRUE(s.is_ellipsoid());
}

TEST(ShapeIntegrals, EllipsoidVolumeAndInertiaAreExact) {
  // Ellipsoid a, b, c = 1, 2, 3 mm: V = 4/3 pi abc, I_xx = V (b^2 + c^2) / 5 per density.
  const double a = 1e-3, b = 2e-3, c = 3e-3;
  const Shape s(ShapeParams{a, b, c, 2.0, 2.0});
  const double V = 4.0 / 3.0 * kPi * a * b * c;
  EXPECT_NEAR(s.volume() / V, 1.0, 1e-12);
  EXPECT_NEAR(s.inertia_per_density()[0] / (V * (b * b + c * c) / 5.0), 1.0, 1e-12);
  EXPECT_NEAR(s.inertia_per_density()[1] / (V * (a * a + c * c) / 5.0), 1.0, 1e-12);
  EXPECT_NEAR(s.inertia_per_density()[2] / (V * (a * a + b * b) / 5.0), 1.0, 1e-12);
  EXPECT_FALSE(s.is_sphere());
  EXPECT_TRUE(s.is_ellipsoid());
}

TEST(ShapeIntegrals, BlockyShapesMatchSliceQuadrature) {
  // The paper's cylinder, a blunter s1 = 40 one, a long one (c/a = 10) and a box-like
  // cross-section (s2 = 8, a != b): the Beta-function closed forms against integration over
  // slices (tolerance 1e-9; the task asks 1e-6).
  for (const ShapeParams& p :
       {kPaperCylinder, ShapeParams{1e-3, 1e-3, 3e-3, 40.0, 2.0},
        ShapeParams{1e-3, 1e-3, 10e-3, 20.0, 2.0}, ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0},
        ShapeParams{1.5e-3, 1e-3, 2e-3, 3.5, 2.5}}) {
    SCOPED_TRACE(testing::Message() << "s1 = " << p.s1 << ", s2 = " << p.s2 << ", c = " << p.c);
    const Shape s(p);
    const Moments m = quadrature_moments(p);
    EXPECT_NEAR(s.volume() / m.volume, 1.0, 1e-9);
    EXPECT_NEAR(s.inertia_per_density()[0] / (m.yy + m.zz), 1.0, 1e-9);
    EXPECT_NEAR(s.inertia_per_density()[1] / (m.xx + m.zz), 1.0, 1e-9);
    EXPECT_NEAR(s.inertia_per_density()[2] / (m.xx + m.yy), 1.0, 1e-9);
    EXPECT_NEAR(s.equivalent_diameter(), std::cbrt(6.0 * m.volume / kPi), 1e-9 * p.c);
  }
}

TEST(ShapeIntegrals, SpheroidSurfacesMatchClosedForms) {
  // Prolate spheroid (1, 1, 3 mm): S = 2 pi a^2 (1 + c/(a e) asin e), e^2 = 1 - a^2/c^2;
  // oblate (3, 3, 1 mm): S = 2 pi a^2 (1 + (1-e^2)/e atanh e), e^2 = 1 - c^2/a^2.
  {
    const double a = 1e-3, c = 3e-3, e = std::sqrt(1.0 - a * a / (c * c));
    const Shape s(ShapeParams{a, a, c, 2.0, 2.0});
    EXPECT_NEAR(s.surface_area() / (2.0 * kPi * a * a * (1.0 + c / (a * e) * std::asin(e))), 1.0,
                1e-11);
  }
  {
    const double a = 3e-3, c = 1e-3, e = std::sqrt(1.0 - c * c / (a * a));
    const Shape s(ShapeParams{a, a, c, 2.0, 2.0});
    EXPECT_NEAR(s.surface_area() / (2.0 * kPi * a * a * (1.0 + (1.0 - e * e) / e * std::atanh(e))),
                1.0, 1e-11);
  }
}

TEST(ShapeIntegrals, CylinderSurfaceMatchesSurfaceOfRevolution) {
  // Axisymmetric blocky shapes: the octant quadrature against 2 pi int r ds on the meridian.
  for (const ShapeParams& p :
       {kPaperCylinder, ShapeParams{1e-3, 1e-3, 3e-3, 40.0, 2.0},
        ShapeParams{1e-3, 1e-3, 10e-3, 100.0, 2.0}, ShapeParams{2e-3, 2e-3, 1e-3, 7.0, 2.0}}) {
    SCOPED_TRACE(testing::Message() << "s1 = " << p.s1 << ", c = " << p.c);
    const Shape s(p);
    EXPECT_NEAR(s.surface_area() / revolution_surface(p), 1.0, 1e-9);
  }
}

TEST(ShapeIntegrals, SurfaceIsFourTimesTheMeanShadow) {
  // Cauchy's surface-area formula for convex bodies: the shadow averaged over all directions
  // is S/4. An independent check of the (non-axisymmetric) surface quadrature and of the
  // shadow computation: the mean over one octant of directions by Gauss-Legendre in the polar
  // angle theta (weight sin theta) and the azimuth phi, 1e-6.
  const Shape s(ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0});
  const double octant = gauss(
      [&](double theta) {
        return std::sin(theta) *
               gauss(
                   [&](double phi) {
                     const double st = std::sin(theta);
                     return s.projected_area_direct(
                         Vec3(st * std::cos(phi), st * std::sin(phi), std::cos(theta)), 1e-9);
                   },
                   0.0, 0.5 * kPi, 3);
      },
      0.0, 0.5 * kPi, 3);
  const double mean = octant / (0.5 * kPi);  // the octant's solid angle is pi/2
  EXPECT_NEAR(4.0 * mean / s.surface_area(), 1.0, 1e-6);
}

TEST(ShapeIntegrals, PaperCylinderSphericityIsAboutPointEight) {
  // The 2 mm x 6 mm cylinder with s1 = 20: a sharp cylinder gives phi = 0.779; the rounded
  // edges take a little volume and more surface off. Against the independent volume and
  // surface (1e-9), and in the band 0.78-0.82 around the paper's value.
  const Shape s(kPaperCylinder);
  const double V = quadrature_moments(kPaperCylinder).volume;
  const double S = revolution_surface(kPaperCylinder);
  const double d = std::cbrt(6.0 * V / kPi);
  EXPECT_NEAR(s.sphericity() / (kPi * d * d / S), 1.0, 1e-9);
  EXPECT_GT(s.sphericity(), 0.78);
  EXPECT_LT(s.sphericity(), 0.82);
  std::printf("paper cylinder: V = %.6e m3, S = %.6e m2, d_p = %.6e m, phi = %.5f\n", s.volume(),
              s.surface_area(), s.equivalent_diameter(), s.sphericity());
}

TEST(ShapeGeometry, BoundingRadiusEnclosesEverySurfacePoint) {
  // Sphere and ellipsoid exactly (1e-9: the radius is rounded up by 1e-9); the blocky shapes
  // against the farthest point found by dense sampling with zoom refinement: never below it,
  // at most 1e-8 above it.
  EXPECT_NEAR(Shape(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0}).bounding_radius(), 1e-3, 2e-12);
  EXPECT_NEAR(Shape(ShapeParams{1e-3, 2e-3, 3e-3, 2.0, 2.0}).bounding_radius(), 3e-3, 4e-12);
  for (const ShapeParams& p : {kPaperCylinder, ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0},
                               ShapeParams{2e-3, 2e-3, 1e-3, 40.0, 2.0}}) {
    const Shape s(p);
    Vec3 far = Vec3::Zero();
    const double sampled = testref::surface_max([](const Vec3& x) { return x.norm(); }, p.a, p.b,
                                                p.c, p.s1, p.s2, far, 120, 10);
    EXPECT_GE(s.bounding_radius(), sampled);
    EXPECT_LE(s.bounding_radius(), sampled * (1.0 + 1e-8));
    EXPECT_LT(s.bounding_radius(), std::sqrt(p.a * p.a + p.b * p.b + p.c * p.c));
    const Vec3 box = s.half_extents();
    EXPECT_EQ(box, Vec3(p.a, p.b, p.c));
  }
}

TEST(ShapeGeometry, SupportPointIsTheFarthestSurfacePointAlongTheDirection) {
  // For random directions: the support point is on the surface (F = 1 to 1e-13), no sampled
  // surface point reaches further along d (the sampled best with zoom refinement is within
  // 1e-12 m below), and support_value = d . support(d).
  std::mt19937_64 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  for (const ShapeParams& p : {kPaperCylinder, ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0},
                               ShapeParams{1e-3, 1.5e-3, 2e-3, 2.0, 2.0}}) {
    const Shape s(p);
    for (int k = 0; k < 4; ++k) {
      const Vec3 d = Vec3(N(rng), N(rng), N(rng)).normalized();
      const Vec3 x = s.support(d);
      EXPECT_NEAR(testref::inside_outside(x, p.a, p.b, p.c, p.s1, p.s2), 1.0, 1e-13);
      Vec3 best = Vec3::Zero();
      const double sampled = testref::surface_max([&](const Vec3& y) { return d.dot(y); }, p.a, p.b,
                                                  p.c, p.s1, p.s2, best, 100, 10);
      EXPECT_GE(d.dot(x), sampled - 1e-15);
      EXPECT_LE(d.dot(x) - sampled, 1e-12);
      EXPECT_NEAR(s.support_value(d), d.dot(x), 1e-15 * d.dot(x));
      EXPECT_NEAR(s.support_value(2.5 * d), 2.5 * d.dot(x), 1e-15 * d.dot(x));
    }
  }
}

TEST(ShapeProjectedArea, EllipsoidShadowIsTheClosedForm) {
  // Ellipsoid shadow pi sqrt(b^2c^2 nx^2 + a^2c^2 ny^2 + a^2b^2 nz^2): the table-free outline
  // method (1e-9, on a shape with s = 2 + 1e-9 so that the general code runs) and the
  // ellipsoid's own formula (1e-12).
  const double a = 1e-3, b = 2e-3, c = 3e-3;
  const Shape ell(ShapeParams{a, b, c, 2.0, 2.0});
  const Shape almost(ShapeParams{a, b, c, 2.0 + 1e-9, 2.0 + 1e-9});
  std::mt19937_64 rng(2);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int k = 0; k < 20; ++k) {
    const Vec3 n = Vec3(N(rng), N(rng), N(rng)).normalized();
    const double exact = kPi * std::sqrt(b * b * c * c * n[0] * n[0] + a * a * c * c * n[1] * n[1] +
                                         a * a * b * b * n[2] * n[2]);
    EXPECT_NEAR(ell.projected_area(n) / exact, 1.0, 1e-12);
    EXPECT_NEAR(almost.projected_area_direct(n, 1e-10) / exact, 1.0, 1e-8);
  }
  const Shape sphere(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0});
  EXPECT_NEAR(sphere.projected_area(Vec3(0.3, -0.2, 0.9)) / (kPi * 1e-6), 1.0, 1e-12);
  EXPECT_NEAR(sphere.crosswise_sphericity(Vec3(1, 2, 3)), 1.0, 1e-12);
}

TEST(ShapeProjectedArea, TableMatchesTheDirectOutlineWithin1e3) {
  // The paper's cylinder (1-D table over the polar angle) and a box-like particle (2-D
  // table): the interpolated shadow against the direct computation at 1e-10, at 400
  // directions concentrated near the axis and the equator where the near-kinks are.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (const ShapeParams& p : {kPaperCylinder, ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0},
                               ShapeParams{1e-3, 1e-3, 10e-3, 100.0, 2.0}}) {
    const Shape s(p);
    double worst = 0.0;
    for (int k = 0; k < 400; ++k) {
      const double theta = 0.5 * kPi * std::pow(U(rng), k % 2 ? 3.0 : 1.0);
      const double t = k % 3 == 0 ? 0.5 * kPi - theta : theta;
      const double phi = 2.0 * kPi * U(rng);
      const Vec3 n(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t));
      const double direct = s.projected_area_direct(n, 1e-10);
      worst = std::max(worst, std::fabs(s.projected_area(n) / direct - 1.0));
    }
    std::printf("projected-area table, s1 = %g, s2 = %g, c/a = %g: max relative error %.2e\n", p.s1,
                p.s2, p.c / p.a, worst);
    EXPECT_LT(worst, 1e-3);
  }
}

TEST(ShapeProjectedArea, BlockyCylinderShadowApproachesTheSharpCylinder) {
  // For s1 = 100 the shape is a cylinder with edges rounded over ~1 % of its size: its shadow
  // pi a^2 |cos t| + 4 a c sin t within 1 %, and end-on exactly pi a^2 (to 1e-9).
  const double a = 1e-3, c = 3e-3;
  const Shape s(ShapeParams{a, a, c, 100.0, 2.0});
  for (double t : {0.0, 0.2, 0.7, 1.2, 0.5 * kPi}) {
    const Vec3 n(std::sin(t), 0.0, std::cos(t));
    const double sharp = kPi * a * a * std::fabs(std::cos(t)) + 4.0 * a * c * std::sin(t);
    EXPECT_NEAR(s.projected_area_direct(n, 1e-10) / sharp, 1.0, 1e-2);
  }
  EXPECT_NEAR(s.projected_area(Vec3(0, 0, 1)) / (kPi * a * a), 1.0, 1e-9);
  const double dp = s.equivalent_diameter();
  EXPECT_NEAR(s.crosswise_sphericity(Vec3(0, 0, 1)), 0.25 * dp * dp / (a * a), 1e-8);
}

TEST(ShapeSubparticles, SphereSlabsAreSphericalSegments) {
  // A sphere cut in 5 equal slabs: each slab's volume from the spherical-cap formula
  // V(h) = pi h^2 (3r - h) / 3, and its centroid from int z A(z) dz, both exact (1e-12).
  const double r = 1e-3;
  const Shape s(ShapeParams{r, r, r, 2.0, 2.0});
  const std::vector<SubParticle> sub = s.subparticles(5);
  ASSERT_EQ(sub.size(), 5u);
  auto cap = [&](double h) { return kPi * h * h * (3.0 * r - h) / 3.0; };
  auto moment = [&](double z) { return kPi * (r * r * z * z / 2.0 - z * z * z * z / 4.0); };
  double total = 0.0;
  for (int k = 0; k < 5; ++k) {
    const double z0 = -r + 2.0 * r * k / 5, z1 = -r + 2.0 * r * (k + 1) / 5;
    const double V = cap(z1 + r) - cap(z0 + r);
    EXPECT_NEAR(sub[k].volume_fraction, V / s.volume(), 1e-12);
    EXPECT_NEAR(sub[k].z, (moment(z1) - moment(z0)) / V, 1e-15);
    total += sub[k].volume_fraction;
  }
  EXPECT_NEAR(total, 1.0, 1e-14);
}

TEST(ShapeSubparticles, CylinderSlabsMatchSliceQuadrature) {
  // The paper's cylinder in 1, 4 and 7 slabs: fractions (sum 1, symmetric) and centroids
  // against Gauss-Legendre over each slab of the cross-section area (1e-10).
  const Shape s(kPaperCylinder);
  EXPECT_NEAR(s.subparticles(1)[0].volume_fraction, 1.0, 1e-15);
  EXPECT_NEAR(s.subparticles(1)[0].z, 0.0, 1e-18);
  for (int count : {4, 7}) {
    const std::vector<SubParticle> sub = s.subparticles(count);
    const double c = kPaperCylinder.c;
    auto area = [&](double z) {
      return kPi * 1e-6 * std::pow(std::max(0.0, 1.0 - std::pow(std::fabs(z / c), 20.0)), 0.1);
    };
    for (int k = 0; k < count; ++k) {
      const double z0 = -c + 2.0 * c * k / count, z1 = -c + 2.0 * c * (k + 1) / count;
      // The end slabs hold the root singularity of the profile at |z| = c: substitute there.
      double V, M;
      if (k == 0 || k == count - 1) {
        const double inner = k == 0 ? z1 : z0;  // the slab's edge away from the end
        const double sign = k == 0 ? -1.0 : 1.0;
        const double w0 = std::fabs(inner) / c;
        // z = sign c w, w in [w0, 1]; map w = w0 + (1 - w0) u.
        auto f = [&](double u, int power) {
          const double w = w0 + (1.0 - w0) * u;
          return std::pow(sign * c * w, power) * area(c * w) * c * (1.0 - w0);
        };
        V = gauss_profile([&](double u) { return f(u, 0); }, 20.0, 400);
        M = gauss_profile([&](double u) { return f(u, 1); }, 20.0, 400);
      } else {
        V = gauss(area, z0, z1, 200);
        M = gauss([&](double z) { return z * area(z); }, z0, z1, 200);
      }
      EXPECT_NEAR(sub[k].volume_fraction, V / s.volume(), 1e-10);
      EXPECT_NEAR(sub[k].z, M / V, 1e-10 * c);
      EXPECT_NEAR(sub[k].volume_fraction, sub[count - 1 - k].volume_fraction, 1e-14);
    }
  }
  EXPECT_THROW(s.subparticles(0), ShapeError);
}

TEST(ShapeValidation, RejectsBadInputWithAClearMessage) {
  // Zero, negative, infinite or NaN semi-axes and blockiness outside [2, 100] (or NaN) throw
  // a ShapeError (an std::invalid_argument) naming the parameter, its value and the range.
  struct Bad {
    ShapeParams p;
    const char* name;
    const char* expected;
  };
  const double nan = std::nan("");
  for (const Bad& bad : {Bad{{0.0, 1e-3, 1e-3, 2, 2}, "semi-axis a = 0", "> 0"},
                         Bad{{1e-3, -1e-3, 1e-3, 2, 2}, "semi-axis b = -0.001", "> 0"},
                         Bad{{1e-3, 1e-3, nan, 2, 2}, "semi-axis c = nan", "> 0"},
                         Bad{{1e-3, 1e-3, INFINITY, 2, 2}, "semi-axis c = inf", "> 0"},
                         Bad{{1e-3, 1e-3, 1e-3, 1.5, 2}, "blockiness s1 = 1.5", "[2, 100]"},
                         Bad{{1e-3, 1e-3, 1e-3, 20, 101}, "blockiness s2 = 101", "[2, 100]"},
                         Bad{{1e-3, 1e-3, 1e-3, nan, 2}, "blockiness s1 = nan", "[2, 100]"}}) {
    try {
      const Shape s(bad.p);
      ADD_FAILURE() << "accepted " << bad.name;
    } catch (const ShapeError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(bad.name), std::string::npos) << what;
      EXPECT_NE(what.find(bad.expected), std::string::npos) << what;
    }
  }
  EXPECT_NO_THROW(Shape(ShapeParams{1e-3, 1e-3, 1e-3, 100.0, 100.0}));
  const std::invalid_argument* base = nullptr;
  try {
    const Shape s(ShapeParams{-1.0, 1.0, 1.0, 2.0, 2.0});
  } catch (const std::invalid_argument& e) {
    base = &e;
    EXPECT_NE(dynamic_cast<const ShapeError*>(base), nullptr);
  }
}

TEST(ShapePotential, IsTheSignedDistanceForASphere) {
  // G = R (F^(1/s1) - 1) with R = the radius: for a sphere exactly |x| - r, gradient x/|x|.
  const double r = 1.5e-3;
  const Shape s(ShapeParams{r, r, r, 2.0, 2.0});
  const SuperellipsoidPotential& G = s.potential();
  for (const Vec3& x : {Vec3(1e-3, 2e-3, -0.5e-3), Vec3(0, 0, 1e-4), Vec3(-3e-3, 1e-5, 2e-3)}) {
    Vec3 g;
    EXPECT_NEAR(G.value(x, g), x.norm() - r, 1e-18);
    EXPECT_NEAR((g - x.normalized()).norm(), 0.0, 1e-15);
  }
}

TEST(ShapePotential, DerivativesMatchFiniteDifferencesAndHessianIsPositive) {
  // The cylinder's G at random points around its surface: gradient and Hessian against central
  // differences of the direct formula (relative 1e-6), the Hessian positive semi-definite (G
  // is convex) and the integer fast path equal to the std::pow path (s1 + 1e-12) to 1e-10.
  const ShapeParams p = kPaperCylinder;
  const Shape s(p);
  const SuperellipsoidPotential& G = s.potential();
  const SuperellipsoidPotential slow =
      SuperellipsoidPotential::make(p.a, p.b, p.c, p.s1 + 1e-12, p.s2, G.scale);
  auto direct = [&](const Vec3& x) {
    return G.scale *
           (std::pow(testref::inside_outside(x, p.a, p.b, p.c, p.s1, p.s2), 1.0 / p.s1) - 1.0);
  };
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> U(-1.1, 1.1);
  for (int k = 0; k < 300; ++k) {
    const Vec3 x(p.a * U(rng), p.b * U(rng), p.c * U(rng));
    Vec3 g, g_slow;
    Mat3 H, H_slow;
    const double v = G.value(x, g, H);
    EXPECT_NEAR(v, direct(x), 1e-15);
    EXPECT_NEAR(slow.value(x, g_slow, H_slow), v, 1e-10 * G.scale);
    EXPECT_LT((g_slow - g).norm(), 1e-9 * g.norm());
    EXPECT_LT((H_slow - H).norm(), 1e-8 * H.norm() + 1e-6);
    const double h = 1e-7 * p.a;
    for (int i = 0; i < 3; ++i) {
      Vec3 e = Vec3::Zero();
      e[i] = h;
      EXPECT_NEAR(g[i], (direct(x + e) - direct(x - e)) / (2.0 * h), 1e-6 * g.norm());
      Vec3 gp, gm;
      G.value(x + e, gp);
      G.value(x - e, gm);
      const Vec3 col = (gp - gm) / (2.0 * h);
      EXPECT_LT((H.col(i) - col).norm(), 1e-5 * H.norm() + 1e-3);
    }
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(H);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * H.norm());
  }
}

}  // namespace
}  // namespace bedsim::dem
