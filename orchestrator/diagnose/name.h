#pragma once
// `tetragel diagnose`, step 2 (Name) at the screening level: which missing physics, if any,
// explains how the recordings differ from the model? Pure functions on curves already on the
// aggregation grid (no database; locate_inputs.h gathers them). docs/diagnose.md states the rules
// and why.
//
// The registry holds candidate explanations (none, drainage, viscoelastic, compliance,
// pre_compression, aging, size_scatter). Each is a cheap surrogate: a map from the baseline's
// simulated log-force curve ln F_sim(eps) and a recording's metadata (rate, diameter, age) to a
// predicted recording curve, with named parameters in physical units and prior ranges.
//
// Data: cells = protocol x rate x batch (one cell per rate without batches). Per cell and grid
// point of the window
//   r = ln mean_i F_rec,i - ln mean_i F_hat,i,   se^2 = cv_sim^2 / n_sim + s_pool^2 / n_cell,
// z = r / se, with s_pool the within-cell scatter of ln F pooled over all cells (a per-cell
// scatter from three replicates would make z heavy-tailed). A cell's mean z^2 over its points is
// ONE observation (the residuals along a curve are mostly one per-bead factor, as in locate.h).
// With the simulation's scatter known (n_sim >= 2) each cell adds a second observation, the
// scatter test: the replicates' residual variance around their own predictions against the
// simulation's, z_scat = Phi^-1(F_{n_cell-1, n_sim-1}(ratio)).
//
// A relaxation group with a hold on both sides (two or more values each) adds one observation to
// its first cell, the hold test: Welch's t of (mean ln r_rec - mean ln r_sim - shift_c),
// r = F(t_c)/F(t0), shift_c from predict_hold_log_shift, as a normal z (at most +-8). Each
// side's variance of ln r is pooled over the set's scored holds (as s_pool is over cells), with
// the summed degrees of freedom.
//
// Relaxation groups of bead sizes more than 15 % apart add one observation to drainage and to
// viscoelastic bonds only, the hold-time size test: the slope b of the recordings' ln t50 on
// ln d (every recording a point, each group's mean diameter), against the exponent each
// predicts (drainage t_d ~ d^2: 2; a Maxwell element's tau: 0), as a normal z (at most +-8)
// from Student's t. The model's own holds do not enter: it is the size law of the recorded
// relaxation time. (t50 within a finite hold t_c grows less than in proportion to the
// relaxation time once t_c is under ~3 times it, which biases b towards 0.)
//
// Fit: weighted least squares of the log residuals (the sum of the observations' z^2) on the
// training cells, within the prior ranges (NLopt BOBYQA from a fixed grid of starts).
// Score: the same sum on held-out cells (leave-one-rate-out, leave-one-protocol-out, or in
// sample), chi2_c over n observations; BIC-style penalty k ln(n); evidence against "none"
//   Delta_c = chi2_none - chi2_c - k_c ln(n);
// weights w_c ~ exp(Delta_c / 2) over the applicable candidates (Schwarz weights). The best
// candidate is named when Delta >= margin (6: "strong" on the Kass-Raftery scale); any other
// candidate within `tie` (2) of it is reported as tied with it. Drainage and viscoelastic bonds,
// which differ only in how their time grows with the bead size, are tied on one bead size, and on
// several unless one leads the other by the margin.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/stats/statistics.h"

namespace tetragel::diagnose {

enum class Mechanism {
  kNone,
  kDrainage,
  kViscoelastic,
  kCompliance,
  kPreCompression,
  kAging,
  kSizeScatter,
};
std::string to_string(Mechanism mechanism);

struct ParameterSpec {
  std::string name, unit;
  double lo = 0.0, hi = 0.0;  // prior range (the fit's bounds)
  bool log_scale = false;     // searched on ln(value)
  std::vector<double> starts;
  std::string meaning;
};

struct Candidate {
  Mechanism mechanism = Mechanism::kNone;
  std::string physics;  // plain words: what is missing when it wins
  std::string signature;
  std::vector<ParameterSpec> parameters;
};
// The registry, in a fixed order (none first).
const std::vector<Candidate>& candidates();
const Candidate& candidate(Mechanism mechanism);

// One analysed recording: its loading curve on the grid and its metadata.
struct ReplicateCurve {
  std::vector<std::optional<double>> force_n;  // [N] per grid point
  double diameter_mm = 0.0;
  std::optional<double> age_days;
  std::string batch;  // empty: the set gives none
};

// A relaxation group's hold, as Name scores it: ln F(t_c)/F(t0) over the common hold duration
// t_c (the simulated holds stretched to it under --quasi-static), per side its mean, variance
// and count (phase_metrics.h computes the ratios).
struct HoldEvidence {
  double duration_s = 0.0, strain = 0.0;  // t_c and the hold strain
  double rec_mean = 0.0, rec_var = 0.0, sim_mean = 0.0, sim_var = 0.0;
  std::size_t n_rec = 0, n_sim = 0;
  // The recordings' hold times: ln t50 (time to half the drop over t_c) of those that relax.
  double rec_log_t50_mean = 0.0, rec_log_t50_var = 0.0;
  std::size_t n_rec_t50 = 0;
};

// A cyclic group's unloading, as Name scores it: ln of the hysteresis (the energy the cycle
// dissipates [mJ]) per side, its mean, variance and count; the turning strain (the recordings'
// mean) and the model's mean loading and hysteresis work [mJ] (phase_metrics.h computes them).
struct CycleEvidence {
  double strain = 0.0;
  double rec_mean = 0.0, rec_var = 0.0, sim_mean = 0.0, sim_var = 0.0;
  std::size_t n_rec = 0, n_sim = 0;
  double sim_loading_work_mj = 0.0, sim_hysteresis_mj = 0.0;
};

// The share of a bead's contact force carried by each species pair (the solver's
// contact_force_shares, mean over the ensemble).
struct ContactShares {
  double tetrapod_tetrapod = 0.0, tetrapod_water = 0.0, water_water = 0.0;
};

// A rate group of one protocol: the baseline envelope and the recordings.
struct NameGroup {
  std::string param_set_id, protocol;
  double rate_mm_s = 0.0;
  std::vector<std::optional<PointStats>> simulated;
  std::vector<ReplicateCurve> replicates;
  // The simulated bead (stored scalars), for Model; nullopt when not stored.
  std::optional<double> sim_diameter_mm, sim_reduced_modulus_pa;
  // Its contact force by species pair at 30 % strain (fractions, summing to ~1), for Model.
  std::optional<ContactShares> sim_contact_shares;
  // The model's storage age [days] when the diagnosis has models of several ages (GroupInput's
  // model_age_days): the parameter sets of one model at its batches' ages are named together.
  std::optional<double> model_age_days;
  // Relaxation groups: the hold, when both sides have one.
  std::optional<HoldEvidence> hold;
  // Cyclic groups: the unloading, when both sides have one.
  std::optional<CycleEvidence> cycle;
};

// What a surrogate reads besides the baseline: the recording's test and the set's references.
struct ReplicateContext {
  double rate_mm_s = 0.0, diameter_mm = 0.0;
  std::optional<double> age_days;
};
struct SetReference {
  double diameter_mm = 0.0;        // geometric mean diameter of the set's replicates
  std::optional<double> age_days;  // mean age, when ages are given
};

// The name of drainage's and viscoelastic bonds' third parameter, B, fitted only on sets with
// holds (absent otherwise).
inline constexpr const char* kHoldRelaxationParameter = "B";

// The surrogate's change of a hold's ln F(t_c)/F(t0) against the baseline's, for a bead loaded
// to `strain` at the context's rate and held for `duration_s`: the relaxation mechanisms
// (drainage, viscoelastic: a standard-linear-solid reading of their rate factor, the excess over
// the relaxed limit decaying as exp(-t / t_relax), times 1 - B u (1 - exp(-t / t_relax)) with B the
// third parameter when given: a relaxation on hold with the same time that the loading's
// stiffening does not imply, B the share relaxing after an instant loading and u = 1 / (1 + y_L)
// the share of it still unrelaxed after the loading's y_L = t_L / t_relax); 0 for the others.
double predict_hold_log_shift(Mechanism mechanism, const std::vector<double>& parameters,
                              double strain, double duration_s, const ReplicateContext& context,
                              const SetReference& reference);

// The energy a standard linear solid's Maxwell arm dissipates over one triangular cycle (loading
// at a constant rate for t_L, unloading at the same rate), over the elastic loading work of a
// spring as stiff as the arm, as a function of y = t_L / t_relax:
//   2 (2 (y - 1 + e^-y) - (1 - e^-y)^2) / y^2,
// which vanishes for y -> 0 (too fast to relax) and as 4 / y for y -> inf (relaxed throughout).
double maxwell_cycle_loss(double y);

// The surrogate's change of a cycle's ln hysteresis against the baseline's, for recordings
// turned at `cycle.strain`, at the context's rate and with the given replicates' diameters and
// ages (their mean effect): drainage and viscoelastic bonds add their arm's dissipation,
// |A| maxwell_cycle_loss(t_L / t_relax) times the baseline's loading work (t_L = eps_max d / v);
// aging and size scatter scale the loop's energy as they scale the force (size: the force's
// d^p times the displacement's d); compliance (an elastic frame returns what it stores) and
// pre-compression (a shift of the strain origin) leave it.
double predict_cycle_log_shift(Mechanism mechanism, const std::vector<double>& parameters,
                               const CycleEvidence& cycle, double rate_mm_s,
                               const std::vector<ReplicateContext>& replicates,
                               const SetReference& reference);

// The surrogate's prediction ln F_hat on every grid point of `log_baseline` (ln F_sim, nullopt
// where the baseline has no positive value); nullopt where it cannot predict.
std::vector<std::optional<double>> predict_log_force(
    Mechanism mechanism, const std::vector<double>& parameters,
    const std::vector<std::optional<double>>& log_baseline, const stats::StrainGrid& grid,
    const ReplicateContext& context, const SetReference& reference);

enum class Holdout { kRate, kProtocol, kNone };
std::string to_string(Holdout holdout);

struct NameOptions {
  stats::StrainGrid grid;                     // the aggregation grid
  double window_lo = 0.02, window_hi = 0.60;  // strains scored
  std::size_t fit_stride = 2;                 // every 2nd scored point in the fit (0.01 strain)
  Holdout holdout = Holdout::kRate;
  double margin = 6.0;                      // Delta over "none" that names a candidate
  double tie = 2.0;                         // candidates within this of the best are tied with it
  int max_evaluations = 200;                // per start
  double rmsle_lo = 0.10, rmsle_hi = 0.50;  // the validation table's window
  // Where the window is cut in two for what a fit leaves (RmsleRow::left_low, left_high).
  double rmsle_middle() const { return 0.5 * (rmsle_lo + rmsle_hi); }
};

struct FittedParameter {
  std::string name, unit;
  double value = 0.0, lo = 0.0, hi = 0.0;
  bool at_bound = false;
};

struct Evidence {
  Mechanism mechanism = Mechanism::kNone;
  bool applicable = true;
  std::string not_applicable;               // why, when not
  std::vector<FittedParameter> parameters;  // fitted on every cell
  double training_score = 0.0;  // chi2 / n on the training cells, averaged over the folds
  double heldout_chi2 = 0.0;
  std::size_t heldout_observations = 0;
  double heldout_score = 0.0;  // chi2 / n
  double penalty = 0.0;        // k ln(n) / n
  double delta = 0.0;          // against none (0 for none)
  double weight = 0.0;
};

// One grid point of a held-out cell's overlay (the report's overlays.png): the recordings' mean
// and range, the baseline's ensemble mean and standard deviation, and the shown candidate's
// held-out prediction [N]; nullopt where a side has no value.
struct OverlayPoint {
  double strain = 0.0;
  std::optional<double> recorded_n, recorded_min_n, recorded_max_n, before_n, before_sd_n, after_n;
};

// Before and after on one held-out cell (protocol x rate, and batch where the set has batches):
// RMSLE (calibrate/objective.h) of the baseline and of the surrogate's held-out prediction
// against the cell's mean recorded curve.
struct RmsleRow {
  std::string protocol;
  double rate_mm_s = 0.0;
  std::string batch;
  std::optional<double> before_log1p, before_relative, after_log1p, after_relative;
  // The relative RMSLE an exact model would still show here: the RMS over the window of the
  // comparison's standard error (the model's finite ensemble and the cell's replicates, the
  // scatter Name's z uses). A fit cannot be expected to go below it.
  std::optional<double> floor_relative;
  std::size_t points = 0;
  double diameter_mm = 0.0;  // the cell's recordings' mean diameter
  // What the shown candidate leaves in the cell: the mean of ln(F_rec / F_predicted) over the
  // lower and the upper half of the window (0.10-0.30 and 0.30-0.50 by default). For `none`
  // it is the baseline's mismatch.
  std::optional<double> left_low, left_high;
  // The curves behind the row over the scored window (NameOptions::window_lo-window_hi), and
  // the number of recordings they average.
  std::vector<OverlayPoint> curve;
  std::size_t replicates = 0;
};

struct NameResult {
  NameOptions options;
  bool possible = false;  // false: too few rates/protocols to hold any out
  std::string reason;     // why not possible
  Mechanism mechanism = Mechanism::kNone;
  std::vector<Mechanism> tied;     // others within `tie` of the named one
  double confidence = 0.0;         // weight of the named mechanism (with its ties)
  std::vector<Evidence> evidence;  // every candidate, registry order
  std::vector<RmsleRow> rmsle;     // the winner's (or, for none, the baseline's) held-out table
  std::size_t cells = 0, observations = 0;
  SetReference reference;
  std::vector<std::string> notes;
  const Evidence& of(Mechanism m) const;
};

NameResult name_mechanism(const std::vector<NameGroup>& groups, const NameOptions& options = {});

}  // namespace tetragel::diagnose
