// Tetrapod geometry (solver/state/particles.h): the regular tetrahedron of member centres and the
// isotropic moment of inertia, against the definitions (distances, a direct sum of the inertia
// tensor of four solid spheres).
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "solver/state/particles.h"
#include "tests/support/compare.h"

namespace tetragel {
namespace {

using test::RelativelyNear;

// A 3x3 inertia tensor, row-major.
using Tensor = std::array<std::array<double, 3>, 3>;

// I = sum_k [ 2/5 m r^2 1 + m (|a_k|^2 1 - a_k a_k^T) ] about the origin (parallel axis theorem
// for each solid sphere), computed component by component.
Tensor direct_inertia(const std::array<Vec3, 4>& centres, double m, double r) {
  Tensor t{};
  for (const Vec3& a : centres) {
    const double c[3] = {a.x, a.y, a.z};
    for (int p = 0; p < 3; ++p)
      for (int q = 0; q < 3; ++q)
        t[p][q] += m * ((p == q ? norm2(a) : 0.0) - c[p] * c[q]) + (p == q ? 0.4 * m * r * r : 0.0);
  }
  return t;
}

TEST(TetrapodGeometry, RegularTetrahedronHasTheRightShape) {
  for (double xi : {1e-5, 1.365e-4, 2.0}) {
    const std::array<Vec3, 4> v = regular_tetrahedron(xi);
    Vec3 centroid{};
    for (const Vec3& a : v) {
      EXPECT_TRUE(RelativelyNear(norm(a), xi, 1e-15)) << "circumradius, xi = " << xi;
      centroid += a * 0.25;
    }
    // Centroid at the origin (absolute, against the size xi).
    EXPECT_LT(norm(centroid), 1e-15 * xi);
    // All six edges equal xi sqrt(8/3).
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j)
        EXPECT_TRUE(RelativelyNear(norm(v[i] - v[j]), xi * std::sqrt(8.0 / 3.0), 1e-15))
            << "edge " << i << "-" << j;
    // The documented orientation: first vertex on +z.
    EXPECT_EQ(v[0].x, 0.0);
    EXPECT_EQ(v[0].y, 0.0);
    EXPECT_EQ(v[0].z, xi);
  }
}

TEST(TetrapodGeometry, InertiaIsIsotropicAndMatchesTheDirectSum) {
  const double m = 2.7e-11, r = 1.665e-5;
  for (double xi : {0.5 * r, 4.1 * 2 * r}) {
    const std::array<Vec3, 4> v = regular_tetrahedron(xi);
    const Tensor t = direct_inertia(v, m, r);
    const double iso = tetrapod_inertia(m, r, xi);
    for (int p = 0; p < 3; ++p) {
      // 1e-14: sums of four terms of similar size.
      EXPECT_TRUE(RelativelyNear(t[p][p], iso, 1e-14)) << "diagonal " << p << ", xi = " << xi;
      for (int q = 0; q < 3; ++q) {
        if (p != q) {
          EXPECT_LT(std::fabs(t[p][q]), 1e-14 * iso) << "off-diagonal " << p << q;
        }
      }
    }
  }
}

TEST(TetrapodGeometry, InertiaIsIsotropicInAnyOrientation) {
  // Rotate the tetrahedron by an arbitrary rotation: the tensor stays a multiple of 1.
  const double m = 1.0, r = 0.3, xi = 1.1;
  const Quat q = normalized(Quat{0.3, -0.5, 0.7, 0.2});
  std::array<Vec3, 4> v = regular_tetrahedron(xi);
  for (Vec3& a : v) a = rotate(q, a);
  const Tensor t = direct_inertia(v, m, r);
  const double iso = tetrapod_inertia(m, r, xi);
  for (int p = 0; p < 3; ++p) {
    EXPECT_TRUE(RelativelyNear(t[p][p], iso, 1e-14));
    for (int q2 = 0; q2 < 3; ++q2) {
      if (p != q2) {
        EXPECT_LT(std::fabs(t[p][q2]), 1e-14 * iso);
      }
    }
  }
  // Hand value: 4 * 2/5 * 0.09 + 8/3 * 1.21.
  EXPECT_TRUE(RelativelyNear(iso, 0.144 + 8.0 / 3.0 * 1.21, 1e-15));
}

}  // namespace
}  // namespace tetragel
