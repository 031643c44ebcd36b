#pragma once
// How well a calibration pinned its parameters down: the region of the parameter box that the
// evaluations cannot tell apart from the best, and its extent along each parameter.
//
// A Gaussian process (gp.h) is fitted to the successful evaluations. Its nugget estimates the
// scatter of one evaluation's objective (packing-seed noise: the bead is chaotic, two
// near-identical parameter sets give objectives that differ by this much). A point x is
// *indistinguishable* from the best when
//
//   mu(x) - mu_min <= k * sqrt(sigma_n^2 + sigma_f^2(x)),   k = 2,
//
// with mu the GP mean, mu_min its minimum over the box, sigma_n the nugget's standard deviation
// and sigma_f^2(x) the GP's own uncertainty at x (so an unexplored region is not excluded either).
// The region is sampled (a Latin hypercube plus the evaluated points; deterministic for a seed),
// and each parameter's interval is the projection of the region on its axis: the profile
// interval, which allows for the other parameters compensating. A parameter is called
// *identified* when its interval spans at most half of its range.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "orchestrator/calibrate/bayes_opt.h"
#include "orchestrator/calibrate/design.h"

namespace tetragel::calibrate {

struct IdentifyOptions {
  double k = 2.0;  // the threshold in combined standard deviations
  std::size_t samples_per_dimension = 2000;
  double identified_fraction = 0.5;  // interval / range at most this: identified
  std::size_t min_evaluations = 5;   // fewer successful evaluations: no answer
};

struct ParameterInterval {
  std::string name;
  double min = 0.0, max = 0.0;  // the calibration bounds
  double best = 0.0;            // at the best evaluation
  // Where the GP's mean is lowest (mu_min): the estimate that pools every evaluation, steadier
  // than the best single one when the objective is noisy.
  double model_best = 0.0;
  double lo = 0.0, hi = 0.0;  // the profile interval
  bool identified = false;
  bool log_scale = false;  // searched in log10 (design.h): identified is judged in decades
};

struct Identifiability {
  std::size_t evaluations = 0;  // successful ones the GP was fitted to
  double noise_sd = 0.0;        // sigma_n, in the objective's units
  double model_minimum = 0.0;   // mu_min (at each parameter's model_best)
  std::size_t region_samples = 0, samples = 0;
  std::vector<ParameterInterval> parameters;
};

// history: the evaluations in the space of `bounds` (failed ones are ignored); `best` is the
// point of the best evaluation. nullopt with fewer than options.min_evaluations successes.
std::optional<Identifiability> identifiability(std::span<const Evaluation> history,
                                               std::span<const Parameter> bounds,
                                               std::uint64_t seed,
                                               const IdentifyOptions& options = {});

void to_json(nlohmann::json& j, const Identifiability& id);

}  // namespace tetragel::calibrate
