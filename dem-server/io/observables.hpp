// What a run reports about the particles at an output time (the DEM columns of series.csv,
// docs/outputs.md): temperature statistics, the surface temperature an infrared camera above
// the bed sees, heat rates and the energy balance, the orientation distribution, motion.
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include "engine/engine.hpp"

namespace bedsim::dem {

struct TemperatureStats {
  double mean = 0.0, std = 0.0, min = 0.0, max = 0.0;  // K (population standard deviation)
};
TemperatureStats temperature_stats(const Engine& engine);

/// Solid volume fraction of the bed's middle: the particles whose centres lie between the 20th
/// and 80th percentiles of the centres' heights (away from the floor and the free surface),
/// counted whole by their centres, over the section (the cylinder wall's, else the DEM
/// domain's x-y box) times that height. 0 for fewer than 10 particles.
double packing_fraction(const Engine& engine);
/// Height of the bed, m: the 95th percentile of the particle centres' heights above the DEM
/// domain's floor (dem.domain_lo z); its growth over the settled value is the bed expansion.
double bed_height(const Engine& engine);

/// Fractions of particles whose axis (body z) makes an angle with `direction` (folded to
/// 0-90 degrees) in [0, 30), [30, 60), [60, 90]; they sum to 1 (0 for no particles).
std::array<double, 3> orientation_fractions(const Engine& engine, const Vec3& direction);
/// The same as a histogram of `bins` equal bins over 0-90 degrees (fractions).
std::vector<double> orientation_histogram(const Engine& engine, const Vec3& direction, int bins);

/// The top view: a depth buffer over the rectangle [lo, hi] (x, y) with square pixels of side
/// `pixel`; each pixel takes the temperature of the highest particle surface point above it
/// (a vertical ray from above), as an infrared camera looking down the column sees it.
struct SurfaceView {
  double mean = 0.0;  // pixel-area-weighted mean over the covered pixels, K
  double max = 0.0;   // hottest covered pixel, K
  double covered = 0.0;  // fraction of pixels that see a particle
  std::size_t visible_particles = 0;
};
SurfaceView surface_view(const Engine& engine, const Vec3& lo, const Vec3& hi, double pixel);

/// Highest z where the vertical line through (X, Y) meets the particle, or false if it misses.
/// [in] shape, pose; X, Y (m). [out] z (m).
bool top_surface_height(const Shape& shape, const Vec3& x, const Mat3& R, double X, double Y,
                        double& z);

/// The DEM series quantities at the current state (names are the series.csv columns).
std::map<std::string, double> series_values(const Engine& engine, const Vec3& view_lo,
                                            const Vec3& view_hi, double pixel,
                                            double thermal_energy_start);

}  // namespace bedsim::dem
