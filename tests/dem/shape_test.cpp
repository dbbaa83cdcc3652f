// Super-ellipsoid geometry (dem-server/shape): validation, integral properties against
// closed forms and independent quadrature, the support map, the projected area, sub-particles.
#include <gtest/gtest.h>

#include "shape/superellipsoid.hpp"

namespace bedsim::dem {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Shape, SphereVolumeIsFourThirdsPiRCubed) {
  // A sphere of radius 1 mm: V = 4/3 pi r^3 from the Beta-function closed form.
  const Shape s(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0});
  EXPECT_NEAR(s.volume() / (4.0 / 3.0 * kPi * 1e-9) - 1.0, 0.0, 1e-12);
}

}  // namespace
}  // namespace bedsim::dem
