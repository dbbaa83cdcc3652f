// Where the column model stops being valid for a case (docs/fluid-builtin.md, "Validity"):
// what `bedsim-fluid check CASE` prints after validating [fluid.builtin]. It reads the
// particles' sizes and densities from the raw [particles.*] and [materials.*] tables (bedsim-dem
// owns and checks them; a table it cannot read here is skipped with a note).
#pragma once

#include <string>

#include <toml++/toml.h>

#include "builtin/builtin_settings.hpp"

namespace bedsim::fluid {

/// Volume of the super-ellipsoid of MODEL.md Eq. 1, m^3 (Jaklic et al. 2000, in Beta
/// functions): V = a b c (2/s1) (2/s2) B(1/s2, 1/s2) B(1/s1, 2/s1 + 1).
/// [in] a, b, c semi-axes (m), s1 axial and s2 cross-section blockiness.
double superellipsoid_volume(double a, double b, double c, double s1, double s2);

/// Minimum-fluidization superficial velocity of Wen & Yu (1966), m/s:
/// Ar = d^3 rho_g (rho_p - rho_g) g / mu^2, Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7,
/// U_mf = Re_mf mu / (rho_g d). [in] d equal-volume diameter (m), rho_p, rho_g (kg/m^3),
/// mu (Pa s), g (m/s^2).
double wen_yu_minimum_fluidization(double d, double rho_p, double rho_g, double mu, double g);

struct ValidityReport {
  std::string text;  // lines to print
  int warnings = 0;  // lines that start with "WARNING"
};

/// The model and its validity limits for the case `root` with settings `s`.
ValidityReport validity_report(const BuiltinSettings& s, const toml::table& root);

}  // namespace bedsim::fluid
