// The packing's random stream: reproducible and with the distributions it claims.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "solver/bead/random.h"

namespace tetragel::bead {
namespace {

constexpr int kSamples = 200000;
// Sample means are tested at 5 standard errors: a correct generator fails with p < 1e-6.
constexpr double kSigmas = 5.0;

TEST(BeadRandom, EngineIsTheStandardMt19937_64) {
  // [rand.predef]: the 10000th output of a default-constructed mt19937_64 is
  // 9981545732273789042; the bit-identical promise rests on it.
  std::mt19937_64 e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ULL);
}

TEST(BeadRandom, SameSeedSameStreamDifferentSeedDifferentStream) {
  PackingRng a(42), b(42), c(43);
  int differ = 0;
  for (int i = 0; i < 100; ++i) {
    const double x = a.uniform01();
    EXPECT_EQ(x, b.uniform01());
    if (x != c.uniform01()) ++differ;
  }
  EXPECT_EQ(differ, 100);
}

TEST(BeadRandom, Uniform01HasRangeGridMeanAndVariance) {
  PackingRng rng(1);
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const double u = rng.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    // 53 random bits: u 2^53 is an integer.
    const double scaled = u * 9007199254740992.0;
    ASSERT_EQ(scaled, std::floor(scaled));
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / kSamples;
  EXPECT_NEAR(mean, 0.5, kSigmas * std::sqrt(1.0 / 12.0 / kSamples));
  // Var(u^2) = 1/5 - 1/9 = 4/45.
  EXPECT_NEAR(sum2 / kSamples, 1.0 / 3.0, kSigmas * std::sqrt(4.0 / 45.0 / kSamples));
}

TEST(BeadRandom, UnitVectorsAreIsotropic) {
  PackingRng rng(2);
  Vec3 mean;
  double zz = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const Vec3 v = rng.unit_vector();
    ASSERT_NEAR(norm(v), 1.0, 1e-15);
    mean += v;
    zz += v.z * v.z;
  }
  mean *= 1.0 / kSamples;
  // Each component has variance 1/3; z^2 has variance 1/5 - 1/9 = 4/45.
  const double se = kSigmas * std::sqrt(1.0 / 3.0 / kSamples);
  EXPECT_NEAR(mean.x, 0.0, se);
  EXPECT_NEAR(mean.y, 0.0, se);
  EXPECT_NEAR(mean.z, 0.0, se);
  EXPECT_NEAR(zz / kSamples, 1.0 / 3.0, kSigmas * std::sqrt(4.0 / 45.0 / kSamples));
}

TEST(BeadRandom, PointsInShellAreUniformInVolume) {
  PackingRng rng(3);
  const double lo = 0.4, hi = 1.0;
  const double lo3 = lo * lo * lo, hi3 = hi * hi * hi;
  // Uniform in volume: r^3 is uniform on [lo^3, hi^3], so half of the points lie below
  // r_half = cbrt((lo^3 + hi^3) / 2).
  const double r_half = std::cbrt(0.5 * (lo3 + hi3));
  int below = 0;
  Vec3 mean;
  for (int i = 0; i < kSamples; ++i) {
    const Vec3 p = rng.point_in_shell(lo, hi);
    const double r = norm(p);
    ASSERT_GE(r, lo * (1.0 - 1e-15));
    ASSERT_LE(r, hi * (1.0 + 1e-15));
    if (r < r_half) ++below;
    mean += p;
  }
  EXPECT_NEAR(static_cast<double>(below) / kSamples, 0.5, kSigmas * std::sqrt(0.25 / kSamples));
  EXPECT_LT(norm(mean * (1.0 / kSamples)), kSigmas * std::sqrt(1.0 / kSamples));
}

TEST(BeadRandom, RotationsAreHaarDistributed) {
  // Under the Haar measure on SO(3) the unit quaternion is uniform on S^3, and the rotation
  // matrix has mean zero: a rotated fixed vector is uniform on the sphere.
  PackingRng rng(4);
  double w2 = 0.0, x2 = 0.0, w4 = 0.0;
  Vec3 mean_ez;
  for (int i = 0; i < kSamples; ++i) {
    const Quat q = rng.rotation();
    ASSERT_NEAR(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-15);
    w2 += q.w * q.w;
    x2 += q.x * q.x;
    w4 += q.w * q.w * q.w * q.w;
    mean_ez += rotate(q, {0.0, 0.0, 1.0});
  }
  // For uniform q on S^3 (d = 4): E[q_i^2k] = (2k-1)!! / (d (d+2) ... (d+2k-2)), so
  // E[q_i^2] = 1/4, E[q_i^4] = 1/8, E[q_i^8] = 7/128, Var(q_i^2) = 1/16, Var(q_i^4) = 5/128.
  EXPECT_NEAR(w2 / kSamples, 0.25, kSigmas * std::sqrt(1.0 / 16.0 / kSamples));
  EXPECT_NEAR(x2 / kSamples, 0.25, kSigmas * std::sqrt(1.0 / 16.0 / kSamples));
  EXPECT_NEAR(w4 / kSamples, 0.125, kSigmas * std::sqrt(5.0 / 128.0 / kSamples));
  mean_ez *= 1.0 / kSamples;
  EXPECT_LT(norm(mean_ez), kSigmas * std::sqrt(1.0 / kSamples));
}

}  // namespace
}  // namespace tetragel::bead
