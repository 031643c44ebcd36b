// The stopping rule of Eq. 8 (paper §2.2.2) on constructed sequences of per-iteration bests:
//   Delta_t = (f_best(t) - f_best(t-3)) / (|f_best(t-3)| + 1e-8),
// stop when t >= 5 and |Delta_t| < 0.05, or at the maximum iteration count.
#include <gtest/gtest.h>

#include <stdexcept>

#include "orchestrator/calibrate/bayes_opt.h"

namespace tetragel::calibrate {
namespace {

using Seq = std::vector<std::optional<double>>;

ConvergenceCheck at(const Seq& s, std::size_t t, const StoppingOptions& o = {},
                    std::optional<double> prior = std::nullopt) {
  return check_convergence(std::span(s).first(t), o, prior);
}

TEST(Convergence, PaperRunStopsThreeIterationsAfterTheOptimum) {
  // The optimum in iteration 5, then no improvement: the paper ran 8 iterations.
  const Seq s{1.0, 0.6, 0.4, 0.3, 0.25, 0.26, 0.31, 0.27};
  for (std::size_t t = 1; t <= 7; ++t) EXPECT_FALSE(at(s, t).stop()) << t;
  const ConvergenceCheck c = at(s, 8);
  EXPECT_EQ(c.reason, StopReason::kConverged);
  EXPECT_EQ(c.iterations, 8u);
  EXPECT_DOUBLE_EQ(*c.delta, 0.0);
  EXPECT_DOUBLE_EQ(*at(s, 7).delta, (0.25 - 0.3) / (0.3 + 1e-8));  // -0.167: still improving
  EXPECT_EQ(*c.best_so_far[6], 0.25);  // the running minimum, not the iteration's own best
}

TEST(Convergence, LargeImprovementsDoNotStop) {
  // Delta_t is negative while improving; read literally, "Delta_t < 0.05" would stop here.
  const Seq s{10.0, 5.0, 2.0, 1.0, 0.5, 0.2};
  const ConvergenceCheck c = at(s, 6);
  EXPECT_LT(*c.delta, -0.05);
  EXPECT_FALSE(c.stop());
}

TEST(Convergence, ThresholdIsOnTheRelativeImprovementOverThreeIterations) {
  const Seq just_below{2.0, 1.0, 1.0, 1.0, 0.951};
  EXPECT_EQ(at(just_below, 5).reason, StopReason::kConverged);
  const Seq just_above{2.0, 1.0, 1.0, 1.0, 0.949};
  EXPECT_EQ(at(just_above, 5).reason, StopReason::kContinue);
  // The denominator is |f_best(t-3)|: negative objectives work the same way.
  const Seq negative{-2.0, -10.0, -10.0, -10.0, -10.4};
  EXPECT_NEAR(*at(negative, 5).delta, -0.04, 1e-9);
  EXPECT_EQ(at(negative, 5).reason, StopReason::kConverged);
}

TEST(Convergence, NeedsAtLeastFiveIterations) {
  const Seq flat{1.0, 1.0, 1.0, 1.0, 1.0};
  EXPECT_DOUBLE_EQ(*at(flat, 4).delta, 0.0);
  EXPECT_FALSE(at(flat, 4).stop());
  EXPECT_EQ(at(flat, 5).reason, StopReason::kConverged);
}

TEST(Convergence, ZetaKeepsAZeroObjectiveFinite) {
  EXPECT_DOUBLE_EQ(relative_improvement(0.0, 0.0), 0.0);
  EXPECT_NEAR(relative_improvement(-1e-9, 0.0), -0.1, 1e-12);
  const Seq zeros{0.0, 0.0, 0.0, 0.0, 0.0};
  EXPECT_EQ(at(zeros, 5).reason, StopReason::kConverged);
}

TEST(Convergence, FailedIterationsCarryTheBestForward) {
  const Seq s{std::nullopt, std::nullopt, 1.0, std::nullopt, 0.99, std::nullopt};
  // t = 5: f_best(2) does not exist yet, so Delta is undefined and the run goes on.
  EXPECT_FALSE(at(s, 5).delta.has_value());
  EXPECT_FALSE(at(s, 5).stop());
  const ConvergenceCheck c = at(s, 6);
  EXPECT_EQ(*c.best_so_far[5], 0.99);
  EXPECT_NEAR(*c.delta, -0.01, 1e-9);
  EXPECT_EQ(c.reason, StopReason::kConverged);
}

TEST(Convergence, PriorBestServesAsIterationZero) {
  const Seq s{0.5, 0.5, 0.5, 0.5, 0.5};
  EXPECT_NEAR(*at(s, 3, {}, 1.0).delta, -0.5, 1e-7);  // zeta in the denominator
  // Counting the design's best of 0.2 the optimiser never improved: converged at t = 5.
  const ConvergenceCheck c = at(s, 5, {}, 0.2);
  EXPECT_EQ(*c.best_so_far[0], 0.2);
  EXPECT_EQ(c.reason, StopReason::kConverged);
}

TEST(Convergence, StopsAtTheMaximumIterationCount) {
  Seq s;
  for (int t = 0; t < 12; ++t) s.emplace_back(1.0 / (1 << t));  // halving: never converges
  StoppingOptions o;
  o.max_iterations = 10;
  EXPECT_EQ(at(s, 9, o).reason, StopReason::kContinue);
  EXPECT_EQ(at(s, 10, o).reason, StopReason::kMaxIterations);
  EXPECT_EQ(at(s, 12, o).reason, StopReason::kMaxIterations);
}

TEST(Convergence, RejectsBadInput) {
  EXPECT_THROW(check_convergence(Seq{NAN}), std::invalid_argument);
  StoppingOptions o;
  o.window = 0;
  EXPECT_THROW(check_convergence(Seq{1.0}, o), std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::calibrate
