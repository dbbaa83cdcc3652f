// Nusselt correlations (MODEL.md Eq. 26 and its alternatives, docs/heat.md).
#include <gtest/gtest.h>

#include <cmath>

#include "heat/convection.hpp"

namespace bedsim::dem {
namespace {

// Scenario: for a sphere (phi = phi_perp = 1) the non-spherical correlation must stay within
// 10 % of Ranz-Marshall, 2 + 0.6 Re^(1/2) Pr^(1/3), for Re 10-1000 in air (Pr = 0.7); at
// Re = 100 it gives about 6.9 against 7.3 (MODEL.md section 3).
TEST(Nusselt, SphereLimitWithinTenPercentOfRanzMarshall) {
  const double Pr = 0.7;
  for (double Re = 10.0; Re <= 1000.0; Re *= 1.25) {
    const double rm = 2.0 + 0.6 * std::sqrt(Re) * std::cbrt(Pr);
    const double nu = nusselt(NusseltCorrelation::NonSpherical, Re, Pr, 1.0, 1.0, 1.0);
    EXPECT_NEAR(nu / rm, 1.0, 0.10) << "Re = " << Re;
    EXPECT_NEAR(nusselt(NusseltCorrelation::RanzMarshall, Re, Pr, 1.0, 1.0, 1.0), rm, 1e-12 * rm);
  }
  EXPECT_NEAR(nusselt(NusseltCorrelation::NonSpherical, 100.0, 0.7, 1.0, 1.0, 1.0), 6.9, 0.05);
}

// Scenario: the chosen reading stays bounded for every orientation of the paper's cylinder
// (phi = 0.80; phi_perp from 0.72 across the axis to 2.72 along it): Nu within a factor of
// two of the sphere value at Re = 100, whereas the rejected reading with (phi_perp/phi)^7.2
// would give thousands along the axis.
TEST(Nusselt, CylinderReadingStaysBounded) {
  const double Re = 100.0, Pr = 0.7, phi = 0.80;
  const double sphere = nusselt(NusseltCorrelation::NonSpherical, Re, Pr, 1.0, 1.0, 1.0);
  for (double phi_perp : {0.72, 1.0, 1.5, 2.0, 2.72}) {
    const double nu = nusselt(NusseltCorrelation::NonSpherical, Re, Pr, phi, phi_perp, 1.0);
    EXPECT_GT(nu, 0.5 * sphere) << phi_perp;
    EXPECT_LT(nu, 2.0 * sphere) << phi_perp;
  }
  const double rejected = 1.76 + 0.55 * phi * std::cbrt(Pr) * std::sqrt(Re) / std::pow(2.72, 0.075) +
                          0.014 * std::cbrt(Pr) * std::pow(Re, 2.0 / 3.0) * std::pow(2.72 / phi, 7.2);
  EXPECT_GT(rejected, 100.0 * sphere / 10.0);
}

// Scenario: Gunn's correlation at the published reference point: a single sphere (eps = 1) has
// Nu = 2 (1 + 0.7 Re^0.2 Pr^(1/3)) + 0.13 Re^0.7 Pr^(1/3), and its Re -> 0 limit in a bed of
// eps = 0.4 is 7 - 4 + 0.8 = 3.8.
TEST(Nusselt, GunnLimits) {
  const double Re = 50.0, Pr = 0.7;
  const double single = 2.0 * (1.0 + 0.7 * std::pow(Re, 0.2) * std::cbrt(Pr)) + 0.13 * std::pow(Re, 0.7) * std::cbrt(Pr);
  EXPECT_NEAR(nusselt(NusseltCorrelation::Gunn, Re, Pr, 1.0, 1.0, 1.0), single, 1e-12 * single);
  EXPECT_NEAR(nusselt(NusseltCorrelation::Gunn, 0.0, Pr, 1.0, 1.0, 0.4), 3.8, 1e-12);
}

}  // namespace
}  // namespace bedsim::dem
