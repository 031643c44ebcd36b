#pragma once
// `tetragel diagnose`, step 1 (Locate): where do the simulated ensembles and the recordings
// differ by more than their scatter, and with what pattern? Pure statistics on curves already
// on the aggregation grid; locate_inputs.h gathers them from the database. docs/diagnose.md
// states the rules and why.
//
// Per group (parameter set x protocol x phase x rate), at each grid point of the comparison
// window where both means are positive:
//   r = ln F_sim - ln F_rec,  se^2 = cv_sim^2 / n_sim + cv_rec^2 / n_rec,  z = r / se
// (the CV approximates the scatter of ln F; with n_sim = 1 the simulation's term is left out and
// the group says so). A strain window is significant when |z| > z_crit at each of at least
// `min_run` consecutive points with one sign; z_crit is Student's t (Welch degrees of freedom)
// at 1 - alpha / (2 m), with m the number of disjoint min_run-blocks summed over all groups
// (Bonferroni over the blocks: neighbouring grid points are nearly one test, since replicate
// scatter is mostly a per-bead factor).
// Across the rates of a family (parameter set x protocol x phase): the pooled mean log ratio
// and its regression on ln(rate), each tested at alpha / (2 x 2 x families), and the
// heterogeneity of the per-rate means (chi-square at alpha).
// Hold and unloading phases (relaxation and cyclic tests): per group and scalar metric (the
// recordings' relaxation and cycle metrics, computed for both sides by phase_metrics.h), z of
// the difference of the means on the metric's scale, Bonferroni over every phase metric
// compared; and per family (parameter set x protocol x phase x metric, two or more groups) the
// mean of the groups' differences, Welch-Satterthwaite df, tested at
// alpha / (2 x phase families): holds that each relax a little more than the model, none
// significant alone, are one finding together.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace tetragel::diagnose {

// One side's statistics of the force at one grid point: n curves, their mean [N], CV.
struct PointStats {
  std::size_t n = 0;
  double mean_n = 0.0;
  std::optional<double> cv;  // needs n >= 2
};

struct GroupInput {
  std::string param_set_id;
  std::string protocol;  // monotonic, cyclic, relaxation
  std::string phase = "loading";
  double rate_mm_s = 0.0;
  // Per grid point; nullopt where a side has no value (beyond its shortest curve).
  std::vector<std::optional<PointStats>> simulated, recorded;
  // The simulated bead's size [mm]: its mean initial height between the plates, the diameter
  // its strain refers to (and a solver truth's recordings get); recordings are matched to it.
  std::optional<double> sim_size_mm;
  // The model's storage age [days] (run.mechanisms.aging.age_days) when the models of the
  // diagnosis are of several ages; the recordings of that batch age meet it.
  std::optional<double> model_age_days;
};

struct LocateOptions {
  double grid_start = 0.0, grid_step = 0.005;  // the aggregation grid
  double window_lo = 0.02, window_hi = 0.60;   // strains compared
  std::size_t min_run = 10;                    // consecutive significant points (0.05 strain)
  double alpha = 0.05;                         // family-wise error rate
  // Strain dividing "small" from "large" strain for the strain pattern.
  double small_strain_limit = 0.25;
};

struct PointResidual {
  double strain = 0.0;
  double log_ratio = 0.0;  // ln F_sim - ln F_rec
  double se = 0.0;
  double z = 0.0;
  double df = 0.0;
};

struct Window {
  double lo = 0.0, hi = 0.0;  // strains of the first and last point
  std::size_t points = 0;
  double mean_log_ratio = 0.0;
  double max_abs_z = 0.0;
};

// Where along the strain axis a group's mismatch lies.
enum class StrainExtent { kNone, kThroughout, kSmallStrain, kLargeStrain, kVaries };
std::string to_string(StrainExtent extent);

struct GroupResult {
  std::string param_set_id, protocol, phase;
  double rate_mm_s = 0.0;
  std::optional<double> sim_size_mm;     // the simulated bead's (GroupInput)
  std::size_t n_sim = 0, n_rec = 0;      // curves (the largest n over the compared points)
  bool recordings_scatter_only = false;  // n_sim = 1: the z uses the recordings' scatter alone
  std::vector<PointResidual> points;     // the compared points
  std::optional<double> z_crit;          // nullopt when no point has a scatter
  std::vector<Window> windows;           // significant windows
  // Over all compared points: the mean log ratio and its standard error (the mean of the
  // pointwise se: the residuals along one curve are treated as fully correlated).
  std::optional<double> mean_log_ratio, mean_se;
  double max_abs_z = 0.0;
  StrainExtent extent = StrainExtent::kNone;
  // The small- against the large-strain mean log ratio (z of the difference), when both parts
  // have points.
  std::optional<double> strain_difference_z;
  std::vector<std::string> notes;
};

enum class Pattern {
  kNone,
  kUniformFactor,     // the same ratio at every strain and every rate
  kGrowsAsRateFalls,  // |mean log ratio| larger at lower rates (significant slope)
  kGrowsAsRateRises,
  kChangesSignWithRate,
  kSmallStrainOnly,
  kLargeStrainOnly,
  kVariesWithStrain,
  kSomeRatesOnly,  // located at some rates, no trend, not uniform
  // Hold and unloading phases (one metric of one group): which way the model is off.
  kRelaxationTooSmall,  // the model keeps more of its force over the hold
  kRelaxationTooLarge,
  kRelaxesTooFast,  // the model's relaxation times are shorter
  kRelaxesTooSlowly,
  kHysteresisTooSmall,  // the model dissipates less in the cycle
  kHysteresisTooLarge,
  kResidualStrainTooSmall,
  kResidualStrainTooLarge,
};
std::string to_string(Pattern pattern);

struct FamilyResult {
  std::string param_set_id, protocol, phase;
  std::vector<std::size_t> groups;  // indices into LocateResult::groups, by rate
  // Weighted over the rates with a mean_se (weights 1/se^2).
  std::optional<double> pooled_log_ratio, pooled_z;
  // Regression of the per-rate mean log ratio on ln(rate) (two or more rates).
  std::optional<double> slope, slope_se, slope_z;
  bool pooled_significant = false, slope_significant = false;
  // Chi-square heterogeneity of the per-rate means and its p-value (two or more rates).
  std::optional<double> heterogeneity_p;
  double z_crit_across = 0.0;
  Pattern pattern = Pattern::kNone;
};

// Hold and unloading phases: per group, one scalar metric per realisation and per replicate
// (relaxation: F(t_c)/F(t0), t50, t80, stretched-exponential tau; cycle: hysteresis, loss ratio,
// residual strain), summarised on the comparison scale: ln of the value for times and areas
// (`log_scale`), the value itself otherwise.
struct MetricSummary {
  std::size_t n = 0;
  double mean = 0.0;        // on the comparison scale
  std::optional<double> s;  // needs n >= 2
};
// Non-finite values, and for log_scale non-positive ones, are left out (n counts the rest).
MetricSummary summarise(const std::vector<double>& values, bool log_scale);

struct PhaseMetric {
  std::string name;   // e.g. "final_ratio", "t50_s", "hysteresis_mj"
  std::string label;  // in words, e.g. "F(t_c)/F(t0)"
  std::string unit;   // "s", "mJ", "-"
  bool log_scale = false;
  // Times are compared only when both sides relax (locate.cpp: the final ratio's drop is at least
  // PhaseOptions::min_drop): the t50 of a force that hardly decays is the time of its noise.
  bool needs_relaxation = false;
  Pattern sim_higher = Pattern::kNone, sim_lower = Pattern::kNone;  // direction of a mismatch
  MetricSummary simulated, recorded;
};

// A hold's curves for the report's overlays (report.h, overlays_json): per test of each side
// F(t)/F(t0), t0 the hold's start and F(t0) its analysis's smoothed peak, averaged over bins of
// the time since t0 spaced evenly in ln t; x the bins' geometric centres [s]. nullopt where a
// test has no sample in a bin.
struct PhaseCurves {
  std::vector<double> x;
  std::vector<std::vector<std::optional<double>>> simulated, recorded;
  // Cycles (the unloading phase): x the strain bins' centres, simulated and recorded the
  // unloading branch's F / F_peak per test and these the loading branch's (CyclicMetrics).
  std::vector<std::vector<std::optional<double>>> simulated_loading, recorded_loading;
};

struct PhaseGroupInput {
  std::string param_set_id, protocol;
  std::string phase;  // "hold" or "unloading"
  double rate_mm_s = 0.0;
  std::optional<double> target_strain;
  // Hold: the common hold duration compared, [0, t_c] in s; unloading: the strain range.
  double window_lo = 0.0, window_hi = 0.0;
  std::string window_unit = "s";
  std::vector<PhaseMetric> metrics;
  std::vector<std::string> notes;
  PhaseCurves curves;  // holds and cycles; empty otherwise
  // The model bead's size [mm] (the loading group's sim_size_mm), for the overlays' titles.
  std::optional<double> sim_size_mm;
};

struct PhaseOptions {
  // Relative force drop over the compared hold below which a side "does not relax" and its
  // relaxation times are not compared.
  double min_drop = 0.05;
};

struct PhaseMetricResult {
  PhaseMetric metric;
  bool compared = false;
  std::string not_compared;  // why, when not
  double difference = 0.0;   // sim - rec on the comparison scale
  double se = 0.0, df = 0.0, z = 0.0, z_crit = 0.0;
  bool recordings_scatter_only = false;  // no simulated scatter: z uses the recordings' alone
  bool significant = false;
  Pattern direction = Pattern::kNone;  // when significant
  // sim / rec: exp(difference) on the log scale, the ratio of the means otherwise.
  std::optional<double> ratio;
};

struct PhaseGroupResult {
  std::string param_set_id, protocol, phase;
  double rate_mm_s = 0.0;
  std::optional<double> target_strain;
  double window_lo = 0.0, window_hi = 0.0;
  std::string window_unit;
  std::vector<PhaseMetricResult> metrics;
  // The loading branch of the same parameter set, protocol and rate has no significant window
  // and its family no significant pooled mean or slope: the mismatch is in this phase only.
  bool loading_matches = true;
  std::vector<std::string> notes;
  PhaseCurves curves;                 // the input's, for the overlays
  std::optional<double> sim_size_mm;  // the input's
};

// A phase metric across the k groups of a family (parameter set x protocol x phase x metric):
// D = sum_g d_g / k, se(D)^2 = sum_g se_g^2 / k^2, and the Welch-Satterthwaite df of that
// combination of the groups' variance estimates (equal weights: locate.cpp says why).
struct PhaseFamilyResult {
  std::string param_set_id, protocol, phase, metric;
  std::vector<std::size_t> groups;  // indices into LocateResult::phase_groups (metric compared)
  double difference = 0.0, se = 0.0, df = 0.0, z = 0.0, z_crit = 0.0;
  bool significant = false;
  Pattern direction = Pattern::kNone;  // the sign's pattern, whether significant or not
  std::optional<double> ratio;         // exp(D) on the log scale; mean sim / mean rec otherwise
  // The sides' group means averaged over the groups, on the comparison scale.
  double simulated_mean = 0.0, recorded_mean = 0.0;
};

struct Located {
  std::optional<double> rate_mm_s;  // nullopt: a finding across rates (pooled or trend)
  std::string param_set_id, protocol, phase;
  double window_lo = 0.0, window_hi = 0.0;
  Pattern pattern = Pattern::kNone;
  double mean_ratio = 1.0;  // F_sim / F_rec, exp(mean log ratio over the window)
  double max_abs_z = 0.0;
  // Hold and unloading entries: the metric, the window's unit ("s" for holds, "strain"
  // otherwise), mean_ratio = the metric's sim / rec (PhaseMetricResult::ratio), and whether the
  // loading branch matches (the pattern holds "only in holds" / "only in unloading").
  std::string metric;
  std::string window_unit = "strain";
  bool only_in_phase = false;
};

struct LocateResult {
  LocateOptions options;
  std::vector<GroupResult> groups;
  std::vector<FamilyResult> families;
  std::vector<Located> located;
  std::size_t blocks = 0;  // m of the Bonferroni rule
  // Hold and unloading phases, Bonferroni over every phase metric compared (phase_tests).
  PhaseOptions phase_options;
  std::vector<PhaseGroupResult> phase_groups;
  std::size_t phase_tests = 0;
  std::vector<PhaseFamilyResult> phase_families;
  bool significant() const { return !located.empty(); }
};

LocateResult locate(const std::vector<GroupInput>& inputs, const LocateOptions& options = {});
// Loading branches as above, then the hold and unloading metrics of `phases`: per metric with
// data on both sides, z = (mean_sim - mean_rec) / sqrt(s_sim^2/n_sim + s_rec^2/n_rec) on the
// comparison scale (the simulation's term left out when it has no scatter), significant when |z|
// exceeds Student's t (Welch df) at 1 - alpha / (2 m), m the number of phase metrics compared.
LocateResult locate(const std::vector<GroupInput>& inputs,
                    const std::vector<PhaseGroupInput>& phases, const LocateOptions& options = {},
                    const PhaseOptions& phase_options = {});

// A mismatch that Name's registry does not score: the unloading's residual strain (the bead's
// plastic set after a cycle), significant in one or more cycles. Name scores a cycle by its
// hysteresis only, and no candidate's surrogate predicts the set, so the winner cannot take it
// up; the sentence says where, by how much and which way. nullopt when no cycle's residual
// strain differs significantly.
std::optional<std::string> unscored_residual_strain(const LocateResult& result);

}  // namespace tetragel::diagnose
