// Random insertion of particles: positions uniform in a box or vertical cylinder, orientations
// uniform on the rotation group (Shoemake, Graphics Gems III, 1992), no overlap with particles
// already there (bounding spheres, then oriented boxes, then the exact narrow phase), each
// particle wholly inside the region. Deterministic for a seed (own uniform doubles from the
// raw 64-bit generator, not std::uniform_real_distribution, whose output is not specified).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "engine/engine.hpp"
#include "io/case_config.hpp"

namespace bedsim::dem {

class InsertionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Inserts spec.count particles of spec.type into the engine. Throws InsertionError naming the
/// type, how many were placed, the region and what to change when the region cannot take them
/// within a bounded number of attempts (never hangs).
/// Returns the number of candidate positions tried.
std::uint64_t insert_particles(Engine& engine, const InsertionSpec& spec);

/// Uniform random unit quaternion from three uniform numbers in [0, 1).
Quat uniform_rotation(double u1, double u2, double u3);

}  // namespace bedsim::dem
