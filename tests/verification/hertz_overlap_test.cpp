// Verification group 1: the Hertz force-overlap relation through a whole System built by
// load_scene (scene JSON -> species-pair constants -> pair loop and wall loop), against the
// closed form F = 4/3 Y* sqrt(R*) dn^(3/2) with Y* and R* computed here by hand. Unequal radii and
// different materials, so a wrong R* or Y* (e.g. the sum instead of the harmonic mean) shows.
// Zero velocities: no damping, no tangential or rolling increment.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

// Species A and B, the wall material W.
constexpr double kYa = 1.0e8, kNua = 0.30, kRa = 1.0e-3;
constexpr double kYb = 5.0e7, kNub = 0.45, kRb = 2.5e-3;
constexpr double kYw = 2.0e8, kNuw = 0.25;

double youngs_star(double y1, double nu1, double y2, double nu2) {
  return 1.0 / ((1 - nu1 * nu1) / y1 + (1 - nu2 * nu2) / y2);
}

Json two_species_scene() {
  Json s = scene(Json::array({species("a", kYa, kNua, 1000.0), species("b", kYb, kNub, 1500.0)}),
                 {{"tangential", "history"}, {"rolling", "epsd2"}}, 1e-8, 0);
  const ContactSpec c{.restitution = 0.4, .friction = 0.5, .rolling_friction = 0.2};
  s["pairs"] = Json::array({pair("a", "a", c), pair("a", "b", c), pair("b", "b", c)});
  s["wall_material"] = {{"youngs_modulus", kYw}, {"poisson_ratio", kNuw}};
  s["wall_pairs"] = Json::array({wall_pair("a", c), wall_pair("b", c)});
  return s;
}

// The tolerance for these comparisons: the solver forms dn = r_a + r_b - |x_a - x_b| (or
// r - (x - p).n at a wall) from coordinates of size ~5 mm, so dn carries an absolute error of a
// few ulps of 5e-3 (~1e-18 m); at the smallest overlaps tried (~1e-9 m) that is ~1e-9 relative in
// dn and 1.5e-9 in F. Scenes are placed near the origin for this reason.
constexpr double kForceTolerance = 1e-8;

TEST(HertzOverlap, SphereSphereUnequalRadiiAndMaterials) {
  const double ys = youngs_star(kYa, kNua, kYb, kNub);
  const double reff = kRa * kRb / (kRa + kRb);
  const Vec3 n = Vec3{1, 2, 2} * (1.0 / 3.0);  // from b to a, not along an axis
  for (double fraction : {1e-6, 1e-4, 1e-3, 1e-2, 5e-2}) {
    const double dn = fraction * (kRa + kRb);
    Json s = two_species_scene();
    const Vec3 xb{1e-3, -2e-3, 1.5e-3};
    s["spheres"].push_back(sphere("a", kRa, xb + n * (kRa + kRb - dn)));
    s["spheres"].push_back(sphere("b", kRb, xb));
    const System sys = build_system(s);
    const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);
    const double expected = 4.0 / 3.0 * ys * std::sqrt(reff) * std::pow(dn, 1.5);
    const Vec3 fa = sys.spheres.force[ia];
    EXPECT_TRUE(RelativelyNear(dot(fa, n), expected, kForceTolerance)) << "dn/rsum " << fraction;
    // Purely normal (no tangential part: nothing has moved), equal and opposite.
    EXPECT_LT(norm(fa - n * dot(fa, n)), 1e-12 * expected);
    EXPECT_LT(norm(fa + sys.spheres.force[ib]), 1e-15 * expected);
    EXPECT_EQ(norm(sys.spheres.torque[ia]), 0.0);
    EXPECT_EQ(norm(sys.spheres.torque[ib]), 0.0);
  }
}

TEST(HertzOverlap, SameSpeciesUsesItsOwnPairConstants) {
  // b-b: Y* = Y_b / (2 (1 - nu_b^2)), R* = r/2 for equal radii.
  const double ys = youngs_star(kYb, kNub, kYb, kNub);
  const double dn = 2e-5;
  Json s = two_species_scene();
  s["spheres"].push_back(sphere("b", kRb, {0, 0, 0}));
  s["spheres"].push_back(sphere("b", kRb, {2 * kRb - dn, 0, 0}));
  const System sys = build_system(s);
  const std::size_t ia = free_row(sys, 0);
  EXPECT_TRUE(RelativelyNear(-sys.spheres.force[ia].x,
                             4.0 / 3.0 * ys * std::sqrt(0.5 * kRb) * std::pow(dn, 1.5),
                             kForceTolerance));
}

TEST(HertzOverlap, SphereWallIsAPartnerOfInfiniteRadius) {
  // Against a wall R* = r (the wall's radius is infinite) and Y* mixes the sphere's and the
  // wall's materials. A tilted wall, so the normal is not an axis.
  const Vec3 n = Vec3{0.6, 0.0, 0.8};
  const Vec3 p{1e-3, 2e-3, -1e-3};
  for (const char* name : {"a", "b"}) {
    const bool is_a = std::string(name) == "a";
    const double r = is_a ? kRa : kRb;
    const double ys = is_a ? youngs_star(kYa, kNua, kYw, kNuw) : youngs_star(kYb, kNub, kYw, kNuw);
    for (double fraction : {1e-5, 1e-3, 3e-2}) {
      const double dn = fraction * r;
      Json s = two_species_scene();
      s["walls"] = Json::array({wall("floor", p, n)});
      s["spheres"].push_back(sphere(name, r, p + Vec3{0.0, 1e-3, 0.0} + n * (r - dn)));
      const System sys = build_system(s);
      const double expected = 4.0 / 3.0 * ys * std::sqrt(r) * std::pow(dn, 1.5);
      const Vec3 f = sys.spheres.force[0];
      EXPECT_TRUE(RelativelyNear(dot(f, n), expected, kForceTolerance))
          << name << " dn/r " << fraction;
      EXPECT_LT(norm(f - n * dot(f, n)), 1e-12 * expected);
      // The measured signal: the force on the wall is the opposite.
      EXPECT_LT(norm(sys.walls[0].force + f), 1e-15 * expected);
      EXPECT_EQ(norm(sys.spheres.torque[0]), 0.0);
    }
  }
}

TEST(HertzOverlap, NoForceOutOfContact) {
  // Just apart (1e-9 of the radius sum) from each other and from the wall: exactly zero force,
  // although the pair is in the neighbour list (the default skin is 0.3 r_min).
  Json s = two_species_scene();
  s["walls"] = Json::array({wall("floor", {0, 0, 0}, {0, 0, 1})});
  s["spheres"].push_back(sphere("a", kRa, {0, 0, 0.5}));
  s["spheres"].push_back(sphere("b", kRb, {0, 0, 0.5 + (kRa + kRb) * (1 + 1e-9)}));
  s["spheres"].push_back(sphere("a", kRa, {0.2, 0, kRa * (1 + 1e-9)}));
  const System sys = build_system(s);
  ASSERT_EQ(sys.neighbors.entries(), 1u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(norm(sys.spheres.force[i]), 0.0) << i;
  EXPECT_EQ(norm(sys.walls[0].force), 0.0);
}

}  // namespace
}  // namespace tetragel::test
