#include "solver/io/result_file.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <stdexcept>

#include "solver/io/hdf5.h"
#include "solver/version.h"

namespace tetragel {

void TimeSeries::sample(const System& s) {
  n_walls = s.walls.size();
  const Energies e = s.energies();
  time.push_back(s.time);
  kinetic_energy.push_back(e.kinetic());
  potential_energy.push_back(e.potential());
  wall_work.push_back(e.wall_work);
  for (const Wall& w : s.walls) {
    wall_force.insert(wall_force.end(), {w.force.x, w.force.y, w.force.z});
    wall_position.insert(wall_position.end(), {w.point.x, w.point.y, w.point.z});
  }
}

void write_atomically(const std::string& path,
                      const std::function<void(const std::string&)>& write) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  try {
    write(tmp);
    std::filesystem::rename(tmp, path);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
}

namespace {
// Sphere rows in input order: free spheres as given, then the members of each tetrapod.
std::vector<std::size_t> input_order_rows(const System& s) {
  std::vector<std::size_t> rows;
  rows.reserve(s.spheres.size());
  for (std::uint32_t r : s.free_row_of_input) rows.push_back(r);
  for (std::uint32_t b : s.tetrapod_row_of_input)
    for (std::size_t k = 0; k < 4; ++k) rows.push_back(s.n_free + 4 * b + k);
  return rows;
}

std::vector<double> flatten(const std::vector<Vec3>& v, const std::vector<std::size_t>& rows) {
  std::vector<double> out;
  out.reserve(3 * rows.size());
  for (std::size_t i : rows) out.insert(out.end(), {v[i].x, v[i].y, v[i].z});
  return out;
}

template <typename T>
std::vector<T> gather(const std::vector<T>& v, const std::vector<std::size_t>& rows) {
  std::vector<T> out;
  out.reserve(rows.size());
  for (std::size_t i : rows) out.push_back(v[i]);
  return out;
}
}  // namespace

void write_scene_result(const std::string& path, const System& s, const TimeSeries& series,
                        const nlohmann::json& config) {
  write_atomically(path, [&](const std::string& tmp) {
    h5::File f = h5::File::create(tmp);
    f.write_attribute("/", "config", config.dump());
    f.write_attribute("/", "solver_version", kSolverVersion);
    f.write_attribute("/", "solver_build", kSolverBuild);
    f.write_attribute("/", "kind", "scene");

    const SphereArrays& sp = s.spheres;
    const hsize_t n = sp.size();
    const std::vector<std::size_t> rows = input_order_rows(s);
    f.create_group("/final");
    f.write("/final/sphere_position", flatten(sp.position, rows), {n, 3});
    f.write("/final/sphere_velocity", flatten(sp.velocity, rows), {n, 3});
    f.write("/final/sphere_angular_velocity", flatten(sp.angular_velocity, rows), {n, 3});
    f.write("/final/sphere_radius", gather(sp.radius, rows), {n});
    const auto species8 = gather(sp.species, rows);
    f.write("/final/sphere_species", std::vector<std::int64_t>(species8.begin(), species8.end()), {n});
    const TetrapodArrays& t = s.tetrapods;
    const hsize_t m = t.size();
    std::vector<std::size_t> bodies(s.tetrapod_row_of_input.begin(), s.tetrapod_row_of_input.end());
    f.write("/final/tetrapod_position", flatten(t.position, bodies), {m, 3});
    f.write("/final/tetrapod_velocity", flatten(t.velocity, bodies), {m, 3});
    std::vector<double> omega, quat;
    for (std::size_t b : bodies) {
      const Vec3 w = t.angular_momentum[b] * (1.0 / t.inertia);
      omega.insert(omega.end(), {w.x, w.y, w.z});
      const Quat& q = t.orientation[b];
      quat.insert(quat.end(), {q.w, q.x, q.y, q.z});
    }
    f.write("/final/tetrapod_angular_velocity", omega, {m, 3});
    f.write("/final/tetrapod_orientation", quat, {m, 4});

    const hsize_t ts = series.size();
    const hsize_t nw = series.n_walls;
    f.create_group("/series");
    f.write("/series/time", series.time, {ts});
    f.write("/series/kinetic_energy", series.kinetic_energy, {ts});
    f.write("/series/potential_energy", series.potential_energy, {ts});
    f.write("/series/wall_work", series.wall_work, {ts});
    f.write("/series/wall_force", series.wall_force, {ts, nw, 3});
    f.write("/series/wall_position", series.wall_position, {ts, nw, 3});
    std::string names;
    for (const Wall& w : s.walls) names += (names.empty() ? "" : ",") + w.name;
    f.write_attribute("/series", "wall_names", names);
    f.close();
  });
}

}  // namespace tetragel
