// bedsimFoam on a fixed porous bed: the DEM side prescribes the voidage and, every step, the
// drag coefficient of MODEL.md section 5 from the gas state it received, as a DEM would. The
// steady pressure drop must be the drag law's own (an independent calculation with the
// interstitial velocity u_s / eps), and is compared with Ergun's equation.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "gas_reference.hpp"
#include "sphere_bed.hpp"

namespace bedsim::test {
namespace {

constexpr double kHeight = 0.060;  // m, demo box 20 x 20 x 60 mm

// Spheres (phi = phi_perp = 1), so that Ergun's equation applies without shape factors.
constexpr double kDiameter = 0.003;  // m
constexpr double kVoidage = 0.4;

TEST(FluidBed, SteadyPressureDropIsTheDragLawsAndComparesWithErgun) {
  // Scenario: air at 373 K flows at 2 m/s (superficial) through the demo column filled with
  // a fixed bed of 3 mm spheres at voidage 0.4 (Re_p ~ 280). Each step the test computes
  // Kd = n beta / V_cell = (1 - eps) beta / V_p from the velocity, density and viscosity it
  // received, with beta = 1/2 rho eps^(1-gamma) C_d A |u| (Di Felice, Holzer-Sommerfeld).
  // At steady state the pressure drop must equal H [(1-eps)/V_p beta(u) u + eps rho g] with
  // u = u_s/eps, within 2 %; it is also compared with Ergun (d_p phi = d). An OUTPUT then
  // writes the fields into the case and returns the diagnostics.
  BEDSIM_REQUIRE_FOAM();
  const CaseSettings settings;
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", settings);
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  dem.handshake();

  const SphereBed bed{kDiameter};
  const double dt = 1e-3;
  const int steps = 150;

  pb::FluidToParticle out = dem.step(uniform_input(dem.cells(), 0, 0.0, kVoidage));
  for (int k = 1; k <= steps; ++k) {
    pb::ParticleToFluid input = uniform_input(dem.cells(), k, k * dt, kVoidage);
    bed.fill_exchange(out, input);
    out = dem.step(input);
  }
  // OUTPUT: the fields of this time into the case (ParaView reads the time directory), the
  // last step's diagnostics in the Ack (the orchestrator's series).
  const pb::Ack output = dem.control(pb::Control::KIND_OUTPUT, (scratch.path() / "fluid").string());
  EXPECT_EQ(output.diagnostics().at("dp_inlet_outlet"), diagnostic(out, "dp_inlet_outlet"));
  for (const char* field : {"U", "p", "T", "eps", "rho", "dragCoefficient"}) {
    EXPECT_TRUE(fs::exists(foam_case.dir() / "0.15" / field)) << field;
  }
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();

  const ReferenceAir air;
  const double T = settings.inlet_temperature;
  const double rho = air.rho(T);
  const double mu = ReferenceAir::mu(T);
  const double u = settings.inlet_velocity / kVoidage;
  const double drag_gradient = bed.drag_coefficient(rho, mu, kVoidage, u) * u;
  const double hydrostatic = kVoidage * rho * -settings.gravity_z * kHeight;
  const double expected = drag_gradient * kHeight + hydrostatic;
  const double ergun = ergun_gradient(settings.inlet_velocity, kVoidage, kDiameter, mu, rho);
  const double dp = diagnostic(out, "dp_inlet_outlet");
  const double dp_drag = dp - hydrostatic;

  std::printf(
      "fixed bed: dp = %.2f Pa; drag law %.2f Pa (%+.3f %%); Ergun %.2f Pa: solver %+.1f %%, "
      "drag law itself %+.1f %%\n",
      dp, expected, 100.0 * (dp / expected - 1.0), ergun * kHeight,
      100.0 * (dp_drag / (ergun * kHeight) - 1.0), 100.0 * (drag_gradient / ergun - 1.0));
  EXPECT_NEAR(dp, expected, 0.02 * expected);
  // The 15 % Ergun criterion applies to the drag law, not to the solver: here the law itself
  // departs from Ergun by about 20 % (docs/fluid-openfoam.md). The solver must add no error
  // of its own on top of it.
  EXPECT_NEAR(dp_drag / (ergun * kHeight), drag_gradient / ergun, 0.02 * drag_gradient / ergun);
  const double m_in = diagnostic(out, "mass_flow_in");
  EXPECT_NEAR(diagnostic(out, "mass_flow_out"), m_in, 1e-8 * m_in);
}

}  // namespace
}  // namespace bedsim::test
