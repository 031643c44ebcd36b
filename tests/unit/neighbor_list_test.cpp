// Verification group 8 (a): the neighbour list and the pair and wall loops against an O(N^2)
// brute force written here from the law functions. Frictionless and without rolling, so the
// forces are a function of the current positions and velocities only (no history), with normal
// damping (e < 1) and cohesion, two species of free spheres and rigid tetrapods (whose member
// spheres must not interact with each other), and a moving wall.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "solver/contact/laws.h"
#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kRa = 1.0e-3, kRb = 0.6e-3, kRt = 0.5e-3, kXi = 0.9e-3;
constexpr double kBox = 12e-3;

Json random_assembly(std::uint64_t seed, double skin, double ceiling_speed) {
  Json s = scene(Json::array({species("a", 1.0e8, 0.30, 1000.0), species("b", 5.0e7, 0.45, 1500.0),
                              species("t", 2.0e8, 0.25, 1723.0)}),
                 {{"tangential", "none"}, {"rolling", "none"}, {"cohesion", "truncated_harmonic"}},
                 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  auto with_bond = [](Json p, double h, double s_eq, double s_max) {
    p["cohesion"] = {{"h", h}, {"s_eq", s_eq}, {"s_max", s_max}};
    return p;
  };
  s["pairs"] = Json::array({pair("a", "a", {.restitution = 0.6}),
                            with_bond(pair("a", "b", {.restitution = 0.4}), 50.0, 1.98, 2.10),
                            with_bond(pair("b", "b", {.restitution = 0.3}), 20.0, 1.97, 2.15),
                            pair("a", "t", {.restitution = 0.7}),
                            with_bond(pair("b", "t", {.restitution = 0.5}), 5.0, 1.99, 2.05),
                            with_bond(pair("t", "t", {.restitution = 0.3}), 100.0, 1.98, 2.10)});
  s["wall_material"] = {{"youngs_modulus", 2.0e8}, {"poisson_ratio", 0.25}};
  s["wall_pairs"] =
      Json::array({wall_pair("a", {.restitution = 0.5}), wall_pair("b", {.restitution = 0.9}),
                   wall_pair("t", {.restitution = 0.3})});
  s["walls"] = Json::array({wall("floor", {0, 0, 0}, {0, 0, 1}),
                            wall("ceiling", {0, 0, kBox}, {0, 0, -1}, {0, 0, -ceiling_speed}),
                            wall("side", {0, 0, 0}, {1, 0, 0})});
  s["gravity"] = vec({0, 0, -9.81});
  s["neighbor"] = {{"skin", skin}};
  s["tetrapod"] = {{"species", "t"}, {"sphere_radius", kRt}, {"circumradius", kXi}};
  s["tetrapods"] = Json::array();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto point = [&](double margin) {
    return Vec3{margin * 0.98 + u(rng) * (kBox - 1.96 * margin),
                margin * 0.98 + u(rng) * (kBox - 1.96 * margin),
                margin * 0.98 + u(rng) * (kBox - 1.96 * margin)};
  };
  auto velocity = [&] { return Vec3{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5}; };
  // Random sequential placement allowing overlaps up to 3% of the smaller radius, so that there
  // are contacts (repulsive and cohesive) but no explosion.
  std::vector<std::pair<Vec3, double>> placed;
  auto fits = [&](const Vec3& x, double r) {
    for (const auto& [y, ry] : placed)
      if (norm(x - y) < r + ry - 0.03 * std::min(r, ry)) return false;
    return true;
  };
  int spheres = 0;
  while (spheres < 160) {
    const bool a = u(rng) < 0.4;
    const double r = a ? kRa : kRb;
    const Vec3 x = point(r);
    if (!fits(x, r)) continue;
    placed.emplace_back(x, r);
    s["spheres"].push_back(sphere(a ? "a" : "b", r, x, velocity()));
    ++spheres;
  }
  int tetrapods = 0;
  while (tetrapods < 12) {
    const Vec3 x = point(kXi + kRt);
    const Quat q = normalized(Quat{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5});
    bool ok = true;
    std::vector<Vec3> members;
    for (const Vec3& a : regular_tetrahedron(kXi)) {
      members.push_back(x + rotate(q, a));
      ok = ok && fits(members.back(), kRt);
    }
    if (!ok) continue;
    for (const Vec3& m : members) placed.emplace_back(m, kRt);
    s["tetrapods"].push_back({{"position", vec(x)},
                              {"orientation", Json::array({q.w, q.x, q.y, q.z})},
                              {"velocity", vec(velocity())},
                              {"angular_velocity", vec(velocity() * 200.0)}});
    ++tetrapods;
  }
  return s;
}

struct BruteForce {
  std::vector<Vec3> force;
  std::set<std::pair<std::uint32_t, std::uint32_t>> interacting;  // pairs within reach
  std::size_t contacts = 0;                                       // overlapping pairs
  std::size_t bonds = 0;                                          // pairs pulled by cohesion
  std::size_t wall_contacts = 0;
};

// Every pair i < j of different groups, every sphere against every wall, from laws.h.
BruteForce brute_force(const System& sys) {
  const SphereArrays& sp = sys.spheres;
  const std::size_t n = sp.size();
  BruteForce b;
  b.force.assign(n, Vec3{});
  for (std::size_t i = 0; i < n; ++i) b.force[i] = sys.body_forces.gravity * sp.mass[i];
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (sp.group[i] == sp.group[j]) continue;
      const PairConstants& pc = sys.pair[sp.species[i] * sys.n_species + sp.species[j]];
      const Vec3 d = sp.position[i] - sp.position[j];
      const double r = norm(d);
      const double rsum = sp.radius[i] + sp.radius[j];
      const double reach = (pc.cohesive ? std::max(1.0, 0.5 * pc.cohesion.s_max) : 1.0) * rsum;
      if (r >= reach) continue;
      b.interacting.insert({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j)});
      const Vec3 nrm = d * (1.0 / r);
      double fn = 0.0;
      if (r < rsum) {
        const double reff = sp.radius[i] * sp.radius[j] / rsum;
        const double mi = sp.contact_mass[i], mj = sp.contact_mass[j];
        fn += contact::hertz(pc.hertz, rsum - r, dot(sp.velocity[i] - sp.velocity[j], nrm), reff,
                             mi * mj / (mi + mj))
                  .force;
        ++b.contacts;
      }
      if (pc.cohesive) {
        const double fc = contact::cohesion_force(pc.cohesion, r, 0.5 * rsum);
        if (fc != 0.0) ++b.bonds;
        fn += fc;
      }
      b.force[i] += nrm * fn;
      b.force[j] -= nrm * fn;
    }
  }
  for (const Wall& w : sys.walls) {
    for (std::size_t i = 0; i < n; ++i) {
      const double dn = sp.radius[i] - dot(sp.position[i] - w.point, w.normal);
      if (dn <= 0.0) continue;
      const PairConstants& pc = sys.wall_pair[sp.species[i]];
      const double vn = dot(sp.velocity[i] - w.velocity, w.normal);
      b.force[i] +=
          w.normal * contact::hertz(pc.hertz, dn, vn, sp.radius[i], sp.contact_mass[i]).force;
      ++b.wall_contacts;
    }
  }
  return b;
}

// Compares the solver's forces with the brute force; returns the worst error relative to the
// largest force (the sums run in a different order: round-off ~1e-16 per term, < 50 terms).
double worst_force_error(const System& sys, const BruteForce& b) {
  double scale = 0.0;
  for (const Vec3& f : b.force) scale = std::max(scale, norm(f));
  return max_distance(sys.spheres.force, b.force) / scale;
}

void expect_list_complete(const System& sys, const BruteForce& b) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
  const NeighborList& nl = sys.neighbors;
  for (std::size_t i = 0; i + 1 < nl.offsets_.size(); ++i)
    for (std::uint32_t k = nl.offsets_[i]; k < nl.offsets_[i + 1]; ++k) {
      EXPECT_GT(nl.neighbors_[k], i) << "half list: j > i";
      EXPECT_NE(sys.spheres.group[i], sys.spheres.group[nl.neighbors_[k]]);
      listed.insert({static_cast<std::uint32_t>(i), nl.neighbors_[k]});
    }
  for (const auto& p : b.interacting)
    EXPECT_TRUE(listed.count(p)) << "pair " << p.first << "-" << p.second << " is missing";
}

constexpr double kForceTolerance = 1e-12;

TEST(NeighborList, ForcesEqualTheBruteForceAtTheStart) {
  std::size_t contacts = 0, bonds = 0, wall_contacts = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    System sys = build_system(random_assembly(seed, 0.2 * kRt, 0.0));
    ASSERT_EQ(sys.spheres.size(), 160u + 4u * 12u);
    const BruteForce b = brute_force(sys);
    contacts += b.contacts;
    bonds += b.bonds;
    wall_contacts += b.wall_contacts;
    expect_list_complete(sys, b);
    EXPECT_LT(worst_force_error(sys, b), kForceTolerance) << "seed " << seed;
  }
  // The scenes are a real test: overlapping contacts, stretched bonds and wall contacts.
  EXPECT_GT(contacts, 15u);
  EXPECT_GT(bonds, 30u);
  EXPECT_GT(wall_contacts, 0u);
  RecordProperty("contacts_bonds_walls", std::to_string(contacts) + " " + std::to_string(bonds) +
                                             " " + std::to_string(wall_contacts));
}

class NeighborListThreads : public ::testing::TestWithParam<int> {};

TEST_P(NeighborListThreads, ForcesStayEqualWhileTheSystemMovesAndRebuilds) {
  // A small skin (many rebuilds) and a ceiling moving down at 0.5 m/s: every few hundred steps
  // the forces of the current state are recomputed and compared with the brute force. With two
  // threads the pair loop splits the spheres into ranges and defers updates of spheres across
  // a range boundary; the sums then run in another order (round-off only).
  System sys = build_system(random_assembly(7, 0.05 * kRt, 0.5));
  sys.threads = GetParam();
  const std::size_t builds0 = sys.neighbors.builds();
  std::size_t wall_contacts = 0, contacts = 0;
  for (int k = 1; k <= 6000; ++k) {
    sys.step();
    if (k % 300) continue;
    // Velocities of free spheres are now at t_{n+1}, the forces were evaluated with those at
    // t_{n+1/2}: re-evaluate for the current state (no history: the evaluation is repeatable).
    sys.compute_forces();
    const BruteForce b = brute_force(sys);
    wall_contacts += b.wall_contacts;
    contacts += b.contacts;
    expect_list_complete(sys, b);
    EXPECT_LT(worst_force_error(sys, b), kForceTolerance) << "step " << k;
  }
  EXPECT_GT(sys.neighbors.builds() - builds0, 10u);
  EXPECT_GT(wall_contacts, 20u);
  EXPECT_GT(contacts, 20u);
  // The ceiling came down by 6000 dt * 0.5 m/s.
  EXPECT_TRUE(RelativelyNear(sys.walls[1].point.z, kBox - 6000 * sys.dt * 0.5, 1e-12));
  RecordProperty("rebuilds", std::to_string(sys.neighbors.builds() - builds0));
  RecordProperty("contacts_and_wall_contacts_at_samples",
                 std::to_string(contacts) + " " + std::to_string(wall_contacts));
}

INSTANTIATE_TEST_SUITE_P(Threads, NeighborListThreads, ::testing::Values(1, 2));

TEST(NeighborList, AWallMovingTowardRestingSpheresIsSeen) {
  // Nothing moves but the wall, so only the wall's own motion can trigger the rebuild that puts
  // the spheres on its candidate list: a wall that only checked the spheres would pass through.
  // Elastic and frictionless: the forces depend on positions only, so the brute force can be
  // compared with the forces of every step as they are.
  Json s = scene(Json::array({species("a", 1.0e8, 0.3, 1000.0)}),
                 {{"tangential", "none"}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  s["pairs"] = Json::array({pair("a", "a", {.restitution = 1.0})});
  s["wall_material"] = {{"youngs_modulus", 2.0e8}, {"poisson_ratio", 0.25}};
  s["wall_pairs"] = Json::array({wall_pair("a", {.restitution = 1.0})});
  const double r = 1e-3, skin = 0.01 * r;
  // The wall starts 20 skins below the spheres and rises at 0.2 m/s.
  s["walls"] = Json::array({wall("lift", {0, 0, -20 * skin}, {0, 0, 1}, {0, 0, 0.2})});
  s["neighbor"] = {{"skin", skin}};
  for (int k = 0; k < 5; ++k) s["spheres"].push_back(sphere("a", r, {3 * r * k, 0, r}));
  System sys = build_system(s);
  const std::size_t builds0 = sys.neighbors.builds();
  std::size_t touching_steps = 0;
  for (int k = 0; k < 3000; ++k) {
    sys.step();
    touching_steps += norm(sys.walls[0].force) > 0.0;
    const BruteForce b = brute_force(sys);
    ASSERT_LE(max_distance(sys.spheres.force, b.force), 1e-12 * max_norm(b.force)) << "step " << k;
  }
  EXPECT_GT(sys.neighbors.builds() - builds0, 2u);
  EXPECT_GT(touching_steps, 10u);
  // All five were thrown off elastically: 2 x 0.2 m/s up (to the Verlet error of one impact).
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_TRUE(RelativelyNear(sys.spheres.velocity[i].z, 0.4, 1e-3)) << i;
}

}  // namespace
}  // namespace tetragel::test
