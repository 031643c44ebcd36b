// Class I icosahedral geodesic spheres: topology, vertices on the sphere, and the published chord
// factors of the common Class I (method 1) domes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "solver/bead/geodesic.h"

namespace tetragel::bead {
namespace {

std::vector<double> distinct_chords(const GeodesicSphere& g) {
  std::vector<double> chords;
  for (const auto& f : g.faces) {
    for (int k = 0; k < 3; ++k)
      chords.push_back(norm(g.vertices[f[k]] - g.vertices[f[(k + 1) % 3]]));
  }
  std::sort(chords.begin(), chords.end());
  std::vector<double> distinct;
  for (double c : chords) {
    if (distinct.empty() || c - distinct.back() > 1e-9) distinct.push_back(c);
  }
  return distinct;
}

TEST(BeadGeodesic, TopologyOfAClosedTriangulatedSphere) {
  for (int f = 1; f <= 6; ++f) {
    const GeodesicSphere g = icosahedral_geodesic_sphere(f);
    EXPECT_EQ(g.frequency, f);
    EXPECT_EQ(g.n_faces(), static_cast<std::size_t>(20 * f * f));
    EXPECT_EQ(g.vertices.size(), static_cast<std::size_t>(10 * f * f + 2));
    // Every directed edge once and its reverse once: closed, consistently oriented, 30 f^2 edges.
    std::set<std::pair<int, int>> directed;
    for (const auto& face : g.faces) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_TRUE(directed.insert({face[k], face[(k + 1) % 3]}).second) << "f = " << f;
      }
    }
    for (const auto& [a, b] : directed) EXPECT_TRUE(directed.count({b, a})) << "f = " << f;
    EXPECT_EQ(directed.size(), static_cast<std::size_t>(2 * 30 * f * f));
    // Vertex valences: 12 of 5 (the icosahedron corners), the rest 6.
    std::map<int, int> valence;
    for (const auto& [a, b] : directed) ++valence[a];
    int fives = 0;
    for (const auto& [v, n] : valence) {
      EXPECT_TRUE(n == 5 || n == 6);
      if (n == 5) ++fives;
    }
    EXPECT_EQ(fives, 12);
  }
}

TEST(BeadGeodesic, VerticesOnTheUnitSphereAndFacesFaceOutward) {
  const GeodesicSphere g = icosahedral_geodesic_sphere(4);
  for (const Vec3& v : g.vertices) EXPECT_NEAR(norm(v), 1.0, 1e-15);
  for (std::size_t f = 0; f < g.n_faces(); ++f) {
    const Vec3 n = g.normal(f);
    EXPECT_NEAR(norm(n), 1.0, 1e-15);
    // A flat face of a convex polyhedron around the origin: the normal points away from it and
    // all three corners are at the same distance along it.
    EXPECT_GT(dot(n, g.centroid(f)), 0.9);
    const auto c = g.corners(f);
    EXPECT_NEAR(dot(n, c[0]), dot(n, c[1]), 1e-15);
    EXPECT_NEAR(dot(n, c[0]), dot(n, c[2]), 1e-15);
  }
}

TEST(BeadGeodesic, FrequencyOneIsTheIcosahedron) {
  const auto chords = distinct_chords(icosahedral_geodesic_sphere(1));
  ASSERT_EQ(chords.size(), 1u);
  // Edge of the icosahedron inscribed in the unit sphere: 4 / sqrt(10 + 2 sqrt 5).
  EXPECT_NEAR(chords[0], 4.0 / std::sqrt(10.0 + 2.0 * std::sqrt(5.0)), 1e-15);
}

TEST(BeadGeodesic, ChordFactorsMatchPublishedClassIDomes) {
  // Strut chord factors (unit radius) of the Class I icosahedral domes, as tabulated for dome
  // builders (e.g. desertdomes.com 2V, 3V, 4V tables), given there to 5 decimals: tolerance 6e-6.
  const std::vector<std::vector<double>> published = {
      {0.54653, 0.61803},
      {0.34862, 0.40355, 0.41241},
      {0.25318, 0.29453, 0.29524, 0.29859, 0.31287, 0.32492}};
  for (int f = 2; f <= 4; ++f) {
    const auto chords = distinct_chords(icosahedral_geodesic_sphere(f));
    const auto& expected = published[f - 2];
    ASSERT_EQ(chords.size(), expected.size()) << "f = " << f;
    for (std::size_t k = 0; k < chords.size(); ++k) EXPECT_NEAR(chords[k], expected[k], 6e-6);
  }
}

TEST(BeadGeodesic, FaceAreaSpread) {
  // Class I method 1 faces are not equal: near the 12 five-fold corners they are smallest. The
  // spread (max / min area) is 1.187 at 2v and 1.505 at 4v; the flat faces cover 92.8% and
  // 98.1% of the sphere's area. Pinned to 3 decimals.
  const std::vector<std::pair<int, double>> spread = {{2, 1.1873}, {4, 1.5055}};
  const std::vector<double> coverage = {0.92835, 0.98112};
  for (std::size_t i = 0; i < spread.size(); ++i) {
    const GeodesicSphere g = icosahedral_geodesic_sphere(spread[i].first);
    double lo = 1e9, hi = 0.0, total = 0.0;
    for (std::size_t f = 0; f < g.n_faces(); ++f) {
      lo = std::min(lo, g.area(f));
      hi = std::max(hi, g.area(f));
      total += g.area(f);
    }
    EXPECT_NEAR(hi / lo, spread[i].second, 1e-3);
    EXPECT_NEAR(total / (4.0 * M_PI), coverage[i], 1e-3);
  }
}

TEST(BeadGeodesic, RejectsFrequencyBelowOne) {
  EXPECT_THROW(icosahedral_geodesic_sphere(0), std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::bead
