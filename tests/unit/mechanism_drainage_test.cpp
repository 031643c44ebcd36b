// The Darcy interphase drag (solver/contact/laws.h, docs/mechanisms.md): the weight and the
// coefficient against their closed forms; through a System (spheres apart, so the drag is the only
// force): Darcy's force on a fluid sphere in a uniformly moving network, zero total force
// (momentum), negative power equal to the pairwise closed form (dissipation), a tetrapod as the
// network (member rows), the decay of a fluid sphere's relative velocity, and the stability check.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "solver/contact/laws.h"
#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel {
namespace {

using test::Json;
using test::RelativelyNear;

constexpr double kK = 1e-12, kMu = 1e-3, kFactor = 2.0;
constexpr double kRf = 1e-4, kRn = 5e-5;  // fluid and network radii [m]
constexpr double kRho = 1000.0;

TEST(MechanismDrainage, WeightIsSmoothAndCompact) {
  const double rc = 3.0, inv = 1.0 / (rc * rc);
  EXPECT_EQ(contact::drainage_weight(0.0, inv), 1.0);
  EXPECT_EQ(contact::drainage_weight(rc * rc, inv), 0.0);
  EXPECT_EQ(contact::drainage_weight(1.1 * rc * rc, inv), 0.0);
  EXPECT_TRUE(RelativelyNear(contact::drainage_weight(2.25, inv), std::pow(1.0 - 0.25, 2), 1e-15));
  // Zero slope at the range: w(rc - h) = O(h^2).
  const double h = 1e-4 * rc;
  EXPECT_LT(contact::drainage_weight((rc - h) * (rc - h), inv), 1e-7);
  double previous = 1.0;
  for (double r = 0.1; r < rc; r += 0.1) {
    const double w = contact::drainage_weight(r * r, inv);
    EXPECT_LT(w, previous);
    previous = w;
  }
}

TEST(MechanismDrainage, CoefficientIsDarcyPerUnitWeight) {
  const contact::DrainageParams p{kK, kMu, kFactor};
  const double v = 4.0 / 3.0 * std::numbers::pi * kRf * kRf * kRf;
  EXPECT_TRUE(RelativelyNear(contact::drainage_coefficient(p, v, 2.5), kMu / kK * v / 2.5, 1e-15));
  EXPECT_EQ(contact::drainage_coefficient(p, v, 0.0), 0.0);  // no network in range: no drag
  const Vec3 dv{1e-3, -2e-3, 0.5e-3};
  const Vec3 f = contact::drainage_force(3.0, 0.5, dv);
  EXPECT_TRUE(RelativelyNear(f.x, -1.5e-3, 1e-15));
  EXPECT_LT(dot(f, dv), 0.0);  // opposes the relative velocity
}

// Fluid spheres and network spheres (free spheres of species "net"), no contact between any two,
// no cohesion: only the drag acts.
Json drag_scene(const std::vector<Vec3>& fluid, const std::vector<Vec3>& fluid_v,
                const std::vector<Vec3>& net, const std::vector<Vec3>& net_v, double dt = 1e-8) {
  using namespace test;
  Json s = scene(Json::array({species("fluid", 1e8, 0.3, kRho), species("net", 1e8, 0.3, kRho)}),
                 {{"tangential", "history"}, {"rolling", "none"}, {"drainage", "darcy"}}, dt, 0);
  const ContactSpec c{.restitution = 0.5, .friction = 0.5};
  s["pairs"] =
      Json::array({pair("fluid", "fluid", c), pair("fluid", "net", c), pair("net", "net", c)});
  s["drainage"] = {{"fluid_species", "fluid"},
                   {"network_species", "net"},
                   {"permeability", kK},
                   {"viscosity", kMu},
                   {"range_factor", kFactor}};
  for (std::size_t k = 0; k < fluid.size(); ++k)
    s["spheres"].push_back(sphere("fluid", kRf, fluid[k], fluid_v[k]));
  for (std::size_t k = 0; k < net.size(); ++k)
    s["spheres"].push_back(sphere("net", kRn, net[k], net_v[k]));
  return s;
}

double fluid_volume() { return 4.0 / 3.0 * std::numbers::pi * kRf * kRf * kRf; }

TEST(MechanismDrainage, FluidSphereInAUniformNetworkFeelsDarcysForce) {
  // Network spheres at unequal distances (unequal weights), all moving at v_s: the force on the
  // fluid sphere is -(mu / k) V (v_f - v_s) whatever the weights.
  const std::vector<Vec3> net = {
      {1.6e-4, 0, 0}, {0, -2.1e-4, 0}, {0, 0, 2.6e-4}, {-1.9e-4, 1.0e-4, 0}};
  const Vec3 vs{0.01, -0.02, 0.005}, vf{-0.03, 0.01, 0.02};
  System sys =
      test::build_system(drag_scene({{0, 0, 0}}, {vf}, net, std::vector<Vec3>(net.size(), vs)));
  const Vec3 f = sys.spheres.force[test::free_row(sys, 0)];
  const Vec3 expected = (vf - vs) * (-kMu / kK * fluid_volume());
  EXPECT_TRUE(RelativelyNear(f.x, expected.x, 1e-12));
  EXPECT_TRUE(RelativelyNear(f.y, expected.y, 1e-12));
  EXPECT_TRUE(RelativelyNear(f.z, expected.z, 1e-12));
}

TEST(MechanismDrainage, PairForcesConserveMomentumAndDissipate) {
  // A random cloud: total force zero to round-off, power equal to -sum c w |dv|^2 (< 0).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> fluid, fv, net, nv;
  // Fluid on a coarse lattice (no two touch), network spheres between them.
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 2; ++c) {
        fluid.push_back(Vec3{a * 3.0e-4, b * 3.0e-4, c * 3.0e-4});
        fv.push_back(Vec3{u(rng), u(rng), u(rng)} * 0.01);
        net.push_back(
            Vec3{a * 3.0e-4 + 1.5e-4, b * 3.0e-4 + 1.5e-4 + 0.2e-4 * u(rng), c * 3.0e-4 + 1.5e-4});
        nv.push_back(Vec3{u(rng), u(rng), u(rng)} * 0.01);
      }
  System sys = test::build_system(drag_scene(fluid, fv, net, nv));
  const SphereArrays& sp = sys.spheres;
  Vec3 total{};
  double power = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    total += sp.force[i];
    power += dot(sp.force[i], sp.velocity[i]);
    scale += norm(sp.force[i]);
  }
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(norm(total), 1e-13 * scale);
  // Independent pairwise sum: weight sums, coefficients, then -c w |dv|^2 over all pairs.
  const double rc2 = std::pow(kFactor * (kRf + kRn), 2);
  std::vector<double> wsum(fluid.size(), 0.0);
  auto w = [&](const Vec3& a, const Vec3& b) {
    return contact::drainage_weight(norm2(a - b), 1.0 / rc2);
  };
  for (std::size_t a = 0; a < fluid.size(); ++a)
    for (std::size_t b = 0; b < net.size(); ++b) wsum[a] += w(fluid[a], net[b]);
  double expected = 0.0;
  for (std::size_t a = 0; a < fluid.size(); ++a)
    for (std::size_t b = 0; b < net.size(); ++b)
      if (wsum[a] > 0.0)
        expected -=
            kMu / kK * fluid_volume() / wsum[a] * w(fluid[a], net[b]) * norm2(fv[a] - nv[b]);
  EXPECT_LT(power, 0.0);
  EXPECT_TRUE(RelativelyNear(power, expected, 1e-10));
}

TEST(MechanismDrainage, TetrapodMembersAreTheNetwork) {
  // One tetrapod (the network) translating at v_s, one fluid sphere at its centre moving at v_f:
  // Darcy's force on the fluid, the opposite force on the tetrapod body, and no torque on it
  // (the four members sit symmetrically, so the pull through each is the same).
  using namespace test;
  const double circum = 2.5e-4;
  Json s = drag_scene({{0, 0, 0}}, {{0.02, 0, 0}}, {}, {});
  s["tetrapod"] = {{"species", "net"}, {"sphere_radius", kRn}, {"circumradius", circum}};
  s["tetrapods"] = Json::array({{{"position", vec({0, 0, 0})}, {"velocity", vec({-0.01, 0, 0})}}});
  System sys = test::build_system(s);
  const Vec3 expected = Vec3{0.03, 0, 0} * (-kMu / kK * fluid_volume());
  const Vec3 f = sys.spheres.force[test::free_row(sys, 0)];
  EXPECT_TRUE(RelativelyNear(f.x, expected.x, 1e-12));
  EXPECT_TRUE(RelativelyNear(sys.tetrapods.force[0].x, -expected.x, 1e-12));
  EXPECT_LT(norm(sys.tetrapods.torque[0]), 1e-12 * norm(expected) * circum);
}

TEST(MechanismDrainage, RelativeVelocityDecaysAtTheDarcyRate) {
  // A fluid sphere at the centre of a ring of six network spheres at rest (equal weights, so they
  // all move alike): a two-body problem, d(v_f - v_s)/dt = -(mu / (rho k)) (1 + m_f / M) (v_f -
  // v_s) with M the ring's mass. The drag acts on half-step velocities, explicitly: per step the
  // relative velocity is multiplied by (1 - rate dt), here rate dt = 0.023.
  std::vector<Vec3> net, nv;
  for (int k = 0; k < 6; ++k) {
    const double a = k * std::numbers::pi / 3.0;
    net.push_back(Vec3{2.2e-4 * std::cos(a), 2.2e-4 * std::sin(a), 0});
    nv.push_back({});
  }
  const double dt = 1e-8;
  System sys = test::build_system(drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, net, nv, dt));
  const double m_f = kRho * fluid_volume();
  const double m_n = 6.0 * kRho * 4.0 / 3.0 * std::numbers::pi * kRn * kRn * kRn;
  const double rate = kMu / (kRho * kK) * (1.0 + m_f / m_n);
  const int steps = 60;
  for (int n = 0; n < steps; ++n) sys.step();
  const std::size_t f = test::free_row(sys, 0);
  Vec3 vnet{};
  double mnet = 0.0;
  for (std::size_t k = 1; k < 7; ++k) {
    const std::size_t row = test::free_row(sys, k);
    vnet += sys.spheres.velocity[row] * sys.spheres.mass[row];
    mnet += sys.spheres.mass[row];
  }
  const double rel = sys.spheres.velocity[f].x - vnet.x / mnet;
  const double expected = 0.01 * std::exp(-rate * steps * dt);
  // Against the forward-Euler factor; 5 %: the sampled full-step velocity lags the half-step
  // one by half a step (1.2 %), and the exponential differs from it by 1.6 %.
  const double euler = 0.01 * std::pow(1.0 - rate * dt, steps);
  EXPECT_LT(rel, 0.01 * 0.5);  // it decayed (t = 1.4 drag times: e^-1.4 ~ 0.25)
  EXPECT_TRUE(RelativelyNear(rel, euler, 0.05))
      << rel << " vs Euler " << euler << ", exp " << expected;
  // Momentum of the whole system is unchanged.
  double p = 0.0;
  for (std::size_t i = 0; i < sys.spheres.size(); ++i)
    p += sys.spheres.mass[i] * sys.spheres.velocity[i].x;
  EXPECT_TRUE(RelativelyNear(p, m_f * 0.01, 1e-10));
}

TEST(MechanismDrainage, TooStrongADragForTheStepIsRefused) {
  // drag step number of the fluid sphere = dt (mu / k) V / m = dt mu / (rho k); with dt = 1e-8 and
  // k = 1e-12: 1e-8 * 1e-3 / (1e3 * 1e-12) = 0.01. A permeability 100 x lower gives 1 > 0.5.
  System ok =
      test::build_system(drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}}));
  // The network sphere (8x lighter) carries the same drag: its number is 8x larger.
  EXPECT_TRUE(RelativelyNear(ok.drag_step_number(), 0.01 * std::pow(kRf / kRn, 3), 1e-12));
  EXPECT_NO_THROW(ok.check_health());
  System bad = test::build_system(
      drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}}, 5e-7));
  EXPECT_THROW(bad.check_health(), std::runtime_error);
}

TEST(MechanismDrainage, SchemaNeedsTheModelAndTheParametersTogether) {
  Json s = drag_scene({{0, 0, 0}}, {{0, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  s["models"].erase("drainage");
  EXPECT_THROW(test::build_system(s), InputError);
  Json t = drag_scene({{0, 0, 0}}, {{0, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  t["drainage"]["network_species"] = "fluid";
  EXPECT_THROW(test::build_system(t), InputError);
  // Off by default: the same scene without the mechanism has no force at all.
  Json u = drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  u["models"].erase("drainage");
  u.erase("drainage");
  System off = test::build_system(u);
  EXPECT_EQ(norm(off.spheres.force[0]), 0.0);
  EXPECT_EQ(off.drag_step_number(), 0.0);
}

}  // namespace
}  // namespace tetragel
