// Verification group 8 (b): contact history survives neighbour-list rebuilds. The same scene
// with friction and epsd2 rolling (both carry history: tangential spring, rolling spring) is run
// with a tiny skin (the list is rebuilt every few steps and the history must be carried from
// entry to entry by particle pair) and with a huge skin (one list for the whole run, nothing
// carried). The set of interacting pairs and the order of the force sums are the same in both,
// so the trajectories must agree to round-off -- the issue asks for 1e-9 relative. A moving wall
// (the wall's candidate list is rebuilt as it moves) and rigid tetrapods are part of the scene.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <sstream>

#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kRa = 1.0e-3, kRb = 0.7e-3, kRt = 0.5e-3, kXi = 0.8e-3;
constexpr double kW = 10e-3;  // box width

Json settling_scene(double skin) {
  Json s =
      scene(Json::array({species("a", 1.0e7, 0.30, 1000.0), species("b", 2.0e7, 0.40, 1500.0),
                         species("t", 1.0e7, 0.30, 1723.0)}),
            {{"tangential", "history"}, {"rolling", "epsd2"}, {"cohesion", "truncated_harmonic"}},
            1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  const ContactSpec c{.restitution = 0.5, .friction = 0.5, .rolling_friction = 0.1};
  Json bonded = pair("b", "b", c);
  bonded["cohesion"] = {{"h", 20.0}, {"s_eq", 1.98}, {"s_max", 2.10}};
  s["pairs"] = Json::array({pair("a", "a", c), pair("a", "b", c), bonded, pair("a", "t", c),
                            pair("b", "t", c), pair("t", "t", c)});
  s["wall_material"] = {{"youngs_modulus", 1.0e8}, {"poisson_ratio", 0.25}};
  const ContactSpec cw{.restitution = 0.5, .friction = 0.4, .rolling_friction = 0.1};
  s["wall_pairs"] = Json::array({wall_pair("a", cw), wall_pair("b", cw), wall_pair("t", cw)});
  s["walls"] =
      Json::array({wall("floor", {0, 0, 0}, {0, 0, 1}), wall("x_lo", {0, 0, 0}, {1, 0, 0}),
                   wall("x_hi", {kW, 0, 0}, {-1, 0, 0}), wall("y_lo", {0, 0, 0}, {0, 1, 0}),
                   wall("y_hi", {0, kW, 0}, {0, -1, 0}),
                   // The piston comes down at 0.08 m/s from 8 mm.
                   wall("piston", {0, 0, 8e-3}, {0, 0, -1}, {0, 0, -0.08})});
  s["gravity"] = vec({0, 0, -9.81});
  s["neighbor"] = {{"skin", skin}};
  s["tetrapod"] = {{"species", "t"}, {"sphere_radius", kRt}, {"circumradius", kXi}};
  s["tetrapods"] = Json::array();
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto velocity = [&] { return Vec3{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5} * 0.6; };
  // A loose lattice (no initial overlaps), 4 x 4 x 3 sites, one tetrapod every seventh site.
  int site = 0;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i, ++site) {
        const Vec3 x{(i + 0.5) * 2.5e-3, (j + 0.5) * 2.5e-3, 1.2e-3 + k * 2.5e-3};
        if (site % 7 == 3) {
          const Quat q = normalized(Quat{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5});
          s["tetrapods"].push_back({{"position", vec(x)},
                                    {"orientation", Json::array({q.w, q.x, q.y, q.z})},
                                    {"velocity", vec(velocity())},
                                    {"angular_velocity", vec(velocity() * 100.0)}});
        } else {
          const bool a = u(rng) < 0.5;
          s["spheres"].push_back(
              sphere(a ? "a" : "b", a ? kRa : kRb, x, velocity(), velocity() * 100.0));
        }
      }
  return s;
}

struct Trajectory {
  System system;
  std::size_t distinct_contacts = 0;  // pairs seen in contact at some sample
  std::size_t sliding_or_rolling_springs = 0;
  std::size_t piston_contact_steps = 0;
};

Trajectory run(double skin, int steps) {
  Trajectory t{build_system(settling_scene(skin))};
  System& sys = t.system;
  std::set<std::pair<std::uint32_t, std::uint32_t>> seen;
  for (int k = 1; k <= steps; ++k) {
    sys.step();
    if (norm(sys.walls[5].force) > 0.0) ++t.piston_contact_steps;
    if (k % 50) continue;
    const NeighborList& nl = sys.neighbors;
    for (std::size_t i = 0; i + 1 < nl.offsets_.size(); ++i)
      for (std::uint32_t e = nl.offsets_[i]; e < nl.offsets_[i + 1]; ++e)
        if (nl.history_[e].current(sys.epoch()))
          seen.insert({static_cast<std::uint32_t>(i), nl.neighbors_[e]});
  }
  t.distinct_contacts = seen.size();
  for (const ContactHistory& h : sys.neighbors.history_)
    if (h.current(sys.epoch()) && norm(h.shear) > 0.0 && norm(h.rolling) > 0.0)
      ++t.sliding_or_rolling_springs;
  return t;
}

TEST(NeighborHistory, TinySkinAndHugeSkinGiveTheSameTrajectory) {
  const int steps = 15000;
  const Trajectory tiny = run(0.01 * kRt, steps);
  const Trajectory huge = run(30.0 * kRa, steps);
  const System& a = tiny.system;
  const System& b = huge.system;

  // The two runs are what they claim: many rebuilds against a single one.
  EXPECT_GT(a.neighbors.builds(), 10u);
  EXPECT_EQ(b.neighbors.builds(), 1u);
  // And the history mattered: contacts formed during the run (not only the initial ones), and
  // at the end live contacts carry both a tangential and a rolling spring.
  EXPECT_GT(tiny.distinct_contacts, 50u);
  EXPECT_GT(tiny.sliding_or_rolling_springs, 10u);
  EXPECT_EQ(tiny.distinct_contacts, huge.distinct_contacts);
  RecordProperty("builds_tiny_skin", std::to_string(a.neighbors.builds()));
  RecordProperty("distinct_contacts", std::to_string(tiny.distinct_contacts));
  RecordProperty("live_springs_at_end", std::to_string(tiny.sliding_or_rolling_springs));
  RecordProperty("piston_contact_steps", std::to_string(tiny.piston_contact_steps));
  std::ostringstream diff;
  diff << max_distance(a.spheres.position, b.spheres.position);
  RecordProperty("max_position_difference_m", diff.str());
  // The piston met particles.
  EXPECT_GT(tiny.piston_contact_steps, 100u);

  // 1e-9 relative, against the box size for positions and the largest value for velocities.
  const SphereArrays& sa = a.spheres;
  const SphereArrays& sb = b.spheres;
  EXPECT_LT(max_distance(sa.position, sb.position), 1e-9 * kW);
  EXPECT_LT(max_distance(sa.velocity, sb.velocity), 1e-9 * max_norm(sb.velocity));
  EXPECT_LT(max_distance(sa.angular_velocity, sb.angular_velocity),
            1e-9 * max_norm(sb.angular_velocity));
  EXPECT_LT(max_distance(a.tetrapods.angular_momentum, b.tetrapods.angular_momentum),
            1e-9 * max_norm(b.tetrapods.angular_momentum));
  EXPECT_EQ(tiny.piston_contact_steps, huge.piston_contact_steps);
}

}  // namespace
}  // namespace tetragel::test
