#pragma once
// The hold and unloading metrics of both sides, by the recordings' own analysis functions
// (recordings/analysis/relaxation.h, cyclic.h): a simulated bead run's /series is turned into
// what those functions read (time, travel grown with compression, force) and a recording's hold
// is cut to the common duration compared. Then the per-group metrics for Locate (locate.h).
// docs/diagnose.md states the rules and why.
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/recording.h"
#include "orchestrator/stats/result_reader.h"

namespace tetragel::diagnose {

// A simulated run in the recordings' terms: real time [s] (alpha x the simulated time, alpha the
// run's derived.time_scale), travel [mm] of the upper wall since the first sample, the upper-wall
// force [N], the contact (first loading sample) and the bead's height there [mm].
struct SimulatedTest {
  std::vector<double> time_s, travel_mm, force_n;
  double contact_travel_mm = 0.0, diameter_mm = 0.0;
  // The first sample of a hold with the wall at rest (the series' phase 3); the size when the
  // series has none (then, as with 0, the hold is found from the first sample).
  // An accelerated run's force drops at the stop within one sample (its contact damping, which
  // goes with the wall's speed); the hold's metrics start after that step, as the recordings'
  // synthesis does (orchestrator/recordings/synth/solver_truth.cpp).
  std::size_t rest_index = 0;
};
// nullopt when the series never reaches contact (no loading sample).
std::optional<SimulatedTest> simulated_test(const stats::BeadSeries& series, double time_scale);

// The loading curve of a simulated run on the recordings' grid, with the strain origin and the
// diameter found as the recordings' analysis finds them (trigger, Hertz onset; analysis.h):
// the noise-free run is passed through analyse_recording as a recording whose probe starts at
// the run's first wall position. Without this the two sides measure strain from different
// origins: the solver from its first contact force, the analysis from the Hertz onset fitted
// past a 2 mN trigger, which on a mN bead lies a few um (~0.004 strain) away; with tens of
// replicates that offset alone is significant (docs/diagnose.md). A run whose approach is
// shorter than the trigger's baseline is given a longer approach at zero force, at the wall's
// speed before contact. nullopt with `why_not` when the analysis fails.
std::optional<std::vector<std::optional<double>>> simulated_loading_curve(
    const SimulatedTest& test, double rate_mm_s, const recordings::AnalysisOptions& options,
    std::string& why_not);

// The relaxation metrics of a simulated hold, over its first `limit_s` seconds when given. The
// wall stands exactly still on a simulated hold, so the hold is the samples at the deepest travel
// (a tolerance of 1 nm instead of the instrument's 2 um, which would take the last loading
// samples into the hold); the smoothing window is the recordings'.
std::optional<recordings::RelaxationMetrics> simulated_relaxation(
    const SimulatedTest& test, std::optional<double> limit_s,
    const recordings::RelaxationOptions& options = {});

// The cycle metrics of a simulated run. The solver ends the unloading at zero force and its
// force has no instrument noise: "zero force" is the recordings' threshold or 1 % of the peak
// force, whichever is smaller (the 1 mN threshold would be a tenth of a small bead's peak).
std::optional<recordings::CyclicMetrics> simulated_cycle(
    const SimulatedTest& test, const recordings::CyclicOptions& options = {});

// A recording's relaxation metrics over the first `limit_s` seconds of its hold: the samples
// after it are cut and the recording analysed again by the same pipeline (analyse_recording).
// nullopt when the analysis fails.
std::optional<recordings::RelaxationMetrics> recorded_relaxation(
    const recordings::Recording& recording, const recordings::AnalysisOptions& options,
    double hold_start_s, double limit_s);

// The hold metrics of one group from each side's per-test metrics (all over the same hold
// duration): F(t_c)/F(t0), t50, t80 and the stretched exponential's tau.
std::vector<PhaseMetric> hold_metrics(const std::vector<recordings::RelaxationMetrics>& simulated,
                                      const std::vector<recordings::RelaxationMetrics>& recorded);
// The unloading metrics: hysteresis, loss ratio, residual strain.
std::vector<PhaseMetric> unloading_metrics(const std::vector<recordings::CyclicMetrics>& simulated,
                                           const std::vector<recordings::CyclicMetrics>& recorded);

}  // namespace tetragel::diagnose
