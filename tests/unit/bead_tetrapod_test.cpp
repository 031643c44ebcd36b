// Tetrapod geometry against closed forms of the regular tetrahedron, and the rotation helper.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "solver/bead/random.h"
#include "solver/bead/tetrapod.h"
#include "solver/state/particles.h"

namespace tetragel::bead {
namespace {

// Double rounding on numbers of order 1: a few ulps.
constexpr double kTight = 1e-14;

TEST(BeadTetrapod, OffsetsAreARegularTetrahedronOfTheGivenCircumradius) {
  const double xi = 1.3653e-4;
  const auto v = tetrapod_offsets(xi);
  Vec3 sum;
  for (const Vec3& p : v) {
    EXPECT_NEAR(norm(p) / xi, 1.0, kTight);
    sum += p;
  }
  EXPECT_LT(norm(sum) / xi, kTight);
  // Edge of the regular tetrahedron inscribed in a sphere of radius xi: xi sqrt(8/3).
  for (int a = 0; a < 4; ++a) {
    for (int b = a + 1; b < 4; ++b) {
      EXPECT_NEAR(norm(v[a] - v[b]) / (xi * std::sqrt(8.0 / 3.0)), 1.0, kTight);
    }
  }
  // Apex on +z, base in the plane z = -xi/3 (the inradius), base sphere 1 on the +x side.
  EXPECT_NEAR(v[0].z / xi, 1.0, kTight);
  for (int k = 1; k < 4; ++k) EXPECT_NEAR(v[k].z / xi, -1.0 / 3.0, kTight);
  EXPECT_NEAR(v[1].y / xi, 0.0, kTight);
  EXPECT_GT(v[1].x, 0.0);
}

TEST(BeadTetrapod, OffsetsAreTheSolverStateConvention) {
  const auto a = tetrapod_offsets(2.5);
  const auto b = regular_tetrahedron(2.5);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(a[k].x, b[k].x);
    EXPECT_EQ(a[k].y, b[k].y);
    EXPECT_EQ(a[k].z, b[k].z);
  }
}

TEST(BeadTetrapod, SecondMomentOfTheVerticesIsIsotropic) {
  // sum_k v_k v_k^T = (4/3) xi^2 I: the reason one scalar inertia describes a tetrapod.
  const double xi = 0.7;
  const auto v = tetrapod_offsets(xi);
  double m[3][3] = {};
  for (const Vec3& p : v) {
    const double c[3] = {p.x, p.y, p.z};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += c[i] * c[j];
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(m[i][j], i == j ? 4.0 / 3.0 * xi * xi : 0.0, kTight) << i << "," << j;
    }
  }
}

TEST(BeadTetrapod, SolidVolumeIsFourSpheres) {
  const TetrapodGeometry g{1.665e-5, 1.3653e-4};
  EXPECT_NEAR(tetrapod_solid_volume(g) / (16.0 / 3.0 * M_PI * std::pow(1.665e-5, 3)), 1.0, kTight);
}

TEST(BeadTetrapod, SphereCentresAreOffsetsRotatedAndShifted) {
  const TetrapodGeometry g{0.1, 1.0};
  const Vec3 c{1.0, 2.0, 3.0};
  // A quarter turn about z maps body x to space y.
  const Quat q{std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)};
  const auto s = tetrapod_sphere_centres(g, c, q);
  const auto v = tetrapod_offsets(1.0);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(s[k].x, c.x - v[k].y, kTight);
    EXPECT_NEAR(s[k].y, c.y + v[k].x, kTight);
    EXPECT_NEAR(s[k].z, c.z + v[k].z, kTight);
  }
}

TEST(BeadTetrapod, QuatFromAxesKnownRotations) {
  // Quarter turn about z: (cos 45, 0, 0, sin 45).
  Quat q = quat_from_axes({0, 1, 0}, {-1, 0, 0}, {0, 0, 1});
  EXPECT_NEAR(q.w, std::sqrt(0.5), kTight);
  EXPECT_NEAR(q.z, std::sqrt(0.5), kTight);
  EXPECT_NEAR(q.x, 0.0, kTight);
  EXPECT_NEAR(q.y, 0.0, kTight);
  // Half turns (trace -1, the branches that divide by a diagonal element).
  q = quat_from_axes({1, 0, 0}, {0, -1, 0}, {0, 0, -1});
  EXPECT_NEAR(std::abs(q.x), 1.0, kTight);
  q = quat_from_axes({-1, 0, 0}, {0, 1, 0}, {0, 0, -1});
  EXPECT_NEAR(std::abs(q.y), 1.0, kTight);
  q = quat_from_axes({-1, 0, 0}, {0, -1, 0}, {0, 0, 1});
  EXPECT_NEAR(std::abs(q.z), 1.0, kTight);
}

TEST(BeadTetrapod, QuatFromAxesInvertsRotate) {
  PackingRng rng(7);
  for (int i = 0; i < 1000; ++i) {
    const Quat q = rng.rotation();
    const Quat back =
        quat_from_axes(rotate(q, {1, 0, 0}), rotate(q, {0, 1, 0}), rotate(q, {0, 0, 1}));
    // The same rotation: q and -q are the same, compare the action on two axes.
    for (const Vec3& e : {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0.3, -0.5, 0.8}}) {
      EXPECT_LT(norm(rotate(q, e) - rotate(back, e)), 1e-13);
    }
    EXPECT_NEAR(back.w * back.w + back.x * back.x + back.y * back.y + back.z * back.z, 1.0, kTight);
  }
}

}  // namespace
}  // namespace tetragel::bead
