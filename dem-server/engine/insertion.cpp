#include "engine/insertion.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>
#include <unordered_map>

#include "contact/obb.hpp"

namespace bedsim::dem {

Quat uniform_rotation(double u1, double u2, double u3) {
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double t2 = 2.0 * M_PI * u2, t3 = 2.0 * M_PI * u3;
  return Quat(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
}

namespace {

/// Uniform double in [0, 1) from the top 53 bits.
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Half extents of the world-axis-aligned box around an oriented box.
Vec3 aabb_half(const Mat3& R, const Vec3& half) { return R.cwiseAbs() * half; }

/// A hash grid of particle indices by centre, for the overlap checks during insertion.
class InsertionGrid {
 public:
  explicit InsertionGrid(double h) : h_(h) {}
  void add(const Vec3& x, std::size_t i) { cells_[key(x, 0, 0, 0)].push_back(i); }
  template <class Fn>
  bool any_near(const Vec3& x, Fn&& fn) const {
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(x, dx, dy, dz));
          if (it == cells_.end()) continue;
          for (std::size_t j : it->second) {
            if (fn(j)) return true;
          }
        }
      }
    }
    return false;
  }

 private:
  std::int64_t key(const Vec3& x, int dx, int dy, int dz) const {
    const auto c = [&](double v, int d) {
      return static_cast<std::int64_t>(std::floor(v / h_)) + d + (1 << 20);
    };
    return (c(x.x(), dx) << 42) | (c(x.y(), dy) << 21) | c(x.z(), dz);
  }
  double h_;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> cells_;
};

}  // namespace

std::uint64_t insert_particles(Engine& engine, const InsertionSpec& spec) {
  if (spec.type >= engine.types().size()) throw InsertionError("insertion: unknown particle type");
  const ParticleType& type = engine.types()[spec.type];
  double r_max = type.bounding_radius;
  for (const ParticleType& t : engine.types()) r_max = std::max(r_max, t.bounding_radius);
  InsertionGrid grid(2.0 * r_max);
  const ParticleArrays& p = engine.particles();
  for (std::size_t i = 0; i < engine.size(); ++i) grid.add(p.x[i], i);

  std::mt19937_64 rng(spec.seed);
  const std::uint64_t max_failures_in_a_row = 20000;
  std::uint64_t tries = 0, failures = 0;
  NarrowPhaseStats stats;
  std::size_t placed = 0;
  const Vec3 span = spec.hi - spec.lo;
  while (placed < spec.count) {
    if (failures >= max_failures_in_a_row) {
      const std::string region =
          spec.region == InsertionSpec::Region::Box
              ? fmt::format("box [{:.4g}, {:.4g}, {:.4g}] .. [{:.4g}, {:.4g}, {:.4g}] m", spec.lo.x(),
                            spec.lo.y(), spec.lo.z(), spec.hi.x(), spec.hi.y(), spec.hi.z())
              : fmt::format("cylinder of radius {:.4g} m, z {:.4g} .. {:.4g} m", spec.radius,
                            spec.lo.z(), spec.hi.z());
      throw InsertionError(fmt::format(
          "insertion of particles '{}': placed {} of {} in the {} before {} attempts in a row "
          "failed; the region is too small for the count: enlarge the insertion region (a "
          "random loose packing holds roughly 20-30 % solid volume) or reduce the count",
          type.name, placed, spec.count, region, max_failures_in_a_row));
    }
    ++tries;
    const Vec3 x = spec.lo + Vec3(uniform(rng) * span.x(), uniform(rng) * span.y(),
                                  uniform(rng) * span.z());
    const double u1 = uniform(rng), u2 = uniform(rng), u3 = uniform(rng);
    const Quat q = spec.fixed_axis ? Quat::FromTwoVectors(Vec3::UnitZ(), spec.axis)
                                   : uniform_rotation(u1, u2, u3);
    const Mat3 R = q.toRotationMatrix();
    const Vec3 half = aabb_half(R, type.half_extents);
    bool inside = true;
    if (spec.region == InsertionSpec::Region::Box) {
      inside = ((x - half).array() >= spec.lo.array()).all() &&
               ((x + half).array() <= spec.hi.array()).all();
    } else {
      const Vec3 rel = x - spec.centre;
      const double r_xy = std::hypot(rel.x(), rel.y());
      // The horizontal reach of the oriented box bounds the particle's.
      inside = r_xy * r_xy <= spec.radius * spec.radius &&
               r_xy + std::hypot(half.x(), half.y()) <= spec.radius &&
               x.z() - half.z() >= spec.lo.z() && x.z() + half.z() <= spec.hi.z();
    }
    if (!inside) {
      ++failures;
      continue;
    }
    const Pose pose{x, R};
    const bool overlaps = grid.any_near(x, [&](std::size_t j) {
      const ParticleType& tj = engine.types()[p.type[j]];
      const double reach = type.bounding_radius + tj.bounding_radius;
      if ((p.x[j] - x).squaredNorm() >= reach * reach) return false;
      std::uint8_t axis = 0;
      const Pose pose_j{p.x[j], p.R[j]};
      if (!obb_overlap(type.half_extents, pose, tj.half_extents, pose_j, axis, 0.0)) {
        return false;
      }
      if (type.clump.active()) {
        // Clumps: their capsules (the centres' segments grown by the radius) hold them; a
        // capsule overlap counts as an overlap (conservative).
        const MultiSphere &A = type.clump, &B = tj.clump;
        const Vec3 ea = R.col(2), eb = p.R[j].col(2);
        const double rsum = A.radius + B.radius;
        return segment_distance2(x + A.z(0) * ea, x + A.z(A.count - 1) * ea,
                                 p.x[j] + B.z(0) * eb, p.x[j] + B.z(B.count - 1) * eb) <
               rsum * rsum;
      }
      WarmStart warm;
      ContactPoint cp;
      return particle_particle(type.shape, pose, tj.shape, pose_j, warm, cp, stats) ==
             ContactStatus::Touching;
    });
    if (overlaps) {
      ++failures;
      continue;
    }
    const Vec3 omega = Vec3::Zero();
    const std::size_t i = engine.add_particle(static_cast<std::uint16_t>(spec.type), x, q,
                                              spec.velocity, omega, spec.temperature);
    grid.add(x, i);
    ++placed;
    failures = 0;
  }
  return tries;
}

}  // namespace bedsim::dem
