// The fixed-bed case's pour at full size: 3000 of the paper's cylinders (1 x 1 x 3 mm
// semi-axes, s1 = 20) poured into the 50 mm x 50 mm box settle, none escapes, nothing turns
// NaN, and the bed packs like a poured bed of such cylinders. Takes minutes (about 3.5 min on
// 2 threads of the development VM), so it lives with the integration tests, not under the
// sanitizers.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "engine/insertion.hpp"
#include "io/case_config.hpp"

using namespace bedsim::dem;

namespace {

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

}  // namespace

// Scenario: the case file's own pour (cases/fixed-bed/fixed-bed.toml: region, seed, contact
// law, dt, settle criterion). Expectations:
// * settled (max speed below the case's 0.01 m/s for its 0.05 s) before the case's 3 s limit;
// * zero escaped (every centre inside the box's domain) and every position, velocity and
//   spin finite at every check;
// * the bed voidage, from the centres in the middle 60 % of the bed height over the full
//   cross-section, in [0.36, 0.55]: random packings of cylinders of length/diameter 3 have
//   porosities of about 0.40 (dense) to 0.48 (loose) (Zou & Yu 1996, Powder Technol.
//   88:71-79, Fig. 5), and a box 15 particle diameters wide adds the wall layer's extra
//   voidage (a few per cent, de Klerk 2003, AIChE J. 49:2022); interpenetrating or exploded
//   beds fall outside.
TEST(Pour, ThreeThousandCylindersSettleInTheFixedBedBox) {
  const std::string file = std::string(BEDSIM_SOURCE_DIR) + "/cases/fixed-bed/fixed-bed.toml";
  auto consumed = std::make_shared<bedsim::config::Consumed>();
  DemCase c = read_dem_case(bedsim::config::load_case(file), file, consumed);
  ASSERT_EQ(c.insertions.size(), 1u);
  ASSERT_EQ(c.insertions[0].count, 3000u);
  Engine e = make_engine(c);
  insert_particles(e, c.insertions[0]);
  ASSERT_EQ(e.size(), 3000u);

  const auto t0 = std::chrono::steady_clock::now();
  SettleClock calm(c.settle, c.settings.dt);
  bool settled = false;
  while (e.time() < c.settle.max_time) {
    e.step();
    if (calm.after_step(e.max_speed())) {
      settled = true;
      break;
    }
    if (e.step_count() % 2500 == 0) {
      const ParticleArrays& p = e.particles();
      for (std::size_t i = 0; i < e.size(); ++i) {
        ASSERT_TRUE(finite(p.x[i]) && finite(p.v[i]) && finite(p.omega[i]))
            << "particle " << i << " at t = " << e.time();
      }
      ASSERT_EQ(e.escaped(), 0u) << "at t = " << e.time();
      std::printf("  t = %.3f s, max speed %.3g m/s, %.0f s wall\n", e.time(), e.max_speed(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  EXPECT_TRUE(settled) << "still moving at t = " << e.time() << " s (max speed " << e.max_speed()
                       << " m/s)";
  EXPECT_EQ(e.escaped(), 0u);
  const ParticleArrays& p = e.particles();
  double top = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_TRUE(finite(p.x[i]) && finite(p.v[i]) && finite(p.omega[i])) << "particle " << i;
    top = std::max(top, p.x[i].z());
  }
  const Vec3 lo = c.settings.domain_lo, hi = c.settings.domain_hi;
  const double z0 = 0.2 * top, z1 = 0.8 * top;
  std::size_t inside = 0;
  for (const Vec3& x : p.x) inside += (x.z() >= z0 && x.z() < z1) ? 1 : 0;
  const double volume = c.types.at(0).shape.volume();
  const double voidage = 1.0 - static_cast<double>(inside) * volume / ((hi.x() - lo.x()) * (hi.y() - lo.y()) * (z1 - z0));
  std::printf("  settled at t = %.3f s; bed top (highest centre) %.1f mm; voidage %.3f\n", e.time(),
              1e3 * top, voidage);
  EXPECT_GT(voidage, 0.36);
  EXPECT_LT(voidage, 0.55);
}
