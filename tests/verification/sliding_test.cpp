// Verification group 3: Coulomb sliding. A solid sphere (I = 2/5 m r^2) put on a wall under
// gravity with a velocity v0 along x and a spin w0 about y slides while the contact point slips,
// slip speed u = v - w r. The friction force is -mu m g sgn(u) along x; it decelerates the centre
// at mu g and spins the sphere up at 5/2 mu g / r, so
//   u(t) = u0 - 7/2 mu g t,     t* = 2 u0 / (7 mu g),     v(t*) = v0 - mu g t* = (5 v0 + 2 w0 r) /
//   7,
// and from t* on the sphere rolls without slipping at constant speed (no rolling resistance).
// For w0 = 0 this is v -> 5/7 v0 at t* = 2 v0 / (7 mu g).
// (The solver's lever arm is r - dn; with the static overlap dn / r ~ 7e-5 that is far below the
// tolerances.)
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "solver/contact/material.h"
#include "tests/support/compare.h"
#include "tests/support/numeric.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kRadius = 1.0e-3, kDensity = 1000.0, kYoungs = 1.0e8, kPoisson = 0.3;
constexpr double kG = 9.81, kMu = 0.3;

struct SlideCase {
  double v0;
  double w0;  // spin about +y [rad/s]; positive is top spin
};

class Sliding : public ::testing::TestWithParam<SlideCase> {};

TEST_P(Sliding, DeceleratesAtMuGThenRollsAtTheClosedFormSpeed) {
  const auto [v0, w0] = GetParam();
  // Start at the static Hertz overlap, so there is no bounce: 4/3 Y* sqrt(r) dn^1.5 = m g.
  const double mass = kDensity * 4.0 / 3.0 * M_PI * std::pow(kRadius, 3);
  const double ystar = kYoungs / (2 * (1 - kPoisson * kPoisson));
  const double dn0 = std::pow(mass * kG / (4.0 / 3.0 * ystar * std::sqrt(kRadius)), 2.0 / 3.0);

  Json s = scene(Json::array({species("s", kYoungs, kPoisson, kDensity)}),
                 {{"tangential", "history"}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  s["pairs"] = Json::array({pair("s", "s", {.restitution = 0.3, .friction = kMu})});
  s["wall_material"] = {{"youngs_modulus", kYoungs}, {"poisson_ratio", kPoisson}};
  s["wall_pairs"] = Json::array({wall_pair("s", {.restitution = 0.3, .friction = kMu})});
  s["walls"] = Json::array({wall("floor", {0, 0, 0}, {0, 0, 1})});
  s["gravity"] = vec({0, 0, -kG});
  s["spheres"].push_back(sphere("s", kRadius, {0, 0, kRadius - dn0}, {v0, 0, 0}, {0, w0, 0}));
  System sys = build_system(s);

  const double u0 = v0 - w0 * kRadius;
  const double t_star = 2.0 * u0 / (7.0 * kMu * kG);
  const double v_roll = (5.0 * v0 + 2.0 * w0 * kRadius) / 7.0;
  ASSERT_GT(t_star / sys.dt, 1000.0) << "the slide must be resolved in time";

  std::vector<double> t_fit, v_fit;
  double t_cross = -1.0, v_cross = 0.0;
  double v_sum = 0.0;
  std::size_t v_count = 0;
  double max_lift = 0.0;
  const auto n_steps = static_cast<std::uint64_t>(4.0 * t_star / sys.dt);
  for (std::uint64_t k = 0; k < n_steps; ++k) {
    const double u_before =
        sys.spheres.velocity[0].x - sys.spheres.angular_velocity[0].y * (kRadius - dn0);
    sys.step();
    const double t = sys.time;
    const double v = sys.spheres.velocity[0].x;
    const double u = v - sys.spheres.angular_velocity[0].y * (kRadius - dn0);
    max_lift = std::max(max_lift, std::fabs(sys.spheres.position[0].z - (kRadius - dn0)));
    if (t > 0.1 * t_star && t < 0.9 * t_star) {
      t_fit.push_back(t);
      v_fit.push_back(v);
    }
    if (t_cross < 0.0 && u_before > 0.0 && u <= 0.0) {
      // Linear interpolation inside the step to the zero of the slip speed.
      const double frac = u_before / (u_before - u);
      t_cross = t - (1.0 - frac) * sys.dt;
      v_cross = v;
    }
    if (t > 2.0 * t_star) {
      v_sum += v;
      ++v_count;
    }
  }
  // It stayed on the wall (no bounce, no lift-off): within 1% of the static overlap.
  ASSERT_LT(max_lift, 0.01 * dn0);

  // Sliding phase: dv/dt = -mu g. Fit over 80% of the slide (~4500 samples); the normal force
  // equals m g to the static overlap's accuracy, so the slope is exact up to dn/r ~ 1e-4.
  const LinearFit fit = linear_fit(t_fit, v_fit);
  EXPECT_TRUE(RelativelyNear(fit.slope, -kMu * kG, 1e-3));

  // The slip speed reaches zero at t* (to within a step, dt / t* < 1e-3) with v = v(t*).
  ASSERT_GT(t_cross, 0.0) << "the sphere never stopped slipping";
  EXPECT_TRUE(RelativelyNear(t_cross, t_star, 2e-3));
  EXPECT_TRUE(RelativelyNear(v_cross, v_roll, 2e-3));

  // Then it rolls at v(t*): the stuck tangential spring rings about zero force with an
  // amplitude mu g / omega_spring ~ 2e-4 m/s, i.e. ~0.3% of v; the mean over [2 t*, 4 t*] is
  // within 0.5%, and a sphere still sliding at 4 t* would be 4 mu g t* ~ 100% off.
  ASSERT_GT(v_count, 1000u);
  EXPECT_TRUE(RelativelyNear(v_sum / static_cast<double>(v_count), v_roll, 5e-3));
  EXPECT_TRUE(RelativelyNear(sys.spheres.angular_velocity[0].y * kRadius, v_roll, 5e-3));
}

INSTANTIATE_TEST_SUITE_P(ClosedForm, Sliding,
                         ::testing::Values(SlideCase{0.1, 0.0},  // v -> 5/7 v0
                                           SlideCase{0.2,
                                                     -100.0},  // back spin: (5 v0 - 2 |w0| r)/7
                                           SlideCase{0.05, 20.0}));  // some top spin, u0 = 0.03

// Coulomb sliding between two spheres (the pair loop's tangential path, with its lever arms
// r - dn/2 on each side). An oblique elastic impact with a tangential speed far above
// 7/2 (1 + e) mu v_n slides throughout, so:
//  - the tangential impulse is mu times the normal impulse (each integrated in the contact's own,
//    turning frame); 1%: the spring's short elastic phases at the start and end of the contact;
//  - both spheres receive the same tangential impulse through their own lever arms:
//    I_a dw_a / r_a = I_b dw_b / r_b (to dn / r ~ 1e-3);
//  - total linear and angular momentum (orbital + spin) are conserved exactly: the contact forces
//    are equal and opposite and their torques cancel about any point, and velocity Verlet keeps
//    that to round-off.
TEST(SlidingPair, ObliqueImpactSlidesAtTheCoulombLimit) {
  const double ra = 1.0e-3, rb = 1.5e-3, mu = 0.5;
  Json s = scene(Json::array({species("a", 1.0e8, 0.3, 1000.0), species("b", 5.0e7, 0.4, 1500.0)}),
                 {{"tangential", "history"}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.05}, {"steps", 0}};
  const ContactSpec c{.restitution = 1.0, .friction = mu};
  s["pairs"] = Json::array({pair("a", "a", c), pair("a", "b", c), pair("b", "b", c)});
  const double vn = 0.05, vt = 0.5;  // vt / (mu vn) = 20 > 7
  s["spheres"].push_back(sphere("a", ra, {0, 0, (ra + rb) * 1.0005}, {vt, 0, -vn}, {0, 0, 30}));
  s["spheres"].push_back(sphere("b", rb, {0, 0, 0}, {0, 0.1 * vt, 0}, {-10, 0, 0}));
  System sys = build_system(s);
  const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
  const SphereArrays& sp = sys.spheres;
  const double ia_inertia = 0.4 * sp.mass[ia] * ra * ra, ib_inertia = 0.4 * sp.mass[ib] * rb * rb;
  auto momentum = [&] { return sp.velocity[ia] * sp.mass[ia] + sp.velocity[ib] * sp.mass[ib]; };
  auto angular_momentum = [&] {
    return cross(sp.position[ia], sp.velocity[ia] * sp.mass[ia]) +
           cross(sp.position[ib], sp.velocity[ib] * sp.mass[ib]) +
           sp.angular_velocity[ia] * ia_inertia + sp.angular_velocity[ib] * ib_inertia;
  };
  const Vec3 p0 = momentum(), l0 = angular_momentum();
  const Vec3 wa0 = sp.angular_velocity[ia], wb0 = sp.angular_velocity[ib];
  double jn = 0.0, jt = 0.0;
  int contact_steps = 0;
  bool separated = false;
  for (int k = 0; k < 100000 && !separated; ++k) {
    sys.step();
    const Vec3 d = sp.position[ia] - sp.position[ib];
    const double r = norm(d);
    if (r < ra + rb) {
      const Vec3 n = d * (1.0 / r);
      const Vec3 f = sp.force[ia];
      jn += dot(f, n) * sys.dt;
      jt += norm(f - n * dot(f, n)) * sys.dt;
      ++contact_steps;
    } else if (contact_steps > 0) {
      separated = true;
    }
  }
  ASSERT_TRUE(separated);
  ASSERT_GT(contact_steps, 50);
  EXPECT_TRUE(RelativelyNear(jt / jn, mu, 0.01));
  // Same sense of spin change for both (see the geometry: a slides +x over b).
  const Vec3 dwa = sp.angular_velocity[ia] - wa0, dwb = sp.angular_velocity[ib] - wb0;
  ASSERT_GT(dwa.y, 0.0);
  ASSERT_GT(dwb.y, 0.0);
  EXPECT_TRUE(RelativelyNear(ia_inertia * norm(dwa) / ra, ib_inertia * norm(dwb) / rb, 2e-3));
  EXPECT_TRUE(RelativelyNear(ia_inertia * norm(dwa) / ra, jt, 2e-2));
  // Exact conservation (round-off of ~500 steps).
  EXPECT_LT(norm(momentum() - p0), 1e-12 * norm(p0));
  EXPECT_LT(norm(angular_momentum() - l0), 1e-12 * norm(l0));
}

}  // namespace
}  // namespace tetragel::test
