// tetragel-bench: throughput of the solver on the shared benchmark scene (../shared/bench):
// 24,784 spheres of a dense hydrogel-sized ball between two walls, the top one moving down at
// 3 mm/s. Cases:
//   free      tetrapod spheres as free spheres (as LIGGGHTS runs it), central body force
//   rigid     tetrapods as rigid bodies, central body force
//   cohesion  rigid tetrapods with the paper's Table 3a cohesion instead of the central force
//   drainage  cohesion plus the Darcy drag (water through the tetrapods, --permeability) and the
//             pore pressure (K = 1e6 Pa): the implicit drag's cost against its step number
// Prints sphere-steps per second and peak memory (table or --format json).
#include <sys/resource.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "solver/io/scene.h"

namespace {

using Json = nlohmann::json;
using tetragel::Vec3;

struct CsvSphere {
  int type;
  int mol;
  double diameter;
  double density;
  Vec3 position;
};

std::vector<CsvSphere> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::getline(in, line);  // header
  std::vector<CsvSphere> out;
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell[8];
    for (auto& c : cell)
      if (!std::getline(ss, c, ','))
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 8 columns");
    out.push_back({std::stoi(cell[1]),
                   std::stoi(cell[2]),
                   std::stod(cell[3]),
                   std::stod(cell[4]),
                   {std::stod(cell[5]), std::stod(cell[6]), std::stod(cell[7])}});
  }
  return out;
}

Json vec(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }

// Orientation of a tetrapod from its four sphere centres: the rotation that maps the solver's
// template (regular_tetrahedron) onto them (Kabsch). Vertex order is permuted if needed so the
// fit is a proper rotation.
Json orientation_of(std::array<Vec3, 4> p, const Vec3& centre, double xi, double* residual) {
  const auto tmpl = tetragel::regular_tetrahedron(xi);
  auto fit = [&](const std::array<Vec3, 4>& pts, Eigen::Matrix3d& rot) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d a(tmpl[k].x, tmpl[k].y, tmpl[k].z);
      const Vec3 d = pts[k] - centre;
      h += a * Eigen::Vector3d(d.x, d.y, d.z).transpose();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    rot = svd.matrixV() * svd.matrixU().transpose();
    return rot.determinant();
  };
  Eigen::Matrix3d rot;
  if (fit(p, rot) < 0) {
    std::swap(p[2], p[3]);
    fit(p, rot);
  }
  double res = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d a = rot * Eigen::Vector3d(tmpl[k].x, tmpl[k].y, tmpl[k].z);
    const Vec3 d = p[k] - centre;
    res = std::max(res, (a - Eigen::Vector3d(d.x, d.y, d.z)).norm());
  }
  *residual = res;
  const Eigen::Quaterniond q(rot);
  return Json::array({q.w(), q.x(), q.y(), q.z()});
}

Json bench_scene(const std::vector<CsvSphere>& csv, const std::string& mode, std::uint64_t steps,
                 double permeability, double& fit_residual) {
  const double Y = 1e8, nu = 0.3;
  Json s;
  s["time"] = {{"dt", 3.8e-8}, {"steps", steps}, {"sample_every", steps}};
  s["species"] = Json::array(
      {{{"name", "water"}, {"youngs_modulus", Y}, {"poisson_ratio", nu}, {"density", 997.0}},
       {{"name", "tetrapod"}, {"youngs_modulus", Y}, {"poisson_ratio", nu}, {"density", 1723.0}}});
  s["wall_material"] = {{"youngs_modulus", Y}, {"poisson_ratio", nu}};
  const bool drainage = mode == "drainage";  // the cohesion case with drag and pore pressure
  const bool cohesion = mode == "cohesion" || drainage;
  s["models"] = {{"normal", "hertz"},
                 {"tangential", "history"},
                 {"rolling", "epsd2"},
                 {"cohesion", cohesion ? "truncated_harmonic" : "none"}};
  if (drainage) {
    s["models"]["drainage"] = "darcy";
    s["drainage"] = {{"fluid_species", "water"},
                     {"network_species", "tetrapod"},
                     {"permeability", permeability},
                     {"viscosity", 1e-3},
                     {"bulk_modulus", 1e6}};
  }
  auto pair = [&](const char* a, const char* b, double h, double seq) {
    Json p = {
        {"species", {a, b}}, {"restitution", 0.3}, {"friction", 0.7}, {"rolling_friction", 0.8}};
    if (cohesion) p["cohesion"] = {{"h", h}, {"s_eq", seq}, {"s_max", 2.10}};
    return p;
  };
  // Table 3a: h11 233, h22 5.12, h12 1.98 N/m; s_eq 1.98, 1.97, 1.97; s_max 2.10 (1 = tetrapod).
  s["pairs"] =
      Json::array({pair("tetrapod", "tetrapod", 233.0, 1.98), pair("water", "water", 5.12, 1.97),
                   pair("tetrapod", "water", 1.98, 1.97)});
  s["wall_pairs"] = Json::array();
  for (const char* sp : {"water", "tetrapod"})
    s["wall_pairs"].push_back(
        {{"species", sp}, {"restitution", 0.3}, {"friction", 0.4}, {"rolling_friction", 0.8}});
  s["walls"] =
      Json::array({{{"name", "bottom"}, {"point", {0, 0, -1.086682536e-3}}, {"normal", {0, 0, 1}}},
                   {{"name", "top"},
                    {"point", {0, 0, 1.079391533e-3}},
                    {"normal", {0, 0, -1}},
                    {"velocity", {0, 0, -0.003}}}});
  if (!cohesion) s["central_force"] = {{"centre", {0, 0, 0}}, {"acceleration", 1e4}};
  s["neighbor"] = {{"skin", 1.5e-5}};
  s["spheres"] = Json::array();
  const bool rigid = mode != "free";
  std::map<int, std::vector<const CsvSphere*>> bodies;
  double tetra_radius = 0.0;
  for (const CsvSphere& c : csv) {
    if (c.mol != 0 && rigid) {
      bodies[c.mol].push_back(&c);
      tetra_radius = 0.5 * c.diameter;
      continue;
    }
    s["spheres"].push_back({{"species", c.type == 1 ? "water" : "tetrapod"},
                            {"radius", 0.5 * c.diameter},
                            {"position", vec(c.position)}});
  }
  fit_residual = 0.0;
  if (rigid) {
    const double xi = 1.365e-4;
    s["tetrapod"] = {
        {"species", "tetrapod"}, {"sphere_radius", tetra_radius}, {"circumradius", xi}};
    s["tetrapods"] = Json::array();
    for (const auto& [mol, members] : bodies) {
      if (members.size() != 4)
        throw std::runtime_error("tetrapod " + std::to_string(mol) + " has " +
                                 std::to_string(members.size()) + " spheres");
      std::array<Vec3, 4> p;
      Vec3 c{};
      for (int k = 0; k < 4; ++k) {
        p[k] = members[k]->position;
        c += p[k] * 0.25;
      }
      double res = 0.0;
      Json q = orientation_of(p, c, xi, &res);
      fit_residual = std::max(fit_residual, res);
      s["tetrapods"].push_back({{"position", vec(c)}, {"orientation", q}});
    }
  }
  return s;
}

// CPU time of the whole process (all threads): unlike wall time it does not count the time the
// process waits for a core, so it stays meaningful on a machine shared with other jobs.
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// FNV-1a over the bytes of the final sphere state: equal hashes mean bit-identical runs.
std::uint64_t state_hash(const tetragel::SphereArrays& sp) {
  std::uint64_t h = 1469598103934665603ULL;
  auto mix = [&](const std::vector<Vec3>& v) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(v.data());
    for (std::size_t k = 0; k < v.size() * sizeof(Vec3); ++k) h = (h ^ bytes[k]) * 1099511628211ULL;
  };
  mix(sp.position);
  mix(sp.velocity);
  mix(sp.angular_velocity);
  return h;
}

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tetragel-bench: sphere-steps per second on the shared benchmark scene"};
  std::string dir = std::string(TETRAGEL_SOURCE_DIR) + "/../shared/bench";
  std::string mode = "free";
  std::uint64_t steps = 5000;
  int threads = 1;
  std::string format = "table";
  app.add_option("--scene-dir", dir, "folder with dense_particles.csv")->capture_default_str();
  double permeability = 1e-12;
  app.add_option("--case", mode,
                 "free, rigid, cohesion, or drainage (cohesion with the Darcy drag and pore "
                 "pressure, K = 1e6 Pa)")
      ->check(CLI::IsMember({"free", "rigid", "cohesion", "drainage"}))
      ->capture_default_str();
  app.add_option("--permeability", permeability,
                 "drainage case: k [m^2] (the drag step number grows as 1 / k)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--steps", steps, "time steps to time")->capture_default_str();
  app.add_option("--threads", threads, "threads for the force loop")->capture_default_str();
  app.add_option("--format", format, "table or json")->check(CLI::IsMember({"table", "json"}));
  CLI11_PARSE(app, argc, argv);

  try {
    const auto csv = read_csv(dir + "/dense_particles.csv");
    double residual = 0.0;
    const Json scene_json = bench_scene(csv, mode, steps, permeability, residual);
    tetragel::Scene scene = tetragel::load_scene(scene_json, "benchmark scene");
    tetragel::System& sys = scene.system;
    sys.threads = threads;
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = process_cpu_seconds();
    for (std::uint64_t s = 0; s < steps; ++s) sys.step();
    const double cpu_secs = process_cpu_seconds() - cpu0;
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sys.check_health();
    const std::size_t contacts = sys.contact_count();
    double max_speed = 0.0;
    for (const Vec3& v : sys.spheres.velocity) max_speed = std::max(max_speed, tetragel::norm(v));
    const double rate = static_cast<double>(sys.spheres.size() * steps) / secs;
    Json out = {
        {"case", mode},
        {"threads", threads},
        {"spheres", sys.spheres.size()},
        {"tetrapods", sys.tetrapods.size()},
        {"steps", steps},
        {"seconds", secs},
        {"sphere_steps_per_second", rate},
        {"cpu_seconds", cpu_secs},
        {"sphere_steps_per_cpu_second", static_cast<double>(sys.spheres.size() * steps) / cpu_secs},
        {"neighbour_builds", sys.neighbors.builds()},
        {"neighbour_entries", sys.neighbors.entries()},
        {"contacts_per_sphere",
         2.0 * static_cast<double>(contacts) / static_cast<double>(sys.spheres.size())},
        {"top_wall_force_N", sys.walls[1].force.z},
        {"max_sphere_speed_m_s", max_speed},
        {"peak_memory_MiB", static_cast<double>(peak_rss_kib()) / 1024.0},
        {"tetrapod_fit_residual_m", residual},
        {"state_hash", state_hash(sys.spheres)}};
    if (mode == "drainage") {
      out["permeability_m2"] = permeability;
      out["drag_step_number"] = sys.drag_step_number();
      out["drag_solve_iterations_mean"] = sys.drag_solve_stats().mean_iterations();
    }
    if (format == "json") {
      std::printf("%s\n", out.dump(2).c_str());
    } else {
      std::printf(
          "case %-9s threads %d: %zu spheres, %llu steps in %.3f s -> %.3e sphere-steps/s "
          "(CPU %.3f s), peak memory %.1f MiB, %.2f contacts/sphere, %zu neighbour builds\n",
          mode.c_str(), threads, sys.spheres.size(), static_cast<unsigned long long>(steps), secs,
          rate, cpu_secs, out["peak_memory_MiB"].get<double>(),
          out["contacts_per_sphere"].get<double>(), sys.neighbors.builds());
      if (mode == "drainage")
        std::printf(
            "drainage: k = %.3g m^2, drag step number %.3g, %.3g solver iterations per "
            "half kick\n",
            permeability, out["drag_step_number"].get<double>(),
            out["drag_solve_iterations_mean"].get<double>());
      std::printf("final state hash %016llx\n",
                  static_cast<unsigned long long>(out["state_hash"].get<std::uint64_t>()));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tetragel-bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
