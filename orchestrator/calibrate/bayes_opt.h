#pragma once
// Batch Bayesian optimisation for minimisation (stage 3 of a calibration, paper §2.2.2), as a
// pure state machine: the caller keeps the history of evaluated points (objective or failure),
// asks propose() for the next batch, runs it, appends the results, and asks
// check_convergence() whether to go on. Nothing here stores state or knows about jobs.
//
// propose():
//  1. The GP (gp.h) is fitted to the successful evaluations (hyperparameters by maximum marginal
//     likelihood, seeded).
//  2. Failed evaluations (the solver did not produce a result) are handled by options.failures:
//     kImputeWorst (default) gives them the worst successful objective, so the surrogate learns
//     to stay away from regions where the simulation breaks (the paper's failures sit at extreme
//     parameter combinations); kExclude leaves them out of the GP. Under both, a failed point
//     counts as evaluated: nothing closer than min_distance to it is proposed again.
//  3. Batch by Kriging believer: pick x maximising Expected Improvement
//       EI(x) = (f* - mu - xi) Phi(z) + sigma phi(z),  z = (f* - mu - xi) / sigma,
//     with f* the lowest value the GP has seen, then believe y(x) = mu(x): append it to the GP
//     with unchanged hyperparameters (Cholesky extension, no refit) so the variance, and EI,
//     collapse around x, and pick the next point, q times.
//  4. EI is maximised over the box from a seeded low-discrepancy candidate set (an R_d Kronecker
//     sequence with a random shift) plus the best evaluated points, the best few candidates
//     refined locally by BOBYQA (NLopt). A point closer than min_distance (in the unit box,
//     Euclidean) to an evaluated or already picked point is rejected; if EI is flat everywhere the
//     point that is farthest from all others is taken instead.
//  With fewer than two successful evaluations there is no surrogate: the batch is a space-filling
//  (maximin) selection from the candidate set.
//
// check_convergence(): Eq. 8 of the paper, see StoppingOptions.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <vector>

#include "orchestrator/calibrate/design.h"
#include "orchestrator/calibrate/gp.h"

namespace tetragel::calibrate {

struct Evaluation {
  Point x;                          // natural units, one value per parameter
  std::optional<double> objective;  // nullopt: the evaluation failed
};
void to_json(nlohmann::json& j, const Evaluation& e);
void from_json(const nlohmann::json& j, Evaluation& e);

enum class FailurePolicy { kImputeWorst, kExclude };

struct BatchOptions {
  std::size_t batch_size = 15;
  FailurePolicy failures = FailurePolicy::kImputeWorst;
  double xi = 0.0;               // EI margin, in the objective's standardised units
  double min_distance = 1e-3;    // unit-box distance below which two points count as the same
  std::size_t candidates = 0;    // per pick; 0: 200 + 100 d
  std::size_t local_starts = 4;  // best candidates refined by BOBYQA
  int local_evaluations = 150;   // per refinement
  GpFitOptions gp;
};

struct Proposal {
  std::vector<Point> points;  // natural units, batch_size of them
  // The GP fitted to the history (before the believer's fantasies); its JSON is the surrogate
  // state to store. Empty when there were fewer than two successful evaluations.
  std::optional<GaussianProcess> model;
  std::vector<double> expected_improvement;  // per point, when picked (0 for space-filling)
};

// Deterministic for (history, bounds, options, seed). Throws std::invalid_argument on invalid
// bounds or a history point of the wrong size.
Proposal propose(std::span<const Evaluation> history, std::span<const Parameter> bounds,
                 const BatchOptions& options, std::uint64_t seed);

// Expected improvement below f_best of a prediction (mean, variance), for minimisation.
double expected_improvement(double mean, double variance, double f_best, double xi = 0.0);

// Eq. 8: Delta_t = (f_best(t) - f_best(t - w)) / (|f_best(t - w)| + zeta), w = 3, zeta = 1e-8,
// f_best(t) the lowest objective up to iteration t. In minimisation f_best never increases, so
// Delta_t <= 0 and the paper's "Delta_t < 0.05" holds literally at every t; the rule it means is
// that the relative improvement over the last w iterations has fallen below 5 %, i.e.
// |Delta_t| < tolerance. Stop when at least min_iterations ran and |Delta_t| < tolerance, or when
// max_iterations ran.
struct StoppingOptions {
  std::size_t min_iterations = 5;
  std::size_t window = 3;
  double tolerance = 0.05;
  double zeta = 1e-8;
  std::size_t max_iterations = 20;
};

enum class StopReason { kContinue, kConverged, kMaxIterations };

struct ConvergenceCheck {
  StopReason reason = StopReason::kContinue;
  std::size_t iterations = 0;
  std::vector<std::optional<double>> best_so_far;  // f_best(t), t = 1..iterations
  std::optional<double> delta;                     // Delta at the last iteration, when defined

  bool stop() const { return reason != StopReason::kContinue; }
};

// iteration_best[t - 1]: the lowest objective among iteration t's successful evaluations
// (nullopt when all failed). prior_best: f_best(0), e.g. the best run of the factorial design,
// if the caller counts it (the paper's Delta is over the optimiser's iterations). Delta_t needs
// f_best(t - window) to exist.
ConvergenceCheck check_convergence(std::span<const std::optional<double>> iteration_best,
                                   const StoppingOptions& options = {},
                                   std::optional<double> prior_best = std::nullopt);

double relative_improvement(double f_now, double f_before, double zeta = 1e-8);

}  // namespace tetragel::calibrate
