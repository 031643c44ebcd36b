// Verification group 2: a head-on collision (sphere-sphere and sphere-wall) rebounds with the
// restitution coefficient it was given. LIGGGHTS's hertz damping, gamma_n = -2 sqrt(5/6) beta
// sqrt(S_n m*) with beta = ln e / sqrt(ln^2 e + pi^2), makes the damped Hertz oscillator's
// restitution exactly e and independent of the impact speed (checked beforehand by integrating
// m x'' = -4/3 Y* sqrt(R*) x^1.5 - gamma_n x' with scipy at rtol 1e-12: e = 0.3, 0.6, 0.9 are
// reproduced to 1e-10). So the measured ratio should equal e up to the time discretisation.
//
// That discretisation error is first order in dt: the forces are evaluated only at the steps,
// the damping term c dn^(1/4) vn switches on and off steeply at the start and end of the contact,
// and (as in LIGGGHTS's velocity Verlet) the damping sees the half-step velocity. Measured with
// this solver for e = 0.3 sphere-wall at 0.1 m/s: 1.5% too inelastic at dt = 0.1 t_Rayleigh
// (~60 steps per contact), 0.5% at 0.05, 0.28% at 0.025, 0.17% at 0.0125 t_R; the error depends
// on where the contact starts between two steps, and over the cases below it reaches 2.9% at
// 0.1 t_R (e = 0.3, 1 m/s) while e = 0.6 and 0.9 stay within 1%. So the 1% requirement is
// checked at dt = 0.02 t_R (measured worst 0.52%), and the production default 0.1 t_R
// separately against a 4% bound that records the known error.
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>
#include <tuple>

#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

struct Collision {
  double max_overlap = 0.0;  // deepest overlap reached [m] (proves that a contact happened)
  std::uint64_t contact_steps = 0;
  bool separated = false;  // the contact ended within the step budget
};

// Steps until the contact has formed and ended again, with `overlap` giving the current overlap.
template <typename Overlap>
Collision run_collision(System& sys, Overlap overlap, std::uint64_t max_steps) {
  Collision c;
  for (std::uint64_t s = 0; s < max_steps; ++s) {
    sys.step();
    const double dn = overlap(sys);
    if (dn > 0.0) {
      ++c.contact_steps;
      c.max_overlap = std::max(c.max_overlap, dn);
    } else if (c.contact_steps > 0) {
      c.separated = true;
      break;
    }
  }
  return c;
}

Json collision_scene(double restitution, double dt_fraction) {
  Json s =
      scene(Json::array({species("a", 1.0e8, 0.30, 1000.0), species("b", 5.0e7, 0.45, 1500.0)}),
            {{"tangential", "history"}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", dt_fraction}, {"steps", 0}};
  const ContactSpec c{.restitution = restitution, .friction = 0.5};
  s["pairs"] = Json::array({pair("a", "a", c), pair("a", "b", c), pair("b", "b", c)});
  s["wall_material"] = {{"youngs_modulus", 2.0e8}, {"poisson_ratio", 0.25}};
  s["wall_pairs"] = Json::array({wall_pair("a", c), wall_pair("b", c)});
  return s;
}

struct Resolution {
  double dt_fraction;  // dt / t_Rayleigh
  double tolerance;    // relative, on the rebound speed
};
// 250-500 steps per contact: discretisation < 0.5%, the requirement is 1%.
constexpr Resolution kFine{0.02, 0.01};
// The production default; see the header comment for the measured first-order error.
constexpr Resolution kDefault{0.1, 0.04};

void PrintTo(const Resolution& r, std::ostream* os) {
  *os << "dt = " << r.dt_fraction << " t_R, tolerance " << r.tolerance;
}

class Restitution : public ::testing::TestWithParam<std::tuple<double, Resolution>> {};

TEST_P(Restitution, SphereSphereHeadOn) {
  const auto [e, res] = GetParam();
  const double ra = 1.0e-3, rb = 2.5e-3;
  const Vec3 n = Vec3{2, -1, 2} * (1.0 / 3.0);  // from b to a
  for (double speed : {0.1, 1.0}) {
    Json s = collision_scene(e, res.dt_fraction);
    // Start 1% of ra apart, closing at `speed`, in the frame where b moves too.
    const Vec3 xb{1e-3, 2e-3, 3e-3};
    const Vec3 vb = n * (0.3 * speed);
    const Vec3 va = vb - n * speed;
    s["spheres"].push_back(sphere("a", ra, xb + n * (1.01 * ra + rb), va));
    s["spheres"].push_back(sphere("b", rb, xb, vb));
    System sys = build_system(s);
    const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
    const double ma = sys.spheres.mass[ia], mb = sys.spheres.mass[ib];
    const Vec3 p0 = sys.spheres.velocity[ia] * ma + sys.spheres.velocity[ib] * mb;
    const Collision c = run_collision(
        sys,
        [&](const System& q) {
          return ra + rb - norm(q.spheres.position[ia] - q.spheres.position[ib]);
        },
        100000);
    ASSERT_TRUE(c.separated) << "e = " << e << ", v = " << speed;
    // A real impact: well resolved in time and a visible overlap (> 1e-4 of the smaller radius).
    ASSERT_GT(c.contact_steps, 20u);
    ASSERT_GT(c.max_overlap, 1e-4 * ra);
    const Vec3 vrel = sys.spheres.velocity[ia] - sys.spheres.velocity[ib];
    EXPECT_TRUE(RelativelyNear(dot(vrel, n), e * speed, res.tolerance))
        << "e = " << e << ", impact speed " << speed;
    // Head-on and spinless: no tangential motion arises, and momentum is conserved (to the
    // round-off of the ~100 force evaluations).
    EXPECT_LT(norm(vrel - n * dot(vrel, n)), 1e-12 * speed);
    const Vec3 p1 = sys.spheres.velocity[ia] * ma + sys.spheres.velocity[ib] * mb;
    EXPECT_LT(norm(p1 - p0), 1e-12 * norm(p0));
  }
}

TEST_P(Restitution, SphereWallHeadOn) {
  const auto [e, res] = GetParam();
  for (const std::string name : {"a", "b"}) {
    const double r = name == "a" ? 1.0e-3 : 2.5e-3;
    for (double speed : {0.1, 1.0}) {
      Json s = collision_scene(e, res.dt_fraction);
      const Vec3 n{0, 0, 1};
      s["walls"] = Json::array({wall("floor", {0, 0, 0}, n)});
      s["spheres"].push_back(sphere(name, r, {1e-3, -2e-3, 1.01 * r}, n * (-speed)));
      System sys = build_system(s);
      const Collision c = run_collision(
          sys, [&](const System& q) { return r - q.spheres.position[0].z; }, 100000);
      ASSERT_TRUE(c.separated) << name << " e = " << e << ", v = " << speed;
      ASSERT_GT(c.contact_steps, 20u);
      ASSERT_GT(c.max_overlap, 1e-4 * r);
      EXPECT_TRUE(RelativelyNear(sys.spheres.velocity[0].z, e * speed, res.tolerance))
          << name << " e = " << e << ", impact speed " << speed;
      EXPECT_EQ(sys.spheres.velocity[0].x, 0.0);
      EXPECT_EQ(sys.spheres.velocity[0].y, 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Fine, Restitution,
                         ::testing::Combine(::testing::Values(0.3, 0.6, 0.9, 1.0),
                                            ::testing::Values(kFine)));
INSTANTIATE_TEST_SUITE_P(ProductionTimeStep, Restitution,
                         ::testing::Combine(::testing::Values(0.3, 0.6, 0.9, 1.0),
                                            ::testing::Values(kDefault)));

}  // namespace
}  // namespace tetragel::test
