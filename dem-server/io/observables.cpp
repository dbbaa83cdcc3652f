#include "io/observables.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace bedsim::dem {

TemperatureStats temperature_stats(const Engine& engine) {
  // Welford's update: exact for equal values (a uniform bed has std 0, not round-off).
  TemperatureStats s;
  // The particles' volume-mean temperatures (with radial shells the surface node differs).
  std::vector<double> T(engine.size());
  for (std::size_t i = 0; i < T.size(); ++i) T[i] = engine.mean_temperature(i);
  if (T.empty()) return s;
  double mean = 0.0, m2 = 0.0;
  s.min = T[0];
  s.max = T[0];
  for (std::size_t k = 0; k < T.size(); ++k) {
    const double t = T[k];
    const double delta = t - mean;
    mean += delta / static_cast<double>(k + 1);
    m2 += delta * (t - mean);
    s.min = std::min(s.min, t);
    s.max = std::max(s.max, t);
  }
  s.mean = mean;
  s.std = std::sqrt(std::max(0.0, m2 / static_cast<double>(T.size())));
  return s;
}

std::vector<double> orientation_histogram(const Engine& engine, const Vec3& direction, int bins) {
  std::vector<double> h(static_cast<std::size_t>(bins), 0.0);
  const ParticleArrays& p = engine.particles();
  if (p.size() == 0) return h;
  const Vec3 d = direction.normalized();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double c = std::min(1.0, std::abs(p.R[i].col(2).dot(d)));
    const double deg = std::acos(c) * 180.0 / M_PI;
    int b = static_cast<int>(deg / 90.0 * bins);
    b = std::clamp(b, 0, bins - 1);
    h[static_cast<std::size_t>(b)] += 1.0;
  }
  for (double& v : h) v /= static_cast<double>(p.size());
  return h;
}

namespace {
std::vector<double> sorted_heights(const Engine& engine) {
  const ParticleArrays& p = engine.particles();
  std::vector<double> z(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) z[i] = p.x[i].z();
  std::sort(z.begin(), z.end());
  return z;
}
}  // namespace

double bed_height(const Engine& engine) {
  if (engine.size() == 0) return 0.0;
  const std::vector<double> z = sorted_heights(engine);
  return z[(95 * (z.size() - 1)) / 100] - engine.settings().domain_lo.z();
}

double packing_fraction(const Engine& engine) {
  const ParticleArrays& p = engine.particles();
  if (p.size() < 10) return 0.0;
  const std::vector<double> z = sorted_heights(engine);
  const double z_lo = z[p.size() / 5], z_hi = z[(4 * p.size()) / 5];
  if (!(z_hi > z_lo)) return 0.0;
  double area = 0.0;
  for (const Wall& w : engine.walls()) {
    if (w.kind == Wall::Kind::CylinderInside) area = M_PI * w.radius * w.radius;
  }
  if (area == 0.0) {
    const Vec3 span = engine.settings().domain_hi - engine.settings().domain_lo;
    area = span.x() * span.y();
  }
  double solid = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.x[i].z() >= z_lo && p.x[i].z() < z_hi) solid += engine.types()[p.type[i]].shape.volume();
  }
  return solid / (area * (z_hi - z_lo));
}

std::array<double, 3> orientation_fractions(const Engine& engine, const Vec3& direction) {
  const std::vector<double> h = orientation_histogram(engine, direction, 3);
  return {h[0], h[1], h[2]};
}

namespace {

// F(x) of MODEL.md Eq. 1 in the body frame (not on the hot path).
double shape_function(const ShapeParams& s, const Vec3& x) {
  const double xy = std::pow(std::abs(x.x() / s.a), s.s2) + std::pow(std::abs(x.y() / s.b), s.s2);
  return std::pow(xy, s.s1 / s.s2) + std::pow(std::abs(x.z() / s.c), s.s1);
}

}  // namespace

bool top_surface_height(const Shape& shape, const Vec3& x, const Mat3& R, double X, double Y,
                        double& z) {
  // Along the vertical line the body-frame point is o + t d with t the world height; F is
  // convex along any line, so: minimise it (golden section on the box's height range), miss
  // if the minimum exceeds 1, else bisect for F = 1 between the top and the minimiser.
  const Vec3 half = R.cwiseAbs() * shape.half_extents();
  const double t_lo = x.z() - half.z(), t_hi = x.z() + half.z();
  const Vec3 o = R.transpose() * Vec3(X - x.x(), Y - x.y(), -x.z());
  const Vec3 d = R.transpose() * Vec3::UnitZ();
  const ShapeParams& s = shape.params();
  auto F = [&](double t) { return shape_function(s, o + t * d); };
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = t_lo, b = t_hi;
  double c1 = b - g * (b - a), c2 = a + g * (b - a);
  double f1 = F(c1), f2 = F(c2);
  for (int it = 0; it < 60 && (b - a) > 1e-9 * (t_hi - t_lo); ++it) {
    if (f1 < f2) {
      b = c2;
      c2 = c1;
      f2 = f1;
      c1 = b - g * (b - a);
      f1 = F(c1);
    } else {
      a = c1;
      c1 = c2;
      f1 = f2;
      c2 = a + g * (b - a);
      f2 = F(c2);
    }
    if (std::min(f1, f2) < 1.0) break;
  }
  const double t_min = f1 < f2 ? c1 : c2;
  if (std::min(f1, f2) > 1.0) return false;
  double inside = t_min, outside = t_hi;  // F(inside) <= 1 < F(outside) (top of the box)
  for (int it = 0; it < 60 && outside - inside > 1e-12; ++it) {
    const double mid = 0.5 * (inside + outside);
    (F(mid) <= 1.0 ? inside : outside) = mid;
  }
  z = inside;
  return true;
}

SurfaceView surface_view(const Engine& engine, const Vec3& lo, const Vec3& hi, double pixel) {
  SurfaceView view;
  const ParticleArrays& p = engine.particles();
  const int nx = std::max(1, static_cast<int>(std::round((hi.x() - lo.x()) / pixel)));
  const int ny = std::max(1, static_cast<int>(std::round((hi.y() - lo.y()) / pixel)));
  const double px = (hi.x() - lo.x()) / nx, py = (hi.y() - lo.y()) / ny;
  std::vector<double> depth(static_cast<std::size_t>(nx) * ny, -1e300);
  std::vector<std::int64_t> owner(depth.size(), -1);
  // Highest tops first, so that particles below the current buffer are skipped quickly.
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<Vec3> half(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    half[i] = p.R[i].cwiseAbs() * engine.types()[p.type[i]].shape.half_extents();
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return p.x[a].z() + half[a].z() > p.x[b].z() + half[b].z();
  });
  for (std::size_t i : order) {
    const int i0 = std::max(0, static_cast<int>(std::floor((p.x[i].x() - half[i].x() - lo.x()) / px)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((p.x[i].x() + half[i].x() - lo.x()) / px)));
    const int j0 = std::max(0, static_cast<int>(std::floor((p.x[i].y() - half[i].y() - lo.y()) / py)));
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor((p.x[i].y() + half[i].y() - lo.y()) / py)));
    if (i0 > i1 || j0 > j1) continue;
    const double top = p.x[i].z() + half[i].z();
    double lowest = 1e300;
    for (int j = j0; j <= j1; ++j) {
      for (int k = i0; k <= i1; ++k) lowest = std::min(lowest, depth[static_cast<std::size_t>(j) * nx + k]);
    }
    if (top <= lowest) continue;
    const Shape& shape = engine.types()[p.type[i]].shape;
    for (int j = j0; j <= j1; ++j) {
      for (int k = i0; k <= i1; ++k) {
        const std::size_t pix = static_cast<std::size_t>(j) * nx + k;
        if (top <= depth[pix]) continue;
        double z = 0.0;
        if (top_surface_height(shape, p.x[i], p.R[i], lo.x() + (k + 0.5) * px,
                               lo.y() + (j + 0.5) * py, z) &&
            z > depth[pix]) {
          depth[pix] = z;
          owner[pix] = static_cast<std::int64_t>(i);
        }
      }
    }
  }
  double sum = 0.0;
  std::size_t covered = 0;
  std::vector<char> seen(p.size(), 0);
  for (std::size_t pix = 0; pix < depth.size(); ++pix) {
    if (owner[pix] < 0) continue;
    const double T = p.temperature[static_cast<std::size_t>(owner[pix])];
    sum += T;
    view.max = covered == 0 ? T : std::max(view.max, T);
    ++covered;
    if (!seen[static_cast<std::size_t>(owner[pix])]) {
      seen[static_cast<std::size_t>(owner[pix])] = 1;
      ++view.visible_particles;
    }
  }
  view.covered = static_cast<double>(covered) / static_cast<double>(depth.size());
  view.mean = covered > 0 ? sum / static_cast<double>(covered) : 0.0;
  return view;
}

std::map<std::string, double> series_values(const Engine& engine, const Vec3& view_lo,
                                            const Vec3& view_hi, double pixel,
                                            double thermal_energy_start) {
  std::map<std::string, double> v;
  const TemperatureStats t = temperature_stats(engine);
  v["T_mean"] = t.mean;
  v["T_std"] = t.std;
  v["T_min"] = t.min;
  v["T_max"] = t.max;
  if (pixel > 0.0) {
    const SurfaceView s = surface_view(engine, view_lo, view_hi, pixel);
    v["T_surface_mean"] = s.mean;
    v["T_surface_max"] = s.max;
    v["surface_coverage"] = s.covered;
  }
  const HeatTotals h = engine.heat_totals();
  v["Q_conduction_wall"] = h.wall;
  v["Q_convection"] = h.convection;
  v["Q_particle_sum"] = h.pp_sum;
  const double e = engine.thermal_energy();
  v["E_thermal_change"] = e - thermal_energy_start;
  v["E_wall"] = h.wall_energy;
  v["E_convection"] = h.convection_energy;
  v["E_particle_sum"] = h.pp_energy;
  v["energy_balance_error"] = (e - thermal_energy_start) - (h.wall_energy + h.convection_energy +
                                                            h.pp_energy);
  Vec3 up = -engine.settings().gravity;
  if (!(up.norm() > 0.0)) up = Vec3::UnitZ();
  const std::array<double, 3> f = orientation_fractions(engine, up);
  v["orient_0_30"] = f[0];
  v["orient_30_60"] = f[1];
  v["orient_60_90"] = f[2];
  Vec3 momentum = Vec3::Zero();
  double mass = 0.0;
  const ParticleArrays& p = engine.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double m = engine.types()[p.type[i]].mass;
    momentum += m * p.v[i];
    mass += m;
  }
  v["momentum_x"] = momentum.x();
  v["momentum_y"] = momentum.y();
  v["momentum_z"] = momentum.z();
  v["mass"] = mass;
  v["kinetic_energy"] = engine.kinetic_energy();
  v["max_speed"] = engine.max_speed();
  v["particles"] = static_cast<double>(engine.size());
  v["escaped"] = static_cast<double>(engine.escaped());
  const EngineCounters& c = engine.counters();
  v["contacts"] = static_cast<double>(c.contacts);
  v["wall_contacts"] = static_cast<double>(c.wall_contacts);
  v["coordination_number"] = p.size() > 0 ? 2.0 * static_cast<double>(c.contacts) / static_cast<double>(p.size()) : 0.0;
  v["packing_fraction"] = packing_fraction(engine);
  v["bed_height"] = bed_height(engine);
  v["narrow_fallbacks"] = static_cast<double>(c.narrow.fallback);
  v["narrow_failures"] = static_cast<double>(c.narrow.failures);
  return v;
}

}  // namespace bedsim::dem
