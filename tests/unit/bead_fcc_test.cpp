// The fcc lattice in a ball, and the cell grid used for overlap tests, against brute force.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "solver/bead/fcc.h"
#include "solver/bead/random.h"
#include "solver/bead/sphere_grid.h"

namespace tetragel::bead {
namespace {

// The packing's default: fractional parts of sqrt 2, sqrt 3, sqrt 5.
const Vec3 kGenericShift{std::sqrt(2.0) - 1.0, std::sqrt(3.0) - 1.0, std::sqrt(5.0) - 2.0};

TEST(BeadFcc, TwelveNearestNeighboursAtTheSpacing) {
  const double s = 0.3;
  const std::vector<Vec3> sites = fcc_sites_in_ball(s, 2.0, kGenericShift);
  for (const Vec3& p : sites) {
    if (norm(p) > 2.0 - 1.01 * s) continue;  // interior sites have their whole first shell
    int at_spacing = 0;
    double nearest = 1e9;
    for (const Vec3& q : sites) {
      const double d = norm(p - q);
      if (d == 0.0) continue;
      nearest = std::min(nearest, d);
      if (std::abs(d - s) < 1e-12) ++at_spacing;
    }
    EXPECT_NEAR(nearest, s, 1e-12);
    EXPECT_EQ(at_spacing, 12);
  }
}

TEST(BeadFcc, SitesAreLatticePointsInsideTheBall) {
  const double s = 0.25, radius = 1.7;
  const double a = s * std::sqrt(2.0);  // cubic cell edge
  for (const Vec3& shift : {Vec3{}, kGenericShift}) {
    const std::vector<Vec3> sites = fcc_sites_in_ball(s, radius, shift);
    for (const Vec3& p : sites) {
      EXPECT_LE(norm(p), radius * (1.0 + 1e-15));
      // In units of a/2 relative to the shifted origin: integers with an even sum.
      const Vec3 u = (p - shift * a) * (2.0 / a);
      const double i = std::round(u.x), j = std::round(u.y), k = std::round(u.z);
      EXPECT_NEAR(u.x, i, 1e-9);
      EXPECT_NEAR(u.y, j, 1e-9);
      EXPECT_NEAR(u.z, k, 1e-9);
      EXPECT_EQ(static_cast<long>(i + j + k) % 2, 0);
    }
  }
  // The unshifted lattice has a site at the centre.
  const auto centred = fcc_sites_in_ball(s, radius);
  EXPECT_TRUE(
      std::any_of(centred.begin(), centred.end(), [](const Vec3& p) { return norm(p) == 0; }));
}

TEST(BeadFcc, CountMatchesTheNumberDensity) {
  // 4 sites per cubic cell of edge a = s sqrt 2. For a ball of radius R = 15 s the count differs
  // from 4 V / a^3 by a boundary term; for a generic shift it is a few sites per thousand
  // (measured 0.1% here); 1% leaves room and still fails for a wrong density (x2, x0.5).
  const double s = 1.0, radius = 15.0;
  const double a = s * std::sqrt(2.0);
  const double expected = 4.0 * (4.0 / 3.0) * M_PI * std::pow(radius, 3) / std::pow(a, 3);
  const auto n = static_cast<double>(fcc_sites_in_ball(s, radius, kGenericShift).size());
  EXPECT_NEAR(n / expected, 1.0, 0.01);
}

TEST(BeadFcc, GenericShiftLeavesNoTwoSitesEquidistantFromTheCentre) {
  // The property the packing relies on to calibrate the count one site at a time; a centred
  // lattice has shells of 12, 6, 24, ... equidistant sites. Rounding of |x|^2 is ~1e-16
  // relative; the closest distinct pair here is 5e-8 apart (numpy), so 1e-12 separates them.
  auto radii_of = [](const std::vector<Vec3>& sites) {
    std::vector<double> r;
    for (const Vec3& p : sites) r.push_back(norm2(p));
    std::sort(r.begin(), r.end());
    return r;
  };
  const auto shifted = radii_of(fcc_sites_in_ball(1.0, 12.0, kGenericShift));
  for (std::size_t i = 1; i < shifted.size(); ++i) {
    EXPECT_GT(shifted[i] - shifted[i - 1], 1e-12 * shifted[i]) << i;
  }
  const auto centred = radii_of(fcc_sites_in_ball(1.0, 12.0));
  int ties = 0;
  for (std::size_t i = 1; i < centred.size(); ++i) {
    if (centred[i] - centred[i - 1] <= 1e-12 * centred[i]) ++ties;
  }
  EXPECT_GT(ties, static_cast<int>(centred.size()) / 2);
}

TEST(BeadSphereGrid, AgreesWithBruteForce) {
  // Unequal radii, cells both smaller and larger than the contact range, points near and
  // outside the cube faces.
  for (double cell : {0.05, 0.13, 0.6}) {
    PackingRng rng(11);
    SphereGrid grid(1.0, cell);
    std::vector<Vec3> c;
    std::vector<double> r;
    for (int i = 0; i < 400; ++i) {
      c.push_back({rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)});
      r.push_back(rng.uniform(0.01, 0.08));
      grid.insert(c.back(), r.back());
    }
    EXPECT_EQ(grid.size(), 400u);
    int hits = 0;
    for (int q = 0; q < 4000; ++q) {
      const Vec3 p{rng.uniform(-1.1, 1.1), rng.uniform(-1.1, 1.1), rng.uniform(-1.1, 1.1)};
      const double rad = rng.uniform(0.0, 0.1);
      bool brute = false;
      for (std::size_t i = 0; i < c.size(); ++i) brute |= norm(p - c[i]) < rad + r[i];
      ASSERT_EQ(grid.overlaps(p, rad), brute) << "cell " << cell << " query " << q;
      hits += brute;
    }
    // Both outcomes must actually occur for the comparison to mean anything.
    EXPECT_GT(hits, 400);
    EXPECT_LT(hits, 3600);
  }
}

TEST(BeadSphereGrid, TouchingIsNotOverlapping) {
  SphereGrid grid(2.0, 0.5);
  grid.insert({0.0, 0.0, 0.0}, 0.25);
  EXPECT_FALSE(grid.overlaps({0.5, 0.0, 0.0}, 0.25));  // exactly touching (exact in binary)
  EXPECT_TRUE(grid.overlaps({0.5 - 1e-12, 0.0, 0.0}, 0.25));
}

}  // namespace
}  // namespace tetragel::bead
