#include "io/snapshot.hpp"

#include <filesystem>

namespace bedsim::dem {

std::vector<VtkArray> snapshot_arrays(const Engine& engine) {
  const ParticleArrays& p = engine.particles();
  const std::size_t n = p.size();
  VtkArray id{"id", 1, {}}, type{"type", 1, {}}, vel{"velocity", 3, {}}, speed{"speed", 1, {}},
      omega{"angular_velocity", 3, {}}, axis{"axis", 3, {}}, quat{"orientation", 4, {}},
      semi{"semi_axes", 3, {}}, temp{"temperature", 1, {}}, surface{"surface_temperature", 1, {}},
      heat{"heat_rate", 1, {}};
  for (VtkArray* a : {&id, &type, &vel, &speed, &omega, &axis, &quat, &semi, &temp, &surface, &heat}) {
    a->values.reserve(n * static_cast<std::size_t>(a->components));
  }
  for (std::size_t i = 0; i < n; ++i) {
    id.values.push_back(p.id[i]);
    type.values.push_back(p.type[i]);
    for (int d = 0; d < 3; ++d) {
      vel.values.push_back(p.v[i][d]);
      omega.values.push_back(p.omega[i][d]);
      axis.values.push_back(p.R[i](d, 2));
    }
    speed.values.push_back(p.v[i].norm());
    quat.values.insert(quat.values.end(), {p.q[i].w(), p.q[i].x(), p.q[i].y(), p.q[i].z()});
    const ShapeParams& s = engine.types()[p.type[i]].shape.params();
    semi.values.insert(semi.values.end(), {s.a, s.b, s.c});
    temp.values.push_back(engine.mean_temperature(i));  // the volume mean (with shells)
    surface.values.push_back(p.temperature[i]);
    heat.values.push_back(p.q_total[i]);
  }
  return {id, type, vel, speed, omega, axis, quat, semi, temp, surface, heat};
}

void SnapshotWriter::write(const Engine& engine, const std::string& path, double time) {
  const std::filesystem::path file(path);
  const std::filesystem::path dir = file.parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir);
  write_vtp(path, engine.particles().x, snapshot_arrays(engine));
  const std::string pvd = (dir / "particles.pvd").string();
  auto& collection = collections_[pvd];
  if (!collection) {
    collection = std::make_unique<PvdCollection>(pvd);
    collection->load(time - 1e-12);  // keep what an earlier (resumed) run wrote before now
  }
  collection->add(time, file.filename().string());
}

}  // namespace bedsim::dem
