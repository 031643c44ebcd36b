#pragma once
// Runs a calibration campaign (paper section 2.2.2; docs/calibration.md) through the job store:
//
//   screening     the 2^k full factorial at the bounds (design.h), one point = `seeds` jobs;
//                 then the ANOVA of main effects and two-factor interactions (anova.h) on the
//                 objective; parameters significant at alpha (alone or in an interaction) go on,
//                 the others are fixed at mid-range. With screening "none": a space-filling
//                 start of `initial_points` points and every parameter goes on.
//   optimisation  iteration t = 1, 2, ...: a batch of `batch_size` points from the Gaussian
//                 process and Expected Improvement with the Kriging believer (bayes_opt.h), run,
//                 evaluated; stop by Eq. 8 (|Delta_t| < tolerance after min_iterations) or at
//                 max_iterations.
//
// The objective of a point is the RMSLE (log1p or relative, over the window) between the mean
// force-strain curve of its done realisations (the campaign's aggregate) and the target curve
// (objective.h). A point whose realisations all failed is `failed`: left out of the ANOVA and
// imputed with the worst objective in the surrogate (never proposed again).
//
// Everything lives in the database (calibration_points, calibration_state; docs/database.md):
// a point is written before its jobs are submitted, the stage's decisions when they are taken.
// Killed at any moment and run again, the calibration continues where it stopped, with the same
// points: the solver's results are bit-identical for a seed, and the proposals are
// deterministic for the history and the campaign's seed.
#include <spdlog/logger.h>

#include <optional>
#include <string>
#include <vector>

#include "orchestrator/calibrate/anova.h"
#include "orchestrator/calibrate/design.h"
#include "orchestrator/calibrate/identify.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/exec/runner.h"

namespace tetragel::calibrate {

struct CalibrationPoint {
  std::size_t position = 0;
  std::string stage;          // factorial | initial | optimisation
  int iteration = 0;          // 0 for the screening stage
  nlohmann::json parameters;  // name -> value, every calibrated parameter
  std::string param_set_id;
  std::string status;  // pending | evaluated | failed
  std::optional<double> objective;
  std::size_t n_done = 0, n_failed = 0;
};

struct CalibrationReport {
  std::string stage;  // screening | optimisation | converged | max_iterations | failed (every start
                      // point failed: not stored, read from the points)
  std::vector<CalibrationPoint> points;
  std::optional<AnovaTable> anova;
  std::vector<std::string> active;  // parameters that went on to the optimisation
  nlohmann::json fixed;             // name -> value of those fixed at mid-range
  std::optional<std::size_t> best;  // index into points
  // Per optimisation iteration t = 1..: the best objective of that iteration, and the best so far
  // (including the screening stage), and Delta_t where defined.
  std::vector<std::optional<double>> iteration_best, best_so_far;
  std::optional<double> last_delta;
  bool finished() const { return stage == "converged" || stage == "max_iterations"; }
};

struct CalibrationSummary {
  exec::RunSummary last_run;  // the last batch's run
  std::size_t batches = 0;    // run_campaign calls of this invocation
  CalibrationReport report;
  bool interrupted = false;  // a signal stopped it; run again to continue
};

// Submits and runs the calibration to its end. Throws std::invalid_argument on a target that
// cannot be found, store::Error on database errors.
CalibrationSummary run_calibration(store::Database& db, const campaign::Campaign& campaign,
                                   exec::Executor& executor, const exec::RunOptions& options,
                                   spdlog::logger& log);

// Records the campaign (created, or its definition updated) with the jobs of the points it
// already has; no new points. What `tetragel submit` does for a calibration.
store::SubmitReport submit_calibration(store::Database& db, const campaign::Campaign& campaign);

// What the store holds about a calibration campaign (for query and plot).
CalibrationReport read_calibration(store::Database& db, std::int64_t campaign_id);

// The calibrated parameters of a calibration campaign, with their bounds, in the campaign's
// order.
std::vector<Parameter> calibrated_parameters(const campaign::Campaign& campaign);

// How well the evaluated points pin the calibrated parameters down (identify.h), in the subspace
// that went on to the optimisation (every parameter while the screening has not decided).
// nullopt with too few successful evaluations.
std::optional<Identifiability> identify(const CalibrationReport& report,
                                        const campaign::Campaign& campaign);

}  // namespace tetragel::calibrate
