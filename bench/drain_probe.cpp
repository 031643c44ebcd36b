// tetragel-drain-probe: does the Biot pore fluid drain a prepared bead as a sphere diffuses?
//
// A measurement program (docs/mechanisms.md §2), not a protocol. It prepares the bead of a RUN.json
// as tetragel-solver would, switches its Biot pore fluid on (with the RUN.json's time scale), fills
// every row with the same fluid content zeta0 and lets it drain through the free surface, with no
// platens. It prints the time at which half of the fluid has left and the interior's mean excess
// pressure has halved. Consolidation theory gives both as c t / a^2 = const, so across bead sizes
// t grows as d^2.
//   --skeleton frozen: the spheres and tetrapods are put back where they were after every step,
//     at rest; the storage is 1/M and c = k M / mu, the diffusion operator on the real packing.
//   --skeleton free: the skeleton swells under the pressure and its stiffness enters the storage.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "solver/protocol/bead_run.h"

namespace {

using namespace tetragel;

int probe(const std::string& run_file, std::uint64_t seed, const std::string& skeleton,
          double zeta0, double max_time);

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Drains a prepared bead's Biot pore fluid from a uniform fluid content"};
  std::string run_file, skeleton = "frozen";
  std::uint64_t seed = 1;
  double zeta0 = 1e-3, max_time = 1.0;
  app.add_option("run", run_file, "RUN.json with a Biot drainage mechanism")->required();
  app.add_option("--seed", seed, "Packing seed");
  app.add_option("--skeleton", skeleton, "frozen or free")
      ->check(CLI::IsMember({"frozen", "free"}));
  app.add_option("--zeta0", zeta0, "Initial fluid content of every row");
  app.add_option("--max-time", max_time,
                 "Simulated time limit [s], sampled 1000 times (the half-times' resolution)");
  CLI11_PARSE(app, argc, argv);
  try {
    return probe(run_file, seed, skeleton, zeta0, max_time);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tetragel-drain-probe: %s\n", e.what());
    return 1;
  }
}

namespace {

int probe(const std::string& run_file, std::uint64_t seed, const std::string& skeleton,
          double zeta0, double max_time) {
  std::ifstream in(run_file);
  if (!in) {
    std::fprintf(stderr, "%s: cannot open\n", run_file.c_str());
    return 2;
  }
  const bead_run::RunSpec spec = bead_run::parse_run(nlohmann::json::parse(in), run_file);
  if (!spec.mechanisms.drainage || spec.mechanisms.drainage_model != "biot") {
    std::fprintf(stderr, "%s: needs mechanisms.drainage with model biot\n", run_file.c_str());
    return 2;
  }
  const bead::Packing packing = bead::generate_packing(bead_run::recipe_for(spec), seed);
  System sys = bead_run::build_system(packing, spec);
  const bead_run::PreparationReport prep =
      bead_run::prepare(sys, packing, spec, [](const std::string&, double) {});
  bead_run::enable_mechanisms(sys, spec);
  sys.compute_forces();  // the reference phi0 and the surface, in the prepared state
  const bool frozen = skeleton == "frozen";
  const SphereArrays spheres0 = sys.spheres;
  const TetrapodArrays tetrapods0 = sys.tetrapods;
  auto freeze = [&] {
    sys.spheres.position = spheres0.position;
    std::fill(sys.spheres.velocity.begin(), sys.spheres.velocity.end(), Vec3{});
    std::fill(sys.spheres.angular_velocity.begin(), sys.spheres.angular_velocity.end(), Vec3{});
    sys.tetrapods.position = tetrapods0.position;
    sys.tetrapods.orientation = tetrapods0.orientation;
    std::fill(sys.tetrapods.velocity.begin(), sys.tetrapods.velocity.end(), Vec3{});
    std::fill(sys.tetrapods.angular_momentum.begin(), sys.tetrapods.angular_momentum.end(), Vec3{});
  };
  const std::size_t n = sys.spheres.size();
  sys.pore_fluid_content.assign(n, zeta0);
  sys.compute_forces();  // the surface rows drain at once

  std::vector<double> omega(n);
  for (std::size_t i = 0; i < n; ++i)
    omega[i] = sphere_volume(sys.spheres.radius[i]) / sys.pore_fluid_reference[i];
  auto interior = [&](double& fluid, double& mean_p) {
    const std::vector<double>& p = sys.pore_fluid_pressure();
    double w = 0.0, pw = 0.0;
    fluid = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (p[i] == 0.0) continue;  // drained
      fluid += omega[i] * sys.pore_fluid_content[i];
      w += omega[i];
      pw += omega[i] * p[i];
    }
    mean_p = w > 0.0 ? pw / w : 0.0;
  };
  double fluid0 = 0.0, p0 = 0.0;
  interior(fluid0, p0);
  const double drained0 = sys.pore_fluid_stats().drained_volume;
  double t_fluid = NAN, t_p = NAN;
  const double t0 = sys.time;
  const auto every = static_cast<std::uint64_t>(std::max(1.0, 1e-3 * max_time / sys.dt));
  while (sys.time - t0 < max_time && (std::isnan(t_fluid) || std::isnan(t_p))) {
    sys.step();
    if (frozen) freeze();
    if (sys.step_count % every != 0) continue;
    double fluid = 0.0, mean_p = 0.0;
    interior(fluid, mean_p);
    const double released = (sys.pore_fluid_stats().drained_volume - drained0) / fluid0;
    if (std::isnan(t_fluid) && released >= 0.5) t_fluid = sys.time - t0;
    if (std::isnan(t_p) && mean_p <= 0.5 * p0) t_p = sys.time - t0;
  }
  const double alpha = spec.mechanisms.time_scale;
  nlohmann::json out = {{"seed", seed},
                        {"skeleton", skeleton},
                        {"diameter_ratio", spec.diameter_ratio},
                        {"lambda", spec.lambda},
                        {"bead_diameter_m", prep.bead_diameter},
                        {"rows", n},
                        {"drained_rows", sys.pore_fluid_stats().drained_rows},
                        {"interior_fluid0_m3", fluid0},
                        {"interior_mean_p0_pa", p0},
                        {"t_half_released_s", t_fluid * alpha},
                        {"t_half_mean_p_s", t_p * alpha},
                        {"time_scale", alpha},
                        {"steps", sys.step_count}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace
