// The DEM's part of a case file: materials, particle types and their insertion, walls,
// contact and time-step settings, heat, the fluid coupling's particle-side models, settling.
// Keys are documented in dem_keys() (docs/case-format.md is generated from it).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bedsim/config/reader.hpp"
#include "engine/engine.hpp"

namespace bedsim::dem {

/// Where and how many particles of a type are created (random positions and orientations,
/// without overlap).
struct InsertionSpec {
  std::size_t type = 0;
  std::size_t count = 0;
  enum class Region : std::uint8_t { Box, Cylinder } region = Region::Box;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();  // box corners, or the cylinder's z range in lo.z/hi.z
  Vec3 centre = Vec3::Zero();                 // cylinder axis point (x, y), m
  double radius = 0.0;                        // cylinder radius, m
  double temperature = 0.0;                   // K
  Vec3 velocity = Vec3::Zero();               // m/s
  bool fixed_axis = false;                    // all particles with their axis along `axis`
  Vec3 axis = Vec3::UnitZ();                  // (otherwise uniformly random orientations)
  std::uint64_t seed = 1;
};

/// When a poured bed counts as settled: every particle slower than max_speed for hold_time.
struct SettleSpec {
  bool enabled = false;
  double max_speed = 0.01;  // m/s
  double hold_time = 0.02;  // s
  double max_time = 5.0;    // s: give up (an error) if not settled by then
};

/// The settled criterion kept step by step (the DEM server's settling, the benchmark's beds,
/// the pour test): after each step, after_step() with the step's max speed adds dt to the time spent
/// below max_speed, or resets it; true once that time reaches hold_time.
class SettleClock {
 public:
  SettleClock(const SettleSpec& spec, double dt)
      : max_speed_(spec.max_speed), hold_(spec.hold_time), dt_(dt) {}
  /// [in] max_speed: the fastest particle after the step, m/s.
  bool after_step(double max_speed) {
    calm_ = max_speed < max_speed_ ? calm_ + dt_ : 0.0;
    return settled();
  }
  bool settled() const { return calm_ >= hold_; }
  double calm_time() const { return calm_; }  ///< s below max_speed so far

 private:
  double max_speed_, hold_, dt_;
  double calm_ = 0.0;
};

/// The frozen bed (docs/heat.md "Frozen bed"): once the coupled run has gone on for `after`
/// with every particle slower than max_speed and the gas lifting less than max_lift of the
/// bed's weight, the contact network freezes and only heat is integrated on it, in coupling
/// steps of dt_cfd; the bed thaws (full DEM again) when the lift passes thaw_lift.
struct FrozenBedSpec {
  enum class Mode : std::uint8_t { Off, Auto, On } mode = Mode::Off;
  double after = 0.05;      // s of coupled run before the bed may freeze
  double max_speed = 0.01;  // m/s
  double max_lift = 0.9;    // - (gas force along -g over the bed's weight)
  double thaw_lift = 1.0;   // -
  double dt_cfd = 0.0;      // s, the coupling interval once frozen (whole DEM steps)
  double safety = 0.5;      // the heat step's share of 1 / thermal_rate_max
};

/// Particle-side coupling settings.
struct CouplingSpec {
  double dt_cfd = 0.0;  // s, the coupling interval (a whole number of DEM steps)
  bool drag = true;
  bool buoyancy = true;
  DragReferenceArea drag_area = DragReferenceArea::Projected;
  NusseltCorrelation nusselt = NusseltCorrelation::NonSpherical;
  enum class Sampling : std::uint8_t { Cell } sampling = Sampling::Cell;
};

struct DemCase {
  std::vector<Material> materials;
  std::vector<ParticleType> types;
  std::vector<Wall> walls;
  DemSettings settings;
  std::vector<InsertionSpec> insertions;
  SettleSpec settle;
  CouplingSpec coupling;
  FrozenBedSpec frozen_bed;
  std::vector<std::string> warnings;  // e.g. Biot numbers near the lumped limit
};

/// The documented DEM keys.
const std::vector<config::KeySpec>& dem_keys();

/// The top-level sections the DEM owns.
const std::vector<std::string>& dem_sections();

/// Reads the DEM sections of a parsed case. Throws config::CaseError naming the file, line,
/// key and what was expected. `consumed` collects the keys read (unknown keys of the DEM
/// sections are reported by this function; other sections are left to their owners).
DemCase read_dem_case(const toml::table& root, const std::string& file,
                      const std::shared_ptr<config::Consumed>& consumed);

/// Builds an engine from a case (particles not yet inserted).
Engine make_engine(const DemCase& c);

}  // namespace bedsim::dem
