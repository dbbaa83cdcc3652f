// bedsim-fluid on a fixed porous bed: the DEM side prescribes the voidage and, every step, the
// drag coefficient of MODEL.md section 5 from the gas state it received, as a DEM would. The
// steady pressure drop must be the drag law's own (an independent calculation with the
// interstitial velocity u_s / eps), and is compared with Ergun's equation. An OUTPUT writes the
// gas fields as a legacy-VTK file whose values are the ones sent.
#include <cmath>
#include <cstdio>
#include <sstream>

#include <gtest/gtest.h>

#include "../fluid/sphere_bed.hpp"
#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

// Spheres (phi = phi_perp = 1), so that Ergun's equation applies without shape factors.
constexpr double kDiameter = 0.003;  // m
constexpr double kVoidage = 0.4;

/// The values that follow the line `header` in a legacy-VTK text, `count` of them.
std::vector<double> vtk_values(const std::string& text, const std::string& header,
                               std::size_t count) {
  std::vector<double> values;
  const std::size_t at = text.find(header + "\n");
  if (at == std::string::npos) return values;
  std::istringstream in(text.substr(at + header.size() + 1));
  std::string skip;
  if (header.rfind("SCALARS", 0) == 0) std::getline(in, skip);  // LOOKUP_TABLE default
  double v = 0.0;
  while (values.size() < count && in >> v) values.push_back(v);
  return values;
}

TEST(BuiltinBed, SteadyPressureDropIsTheDragLawsAndComparesWithErgun) {
  // Scenario: air at 373 K flows at 2 m/s (superficial) through the demo column filled with a
  // fixed bed of 3 mm spheres at voidage 0.4 (Re_p ~ 280). Each step the test computes
  // Kd = (1 - eps) beta / V_p from the velocity, density and viscosity it received, with
  // beta = 1/2 rho eps^(1-gamma) C_d A |u| (Di Felice, Holzer-Sommerfeld). At steady state
  // the pressure drop must equal H [(1-eps)/V_p beta(u) u + eps rho g] with u = u_s/eps, within
  // 2 % (bedsimFoam's test); it is also compared with Ergun (d_p phi = d). An OUTPUT then
  // writes the fields and returns the diagnostics of the last step.
  const BuiltinCase settings;
  ScratchDir scratch;
  const fs::path case_file = settings.write(scratch.path());
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_fluid(case_file, dem);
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
  const fs::path fields = scratch.path() / "fluid";
  const pb::Ack output = dem.control(pb::Control::KIND_OUTPUT, fields.string());
  EXPECT_EQ(output.diagnostics().at("dp_inlet_outlet"), diagnostic(out, "dp_inlet_outlet"));
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();

  const ReferenceAir air = builtin_air();
  const double T = settings.inlet_temperature;
  const double rho = air.rho(T);
  const double mu = ReferenceAir::mu(T);
  const double u = settings.inlet_velocity / kVoidage;
  const double drag_gradient = bed.drag_coefficient(rho, mu, kVoidage, u) * u;
  const double hydrostatic = kVoidage * rho * -settings.gravity_z * settings.height;
  const double expected = drag_gradient * settings.height + hydrostatic;
  const double ergun = ergun_gradient(settings.inlet_velocity, kVoidage, kDiameter, mu, rho);
  const double dp = diagnostic(out, "dp_inlet_outlet");
  const double dp_drag = dp - hydrostatic;
  std::printf(
      "fixed bed: dp = %.6f Pa; drag law %.6f Pa (%+.2e %%); Ergun %.2f Pa: solver %+.1f %%, "
      "drag law itself %+.1f %%\n",
      dp, expected, 100.0 * (dp / expected - 1.0), ergun * settings.height,
      100.0 * (dp_drag / (ergun * settings.height) - 1.0), 100.0 * (drag_gradient / ergun - 1.0));
  EXPECT_NEAR(dp, expected, 0.02 * expected);
  // The solver adds no error of its own on top of the drag law (bedsimFoam's test, 2 %).
  EXPECT_NEAR(dp_drag / (ergun * settings.height), drag_gradient / ergun,
              0.02 * drag_gradient / ergun);
  const double m_in = diagnostic(out, "mass_flow_in");
  EXPECT_NEAR(diagnostic(out, "mass_flow_out"), m_in, 1e-12 * m_in);

  // The fields file: the grid of the mesh, and T and U as sent with the last step (17 digits:
  // the same doubles).
  const fs::path vtk = fields / "fluid_00000150.vtk";
  ASSERT_TRUE(fs::exists(vtk)) << output.what();
  const std::string text = read_file(vtk);
  EXPECT_NE(text.find("DATASET STRUCTURED_POINTS\nDIMENSIONS 5 5 13\n"), std::string::npos);
  const std::size_t n = dem.cells();
  EXPECT_NE(text.find("CELL_DATA " + std::to_string(n) + "\n"), std::string::npos);
  const std::vector<double> T_file = vtk_values(text, "SCALARS T double 1", n);
  const std::vector<double> U_file = vtk_values(text, "VECTORS U double", 3 * n);
  const std::vector<double> eps_file = vtk_values(text, "SCALARS eps double 1", n);
  const std::vector<double> p_file = vtk_values(text, "SCALARS p double 1", n);
  ASSERT_EQ(T_file.size(), n);
  ASSERT_EQ(U_file.size(), 3 * n);
  ASSERT_EQ(eps_file.size(), n);
  ASSERT_EQ(p_file.size(), n);
  for (std::size_t c = 0; c < n; ++c) {
    const int ci = static_cast<int>(c);
    EXPECT_EQ(T_file[c], out.temperature(ci)) << "cell " << c;
    EXPECT_EQ(U_file[3 * c + 2], out.velocity(3 * ci + 2)) << "cell " << c;
    EXPECT_EQ(eps_file[c], kVoidage) << "cell " << c;
    // Cell-centre pressure: between the inlet's dp and the outlet's 0, falling with height.
    EXPECT_GT(p_file[c], 0.0);
    EXPECT_LT(p_file[c], dp);
  }
  // The bottom cells' centre sits half a cell above the inlet face: p = dp - (dp/H) dz/2 for
  // the uniform bed (1e-9 relative).
  EXPECT_NEAR(p_file[0], dp * (1.0 - 0.5 / settings.nz), 1e-9 * dp);
}

}  // namespace
}  // namespace bedsim::test
