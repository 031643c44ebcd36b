// Verification group 6: with e = 1 and no friction the contact forces are conservative, so a
// dense random assembly of two species of spheres in a closed box of walls keeps its total
// energy (kinetic + Hertz elastic) up to the integrator's error.
//
// What that error is: velocity Verlet does not conserve energy exactly through a Hertz contact,
// whose force ~dn^1.5 is not smooth where the contact opens and closes. A single elastic
// sphere-wall impact at 1 m/s and dt = 0.1 t_Rayleigh (~35 steps per contact) comes back with a
// relative speed error of 5e-5 (sign and size depend on where the contact falls between two
// steps), the same number an independent Python Verlet integration of 4/3 Y* sqrt(r) dn^1.5 gives
// (6.3e-5, 5.6e-5, 4.8e-5 for three start gaps, identical to the solver to three digits). Those
// per-collision errors random-walk over the ~1e5 collisions of a run: at dt = 0.1 t_R the worst
// relative error of this assembly over 5e4 steps is 2.3e-4, at 0.05 t_R over 1e5 steps 4.1e-5,
// at 0.025 t_R 1.0e-5 -- second order in dt. So:
//  - the 1e-4 over 1e5 steps is checked at dt = 0.05 t_R (same runtime budget);
//  - at the production 0.1 t_R the error is bounded by 1e-3 and must shrink by more than 2.5x
//    when dt is halved (4x expected). A bookkeeping error (a contact the force loop misses, a wall
//    counted twice, a non-conservative force) would not shrink with dt.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kRa = 1.0e-3, kRb = 0.7e-3;
constexpr double kSpacing = 2.0e-3;
constexpr int kCells = 7;  // 7 x 7 x 6 = 294 spheres

Json assembly(std::uint64_t seed, double dt_fraction) {
  Json s =
      scene(Json::array({species("a", 1.0e8, 0.30, 1000.0), species("b", 5.0e7, 0.40, 2000.0)}),
            {{"tangential", "none"}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", dt_fraction}, {"steps", 0}};
  const ContactSpec elastic{.restitution = 1.0};
  s["pairs"] =
      Json::array({pair("a", "a", elastic), pair("a", "b", elastic), pair("b", "b", elastic)});
  s["wall_material"] = {{"youngs_modulus", 2.0e8}, {"poisson_ratio", 0.25}};
  s["wall_pairs"] = Json::array({wall_pair("a", elastic), wall_pair("b", elastic)});
  const double lx = kCells * kSpacing, ly = kCells * kSpacing, lz = (kCells - 1) * kSpacing;
  s["walls"] =
      Json::array({wall("x_lo", {0, 0, 0}, {1, 0, 0}), wall("x_hi", {lx, 0, 0}, {-1, 0, 0}),
                   wall("y_lo", {0, 0, 0}, {0, 1, 0}), wall("y_hi", {0, ly, 0}, {0, -1, 0}),
                   wall("z_lo", {0, 0, 0}, {0, 0, 1}), wall("z_hi", {0, 0, lz}, {0, 0, -1})});
  std::mt19937_64 rng(seed);
  // A-A neighbours and A spheres next to a wall start up to ~0.5% of r in overlap.
  std::uniform_real_distribution<double> jitter(-2e-6, 2e-6);
  std::uniform_real_distribution<double> speed(-0.3, 0.3);
  std::bernoulli_distribution big(0.5);
  for (int i = 0; i < kCells; ++i)
    for (int j = 0; j < kCells; ++j)
      for (int k = 0; k < kCells - 1; ++k) {
        // Lattice sites one spacing apart: big-big neighbours and big spheres next to a wall start
        // in (slight) overlap, the rest with gaps.
        const Vec3 x{(i + 0.5) * kSpacing + jitter(rng), (j + 0.5) * kSpacing + jitter(rng),
                     (k + 0.5) * kSpacing + jitter(rng)};
        const Vec3 v{speed(rng), speed(rng), speed(rng)};
        const bool a = big(rng);
        s["spheres"].push_back(sphere(a ? "a" : "b", a ? kRa : kRb, x, v));
      }
  return s;
}

double total_energy(const System& sys) {
  const Energies e = sys.energies();
  return e.kinetic() + e.potential() - e.wall_work;
}

struct EnergyRun {
  double worst = 0.0;  // worst relative energy error over the samples
  std::size_t rebuilds = 0;
  double max_elastic_fraction = 0.0;
  std::size_t initial_contacts = 0;
};

EnergyRun run_assembly(double dt_fraction, std::uint64_t n_steps) {
  System sys = build_system(assembly(20240601, dt_fraction));
  EXPECT_EQ(sys.spheres.size(), 294u);
  EnergyRun r;
  r.initial_contacts = sys.contact_count();
  const double e0 = total_energy(sys);
  const std::size_t builds0 = sys.neighbors.builds();
  for (std::uint64_t k = 1; k <= n_steps; ++k) {
    sys.step();
    if (k % 100) continue;
    const Energies e = sys.energies();
    r.worst = std::max(r.worst, relative_error(total_energy(sys), e0));
    r.max_elastic_fraction = std::max(r.max_elastic_fraction, e.elastic / e0);
  }
  sys.check_health();
  r.rebuilds = sys.neighbors.builds() - builds0;
  return r;
}

TEST(EnergyConservation, ElasticFrictionlessAssemblyInABox) {
  const EnergyRun fine = run_assembly(0.05, 100000);
  // The physics happened: overlapping contacts at the start, spheres crossing cells (many list
  // rebuilds) and colliding (elastic energy at some sample).
  EXPECT_GT(fine.initial_contacts, 20u);
  EXPECT_GT(fine.rebuilds, 50u);
  EXPECT_GT(fine.max_elastic_fraction, 1e-3);
  // Issue requirement: relative drift below 1e-4 over 1e5 steps.
  EXPECT_LT(fine.worst, 1e-4) << "worst relative energy error at dt = 0.05 t_R";
  RecordProperty("worst_relative_energy_error_dt_0_05", std::to_string(fine.worst));

  // The production time step over the same simulated time.
  const EnergyRun coarse = run_assembly(0.1, 50000);
  EXPECT_LT(coarse.worst, 1e-3) << "worst relative energy error at dt = 0.1 t_R";
  EXPECT_GT(coarse.worst / fine.worst, 2.5) << "the error must be the integrator's (O(dt^2))";
  RecordProperty("worst_relative_energy_error_dt_0_1", std::to_string(coarse.worst));
}

}  // namespace
}  // namespace tetragel::test
