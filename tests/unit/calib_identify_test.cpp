// Identifiability of calibrated parameters (orchestrator/calibrate/identify.h): on constructed
// noisy objectives whose answer is known, the profile interval of a parameter that matters is
// narrow and holds the true optimum, that of a parameter that does not matter spans its range.
#include <gtest/gtest.h>

#include <cmath>

#include "orchestrator/calibrate/design.h"
#include "orchestrator/calibrate/identify.h"
#include "orchestrator/calibrate/random.h"

namespace tetragel::calibrate {
namespace {

// A seeded normal deviate (Box-Muller on the calibration's own generator).
double normal(detail::SplitMix64& random) {
  const double u1 = 1.0 - random.uniform(), u2 = random.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

// f = a (x2 - 2.1)^2 / 0.06^2 + noise: x1 plays no part, x2 has its optimum at 2.1.
std::vector<Evaluation> sampled(std::size_t n, double a, double noise_sd, std::uint64_t seed) {
  const std::vector<Parameter> box{{"h11", 100.0, 500.0}, {"s_max", 2.04, 2.16}};
  detail::SplitMix64 random(seed);
  std::vector<Evaluation> out;
  for (const Point& x : latin_hypercube(box, n, seed)) {
    const double d = (x[1] - 2.1) / 0.06;
    out.push_back({x, a * d * d + noise_sd * normal(random)});
  }
  return out;
}

const std::vector<Parameter> kBox{{"h11", 100.0, 500.0}, {"s_max", 2.04, 2.16}};

TEST(Identifiability, ANarrowOptimumIsIdentifiedAndAnIrrelevantParameterIsNot) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto id = identifiability(sampled(25, 0.3, 0.02, seed), kBox, seed);
    ASSERT_TRUE(id.has_value());
    ASSERT_EQ(id->parameters.size(), 2u);
    const ParameterInterval& h = id->parameters[0];
    const ParameterInterval& s = id->parameters[1];
    // h11 does not enter the objective: nothing excludes any of its values.
    EXPECT_FALSE(h.identified) << seed;
    EXPECT_LT(h.lo, 100.0 + 0.1 * 400.0) << seed;
    EXPECT_GT(h.hi, 500.0 - 0.1 * 400.0) << seed;
    // s_max: 2 noise sd above the minimum of 0.3 d^2 is |d| <= ~0.37 (x2 within ~0.022 of 2.1),
    // widened by the GP's own uncertainty; well inside half the range.
    EXPECT_TRUE(s.identified) << seed << ": " << s.lo << " " << s.hi;
    EXPECT_LE(s.lo, 2.1) << seed;
    EXPECT_GE(s.hi, 2.1) << seed;
    EXPECT_GT(s.lo, 2.04 + 0.005) << seed;
    EXPECT_LT(s.hi, 2.16 - 0.005) << seed;
    // The nugget found the evaluation noise (0.02) to within a factor of two.
    EXPECT_GT(id->noise_sd, 0.01) << seed;
    EXPECT_LT(id->noise_sd, 0.04) << seed;
  }
}

// The GP's minimum pools every evaluation: on a noisy objective it lies nearer the true optimum
// (on average over seeds) than the best single evaluation, which is partly the luckiest draw,
// and inside the indistinguishable interval.
TEST(Identifiability, TheGpMinimumIsNearerTheOptimumThanTheBestEvaluation) {
  double gp_error = 0.0, best_error = 0.0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto id = identifiability(sampled(12, 0.3, 0.05, seed), kBox, seed);
    ASSERT_TRUE(id.has_value());
    const ParameterInterval& s = id->parameters[1];
    gp_error += std::abs(s.model_best - 2.1);
    best_error += std::abs(s.best - 2.1);
    EXPECT_GE(s.model_best, s.lo) << seed;
    EXPECT_LE(s.model_best, s.hi) << seed;
  }
  // Measured: mean |error| 0.0073 against 0.0100 (12 Latin-hypercube points, noise 0.05 on an
  // objective that rises by 0.3 over 0.06 in s_max).
  EXPECT_LT(gp_error, best_error);
}

TEST(Identifiability, NoiseAsLargeAsTheEffectIdentifiesNothing) {
  // The objective's whole variation over the box (0.3 at the edges) is 1.5 noise sd.
  const auto id = identifiability(sampled(25, 0.3, 0.2, 4), kBox, 4);
  ASSERT_TRUE(id.has_value());
  EXPECT_FALSE(id->parameters[0].identified);
  EXPECT_FALSE(id->parameters[1].identified);
}

TEST(Identifiability, FailedEvaluationsAreIgnoredAndTooFewGiveNoAnswer) {
  std::vector<Evaluation> few = sampled(4, 0.3, 0.02, 5);
  EXPECT_FALSE(identifiability(few, kBox, 5).has_value());
  few.push_back({{300.0, 2.1}, std::nullopt});  // a failure is not a fifth evaluation
  EXPECT_FALSE(identifiability(few, kBox, 5).has_value());
  few.push_back({{300.0, 2.1}, 0.0});
  const auto id = identifiability(few, kBox, 5);
  ASSERT_TRUE(id.has_value());
  EXPECT_EQ(id->evaluations, 5u);
}

TEST(Identifiability, IsDeterministicForASeed) {
  const auto a = identifiability(sampled(20, 0.3, 0.02, 6), kBox, 6);
  const auto b = identifiability(sampled(20, 0.3, 0.02, 6), kBox, 6);
  ASSERT_TRUE(a && b);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(a->parameters[i].lo, b->parameters[i].lo);
    EXPECT_EQ(a->parameters[i].hi, b->parameters[i].hi);
  }
}

}  // namespace
}  // namespace tetragel::calibrate
