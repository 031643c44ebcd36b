// Verification group 7: cohesion (truncated harmonic, normalised centre distance s = r / rbar,
// SPEC 2.2) through a System built by load_scene.
//  - The normal force between two spheres of unequal radius and different species at sampled
//    centre distances equals Hertz + cohesion as the law states, and nothing beyond s_max.
//  - A bonded pair with Hertz repulsion and damping (e < 1) settles where the Hertz force balances
//    the cohesive pull: 4/3 Y* sqrt(R*) dn^(3/2) = 2 h (r - s_eq rbar), r = r_a + r_b - dn,
//    solved here with a bracketing root finder.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/compare.h"
#include "tests/support/numeric.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kRa = 1.0e-3, kRb = 0.8e-3;
constexpr double kYa = 1.0e7, kNua = 0.30, kYb = 2.0e7, kNub = 0.40;
constexpr double kH = 500.0, kSeq = 1.97, kSmax = 2.10;

Json bonded_pair_scene(double restitution, double h = kH) {
  Json s = scene(
      Json::array({species("a", kYa, kNua, 1000.0), species("b", kYb, kNub, 1200.0)}),
      {{"tangential", "history"}, {"rolling", "none"}, {"cohesion", "truncated_harmonic"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  const ContactSpec c{.restitution = restitution, .friction = 0.5};
  Json ab = pair("a", "b", c);
  ab["cohesion"] = {{"h", h}, {"s_eq", kSeq}, {"s_max", kSmax}};
  // Like species without cohesion, so the a-b bond is the only one.
  s["pairs"] = Json::array({pair("a", "a", c), ab, pair("b", "b", c)});
  return s;
}

double youngs_star() { return 1.0 / ((1 - kNua * kNua) / kYa + (1 - kNub * kNub) / kYb); }

// Normal force on a (positive = repulsive) at centre distance r, from the closed forms.
double expected_force(double r, double h = kH) {
  const double rsum = kRa + kRb, rbar = 0.5 * rsum, reff = kRa * kRb / rsum;
  double f = 0.0;
  if (r < rsum) f += 4.0 / 3.0 * youngs_star() * std::sqrt(reff) * std::pow(rsum - r, 1.5);
  if (r > kSeq * rbar && r <= kSmax * rbar) f -= 2.0 * h * (r - kSeq * rbar);
  return f;
}

TEST(Cohesion, ForceAgainstSeparationAtSampledDistances) {
  const double rbar = 0.5 * (kRa + kRb);
  const Vec3 n = Vec3{1, 1, 1} * (1.0 / std::sqrt(3.0));
  struct Sample {
    double s;
    const char* where;
    bool attractive, repulsive;
  };
  const Sample samples[] = {
      {1.95, "inside equilibrium: Hertz only", false, true},
      {kSeq, "at s_eq: Hertz only", false, true},
      {1.99, "overlapping, beyond s_eq: Hertz and cohesion", false, false},
      {2.0, "touching: cohesion only", true, false},
      {2.05, "gap: cohesion only", true, false},
      {kSmax * (1 - 1e-9), "at s_max: the strongest pull", true, false},
      {kSmax * (1 + 1e-9), "just beyond s_max: nothing", false, false},
      {2.3, "far beyond: nothing", false, false},
  };
  for (const Sample& sm : samples) {
    Json s = bonded_pair_scene(0.5);
    s["neighbor"] = {{"skin", 0.5 * kRb}};  // the 2.3 sample is then still in the list
    const double r = sm.s * rbar;
    s["spheres"].push_back(sphere("a", kRa, n * r));
    s["spheres"].push_back(sphere("b", kRb, {0, 0, 0}));
    const System sys = build_system(s);
    const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
    ASSERT_EQ(sys.neighbors.entries(), 1u) << sm.where;
    const double f = dot(sys.spheres.force[ia], n);
    const double expected = expected_force(r);
    // The positions carry ~1e-19 m of round-off against distances ~1e-3 and a bond range of
    // ~1e-4 m, so the force is exact to ~1e-12 of its scale 2 h (s_max - s_eq) rbar.
    const double scale = 2.0 * kH * (kSmax - kSeq) * rbar;
    EXPECT_NEAR(f, expected, 1e-12 * scale) << sm.where;
    if (sm.attractive) {
      EXPECT_LT(f, -1e-3 * scale) << sm.where;
    }
    if (sm.repulsive) {
      EXPECT_GT(f, 1e-3 * scale) << sm.where;
    }
    if (sm.s > kSmax) {
      EXPECT_EQ(f, 0.0) << sm.where;
    }
    EXPECT_LT(norm(sys.spheres.force[ia] + sys.spheres.force[ib]), 1e-15 * scale);
  }
}

TEST(Cohesion, BondedPairSettlesAtTheHertzCohesionBalance) {
  const double rsum = kRa + kRb, rbar = 0.5 * rsum, reff = kRa * kRb / rsum;
  // Balance: Hertz(dn) = 2 h (r - s_eq rbar) with r = rsum - dn; the right side vanishes at
  // dn = rsum - s_eq rbar, so the root lies in (0, rsum - s_eq rbar).
  const double dn_max = rsum - kSeq * rbar;
  auto residual = [&](double dn) {
    return 4.0 / 3.0 * youngs_star() * std::sqrt(reff) * std::pow(dn, 1.5) -
           2.0 * kH * (rsum - dn - kSeq * rbar);
  };
  const double dn_eq = find_root(residual, 0.0, dn_max);
  ASSERT_GT(dn_eq, 0.1 * dn_max);  // a real balance, not at either end of the bracket
  ASSERT_LT(dn_eq, 0.9 * dn_max);

  // Start just touching, at rest, no gravity: the bond pulls them in, Hertz pushes back, the
  // normal damping (e = 0.5) takes out the oscillation.
  Json s = bonded_pair_scene(0.5);
  const Vec3 n = Vec3{0.0, 0.6, -0.8};
  s["spheres"].push_back(sphere("a", kRa, n * rsum));
  s["spheres"].push_back(sphere("b", kRb, {0, 0, 0}));
  System sys = build_system(s);
  const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
  auto overlap = [&] { return rsum - norm(sys.spheres.position[ia] - sys.spheres.position[ib]); };
  ASSERT_LT(std::fabs(overlap()), 1e-15);

  // The contact time t_c ~ 2.9 (m*^2 / (R* Y*^2 v))^(1/5) is ~ 100 dt here; the damping
  // ratio of e = 0.5 takes the amplitude down by e per half period: 20000 steps are ~100
  // periods, far more than enough to settle to round-off.
  double deepest = 0.0;
  for (int k = 0; k < 20000; ++k) {
    sys.step();
    deepest = std::max(deepest, overlap());
  }
  // It did move: overshot the balance on the way in (the pull starts at rest).
  EXPECT_GT(deepest, 1.2 * dn_eq);
  // 1e-6: settled to far better than that (the residual oscillation is ~e^100 of the first);
  // the closed form's only approximation is none (the same law, solved exactly).
  EXPECT_TRUE(RelativelyNear(overlap(), dn_eq, 1e-6));
  const Vec3 vrel = sys.spheres.velocity[ia] - sys.spheres.velocity[ib];
  EXPECT_LT(norm(vrel), 1e-6);
  // Momentum was conserved (no external forces): the centre of mass did not move.
  const double ma = sys.spheres.mass[ia], mb = sys.spheres.mass[ib];
  const Vec3 p = sys.spheres.velocity[ia] * ma + sys.spheres.velocity[ib] * mb;
  EXPECT_LT(norm(p) / (ma + mb), 1e-12);  // [m/s], against speeds ~0.1 m/s
}

TEST(Cohesion, NoForceBeyondTheCutOff) {
  // A pair moving apart through s_max: the pull stays at the law's value up to s_max and is
  // exactly zero after. A weak bond (h = 5 N/m: the bond energy from s = 2.06 to s_max is
  // 3.6e-8 J against 7e-8 J of relative kinetic energy at 0.3 m/s), so that the pair escapes.
  const double h = 5.0;
  const double rsum = kRa + kRb, rbar = 0.5 * rsum;
  Json s = bonded_pair_scene(0.5, h);
  const Vec3 n{1, 0, 0};
  const double v_sep = 0.3;  // separation speed
  s["spheres"].push_back(sphere("a", kRa, n * (2.06 * rbar), n * (0.5 * v_sep)));
  s["spheres"].push_back(sphere("b", kRb, {0, 0, 0}, n * (-0.5 * v_sep)));
  System sys = build_system(s);
  const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
  bool crossed = false;
  int pulls = 0;
  for (int k = 0; k < 2000; ++k) {
    sys.step();
    const double r = norm(sys.spheres.position[ia] - sys.spheres.position[ib]);
    const double f = dot(sys.spheres.force[ia], n);
    if (r <= kSmax * rbar) {
      ++pulls;
      EXPECT_NEAR(f, expected_force(r, h), 1e-12 * h * rbar);
    } else {
      crossed = true;
      EXPECT_EQ(f, 0.0) << "force beyond s_max at s = " << r / rbar;
    }
  }
  ASSERT_GT(pulls, 10);
  ASSERT_TRUE(crossed) << "the pair should have escaped the bond";
}

}  // namespace
}  // namespace tetragel::test
