// Aging (docs/mechanisms.md §5): System::scale_stiffness makes the contact laws those of the same
// material `factor` times stiffer. Checked against the same scene built with every Young's
// modulus and cohesion strength times the factor (an independent path: load_scene derives the
// pair constants), and through the pair loop: two overlapping cohesive spheres, held still, feel
// exactly `factor` times the force. RUN.json's mechanisms.aging is checked in
// mechanism_signature_test (a bead run).
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel {
namespace {

using test::Json;
using test::RelativelyNear;

// Two spheres of one species overlapping by `overlap` radii, at rest, bonded (cohesion), with a
// Maxwell element, and a wall pair: every kind of constant scale_stiffness touches.
Json two_spheres(double youngs, double h, double maxwell_k, double overlap, double dt = 1e-8) {
  using namespace test;
  Json s = scene(Json::array({species("net", youngs, 0.3, 1.0e3)}),
                 {{"tangential", "history"},
                  {"rolling", "none"},
                  {"cohesion", "truncated_harmonic"},
                  {"bond_viscosity", "maxwell"}},
                 dt, 0);
  Json p = pair("net", "net", ContactSpec{.restitution = 0.5, .friction = 0.5});
  p["cohesion"] = {{"h", h}, {"s_eq", 1.98}, {"s_max", 2.10}};
  p["maxwell"] = {{"stiffness", maxwell_k}, {"relaxation_time", 1e-3}};
  s["pairs"] = Json::array({p});
  const double r = 1e-4;
  s["spheres"] = Json::array({sphere("net", r, {0, 0, 0}, {0, 0, 0}),
                              sphere("net", r, {(2.0 - overlap) * r, 0, 0}, {0, 0, 0})});
  return s;
}

TEST(MechanismAging, ScaledConstantsAreThoseOfTheStifferMaterial) {
  constexpr double kFactor = 1.37;
  System aged = test::build_system(two_spheres(1e6, 50.0, 20.0, 0.01));
  const System stiff =
      test::build_system(two_spheres(kFactor * 1e6, kFactor * 50.0, kFactor * 20.0, 0.01));
  aged.scale_stiffness(kFactor);
  ASSERT_EQ(aged.pair.size(), stiff.pair.size());
  for (std::size_t k = 0; k < aged.pair.size(); ++k) {
    const PairConstants &a = aged.pair[k], &b = stiff.pair[k];
    EXPECT_TRUE(RelativelyNear(a.hertz.effective_youngs, b.hertz.effective_youngs, 1e-14));
    EXPECT_TRUE(RelativelyNear(a.hertz.effective_shear, b.hertz.effective_shear, 1e-14));
    // The damping factor comes from the restitution: the same material, unchanged.
    EXPECT_EQ(a.hertz.damping_factor, b.hertz.damping_factor);
    EXPECT_TRUE(RelativelyNear(a.cohesion.strength, b.cohesion.strength, 1e-14));
    EXPECT_TRUE(RelativelyNear(a.maxwell.stiffness, b.maxwell.stiffness, 1e-14));
    EXPECT_EQ(a.maxwell.relaxation_time, b.maxwell.relaxation_time);
    EXPECT_EQ(a.cohesion.s_eq, b.cohesion.s_eq);
    EXPECT_EQ(a.tangential.friction, b.tangential.friction);
  }
  ASSERT_EQ(aged.wall_pair.size(), stiff.wall_pair.size());
  for (std::size_t k = 0; k < aged.wall_pair.size(); ++k) {
    EXPECT_TRUE(RelativelyNear(aged.wall_pair[k].hertz.effective_youngs,
                               stiff.wall_pair[k].hertz.effective_youngs, 1e-14));
  }
  EXPECT_THROW(aged.scale_stiffness(0.0), std::invalid_argument);
  EXPECT_THROW(aged.scale_stiffness(-1.0), std::invalid_argument);
}

TEST(MechanismAging, ThePairLoopFeelsTheFactor) {
  // At rest and overlapping by 1 % of a radius, inside the cohesion's equilibrium distance: the
  // Hertz repulsion and the harmonic cohesion both scale with the constants; no velocity, so no
  // damping and no Maxwell strain. One step later (dt 1e-12 s: the spheres move by ~1e-14 of the
  // overlap) the force on each sphere is the factor times the unaged one.
  constexpr double kFactor = 0.8;
  System plain = test::build_system(two_spheres(1e6, 50.0, 20.0, 0.01, 1e-12));
  System aged = test::build_system(two_spheres(1e6, 50.0, 20.0, 0.01, 1e-12));
  // No refresh_neighbors() here: scale_stiffness rebuilds the list's cached constants itself.
  aged.scale_stiffness(kFactor);
  plain.step();
  aged.step();
  const std::size_t right = test::free_row(plain, 1);
  ASSERT_GT(std::abs(plain.spheres.force[right].x), 0.0);
  // The aged spheres moved a factor less in the step: a relative difference of ~(dt^2 k / m),
  // far below the tolerance.
  EXPECT_TRUE(
      RelativelyNear(aged.spheres.force[right].x, kFactor * plain.spheres.force[right].x, 1e-6))
      << aged.spheres.force[right].x << " vs " << plain.spheres.force[right].x;
}

}  // namespace
}  // namespace tetragel
