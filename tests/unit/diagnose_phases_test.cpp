// Locate on the hold and unloading phases (orchestrator/diagnose/locate.h, phase_metrics.h):
// constructed per-test metrics whose difference is known — a model that does not relax, one that
// relaxes too fast, one that matches (must not be located) — and the adapter that turns a
// simulated /series into what the recordings' relaxation and cycle analyses read, checked against
// closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/phase_metrics.h"
#include "orchestrator/diagnose/report.h"

namespace tetragel::diagnose {
namespace {

using recordings::CyclicMetrics;
using recordings::RelaxationMetrics;

// n tests relaxing to `ratio` (sd `ratio_sd`) with t50 `t50` (lognormal sd `t50_sd`), drawn
// with a fixed seed; t80 = 2.5 t50, stretched tau = 1.2 t50.
std::vector<RelaxationMetrics> holds(std::size_t n, double ratio, double ratio_sd, double t50,
                                     double t50_sd, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z;
  std::vector<RelaxationMetrics> out;
  for (std::size_t i = 0; i < n; ++i) {
    RelaxationMetrics m;
    m.hold_duration_s = 10.0;
    m.peak_force_n = 0.01;
    m.final_ratio = ratio + ratio_sd * z(rng);
    const double t = t50 * std::exp(t50_sd * z(rng));
    m.t50_s = t;
    m.t80_s = 2.5 * t;
    m.stretched = recordings::StretchedExponential{ratio, 1.2 * t, 0.6, 0.0};
    out.push_back(m);
  }
  return out;
}

PhaseGroupInput hold_group(const std::vector<RelaxationMetrics>& sim,
                           const std::vector<RelaxationMetrics>& rec) {
  PhaseGroupInput g;
  g.param_set_id = "p";
  g.protocol = "relaxation";
  g.phase = "hold";
  g.rate_mm_s = 3.0;
  g.target_strain = 0.3;
  g.window_hi = 10.0;
  g.metrics = hold_metrics(sim, rec);
  return g;
}

const PhaseMetricResult& metric(const LocateResult& r, const std::string& name) {
  for (const PhaseMetricResult& m : r.phase_groups.at(0).metrics) {
    if (m.metric.name == name) return m;
  }
  throw std::runtime_error("no metric " + name);
}

TEST(DiagnosePhases, SummariesFollowTheDefinition) {
  const MetricSummary lin = summarise({1.0, 2.0, 4.0, std::nan("")}, false);
  EXPECT_EQ(lin.n, 3u);
  EXPECT_NEAR(lin.mean, 7.0 / 3.0, 1e-12);
  ASSERT_TRUE(lin.s);
  EXPECT_NEAR(*lin.s,
              std::sqrt(((1 - 7.0 / 3) * (1 - 7.0 / 3) + (2 - 7.0 / 3) * (2 - 7.0 / 3) +
                         (4 - 7.0 / 3) * (4 - 7.0 / 3)) /
                        2.0),
              1e-12);
  // The log scale leaves out non-positive values and averages ln x.
  const MetricSummary ln = summarise({1.0, std::exp(2.0), 0.0, -1.0}, true);
  EXPECT_EQ(ln.n, 2u);
  EXPECT_NEAR(ln.mean, 1.0, 1e-12);
  EXPECT_NEAR(*ln.s, std::sqrt(2.0), 1e-12);
  EXPECT_FALSE(summarise({3.0}, false).s);
}

TEST(DiagnosePhases, AModelThatDoesNotRelaxIsLocatedInTheHold) {
  // Recordings relax to 62 % in 10 s (t50 1.4 s); the model keeps 98 %.
  const auto rec = holds(6, 0.62, 0.03, 1.4, 0.15, 1);
  const auto sim = holds(5, 0.98, 0.005, 0.2, 0.5, 2);
  const LocateResult r = locate({}, {hold_group(sim, rec)});
  ASSERT_EQ(r.phase_groups.size(), 1u);
  const PhaseMetricResult& ratio = metric(r, "final_ratio");
  ASSERT_TRUE(ratio.compared);
  // z by the definition, from the summaries.
  const MetricSummary& s = ratio.metric.simulated;
  const MetricSummary& c = ratio.metric.recorded;
  const double se = std::sqrt(*s.s * *s.s / 5.0 + *c.s * *c.s / 6.0);
  EXPECT_NEAR(ratio.z, (s.mean - c.mean) / se, 1e-12);
  EXPECT_GT(ratio.z, 10.0);  // the model above the recordings
  EXPECT_TRUE(ratio.significant);
  EXPECT_EQ(ratio.direction, Pattern::kRelaxationTooSmall);
  // The model hardly relaxes: its t50 is that of noise and is not compared; only the ratio is.
  EXPECT_FALSE(metric(r, "t50_s").compared);
  EXPECT_FALSE(metric(r, "stretched_tau_s").compared);
  EXPECT_EQ(r.phase_tests, 1u);
  // One test: z_crit is Student's t at 1 - 0.05/2 with the Welch df.
  EXPECT_GT(ratio.z_crit, 2.0);
  ASSERT_EQ(r.located.size(), 1u);
  const Located& l = r.located[0];
  EXPECT_EQ(l.phase, "hold");
  EXPECT_EQ(l.metric, "final_ratio");
  EXPECT_EQ(l.window_unit, "s");
  EXPECT_DOUBLE_EQ(l.window_hi, 10.0);
  EXPECT_EQ(to_string(l.pattern), "relaxation too small");
  EXPECT_TRUE(l.only_in_phase);  // no loading branch differs
  EXPECT_GT(l.mean_ratio, 1.5);

  const std::vector<std::string> words = findings_in_words(r);
  const ReportContext rcx{"sim", "rec", {}};
  const std::string text = report_text(r, rcx);
  EXPECT_NE(text.find("F(t_c)/F(t0)"), std::string::npos) << text;
  EXPECT_NE(text.find("1 hold and unloading metrics"), std::string::npos) << text;
  ASSERT_EQ(words.size(), 1u) << words[0] << " | " << words[1];  // nothing else located
  EXPECT_NE(words[0].find("relaxation hold at 3 mm/s (ε = 0.3)"), std::string::npos) << words[0];
  EXPECT_NE(words[0].find("the model does not relax"), std::string::npos) << words[0];
  EXPECT_NE(words[0].find("the recordings relax to 6"), std::string::npos) << words[0];
  EXPECT_NE(words[0].find("only in holds"), std::string::npos) << words[0];
  const nlohmann::json j = report_json(r, {"sim", "rec", {}});
  ASSERT_EQ(j["located"].size(), 1u);
  EXPECT_EQ(j["located"][0]["phase"], "hold");
  EXPECT_EQ(j["located"][0]["pattern"], "relaxation too small");
  EXPECT_EQ(j["phase_groups"][0]["metrics"][0]["metric"], "final_ratio");
  EXPECT_EQ(j["mechanism"], nullptr);  // located, not named (no diagnosis given)
}

TEST(DiagnosePhases, AModelThatRelaxesTooFastHasShorterTimes) {
  const auto rec = holds(6, 0.62, 0.03, 1.4, 0.15, 3);
  const auto sim = holds(5, 0.62, 0.03, 0.3, 0.15, 4);
  const LocateResult r = locate({}, {hold_group(sim, rec)});
  EXPECT_EQ(r.phase_tests, 4u);  // ratio, t50, t80, tau
  EXPECT_FALSE(metric(r, "final_ratio").significant);
  for (const char* name : {"t50_s", "t80_s", "stretched_tau_s"}) {
    const PhaseMetricResult& m = metric(r, name);
    ASSERT_TRUE(m.compared) << name;
    EXPECT_LT(m.z, -m.z_crit) << name;  // shorter in the model: negative on the log scale
    EXPECT_EQ(m.direction, Pattern::kRelaxesTooFast) << name;
    ASSERT_TRUE(m.ratio);
    EXPECT_NEAR(*m.ratio, 0.3 / 1.4, 0.08) << name;
  }
  EXPECT_EQ(r.located.size(), 3u);
  for (const Located& l : r.located) EXPECT_EQ(to_string(l.pattern), "relaxes too fast");
}

TEST(DiagnosePhases, AMatchingHoldIsNotLocated) {
  // Several seeds: the same distribution on both sides is never significant at the
  // Bonferroni-corrected level (4 tests each).
  for (unsigned seed = 10; seed < 20; ++seed) {
    const auto rec = holds(6, 0.62, 0.03, 1.4, 0.2, seed);
    const auto sim = holds(5, 0.62, 0.03, 1.4, 0.2, seed + 100);
    const LocateResult r = locate({}, {hold_group(sim, rec)});
    EXPECT_EQ(r.phase_tests, 4u);
    EXPECT_TRUE(r.located.empty()) << "seed " << seed;
    EXPECT_NE(findings_in_words(r)[0].find("every hold and unloading metric"), std::string::npos);
  }
}

// Four hold groups (two rates x two bead sizes' parameter set, here one), the recordings
// relaxing a little more than the model in each, never significant alone: the family's pooled
// difference is the mean of the groups', with the Welch-Satterthwaite df, and locates the hold
// across rates.
TEST(DiagnosePhases, HoldsThatEachRelaxALittleMoreArePooledAcrossRates) {
  std::vector<PhaseGroupInput> groups;
  for (unsigned k = 0; k < 4; ++k) {
    PhaseGroupInput g =
        hold_group(holds(4, 0.96, 0.02, 1.4, 0.3, 40 + k), holds(4, 0.80, 0.20, 1.4, 0.3, 50 + k));
    g.rate_mm_s = k % 2 == 0 ? 0.1 : 0.3;
    groups.push_back(g);
  }
  const LocateResult r = locate({}, groups);
  double sum = 0.0, variance = 0.0, denominator = 0.0;
  for (const PhaseGroupResult& g : r.phase_groups) {
    for (const PhaseMetricResult& m : g.metrics) {
      if (m.metric.name != "final_ratio") continue;
      ASSERT_TRUE(m.compared);
      EXPECT_FALSE(m.significant) << "z " << m.z << " z_crit " << m.z_crit;
      sum += m.difference / 4.0;
      variance += m.se * m.se / 16.0;
      denominator += (m.se * m.se / 16.0) * (m.se * m.se / 16.0) / m.df;
    }
  }
  const PhaseFamilyResult* family = nullptr;
  for (const PhaseFamilyResult& f : r.phase_families) {
    if (f.metric == "final_ratio") family = &f;
  }
  ASSERT_NE(family, nullptr);
  EXPECT_EQ(family->groups.size(), 4u);
  EXPECT_NEAR(family->difference, sum, 1e-12);
  EXPECT_NEAR(family->se, std::sqrt(variance), 1e-12);
  EXPECT_NEAR(family->df, variance * variance / denominator, 1e-9);
  EXPECT_TRUE(family->significant) << "z " << family->z << " z_crit " << family->z_crit;
  EXPECT_EQ(family->direction, Pattern::kRelaxationTooSmall);
  bool across = false;
  for (const Located& l : r.located) {
    if (!l.rate_mm_s && l.phase == "hold" && l.metric == "final_ratio") {
      across = true;
      EXPECT_EQ(l.pattern, Pattern::kRelaxationTooSmall);
      EXPECT_TRUE(l.only_in_phase);
      EXPECT_NEAR(l.max_abs_z, std::abs(family->z), 1e-12);
    }
  }
  EXPECT_TRUE(across);
  const std::vector<std::string> words = findings_in_words(r);
  ASSERT_EQ(words.size(), 1u) << words[0] << " | " << words[1];  // nothing else located
  EXPECT_NE(words[0].find("across 0.1–0.3 mm/s (4 groups, none significant on its own)"),
            std::string::npos)
      << words[0];
  const nlohmann::json j = report_json(r, {}, nullptr);
  ASSERT_FALSE(j.at("phase_families").empty());
  EXPECT_EQ(j.at("mechanism"), nullptr);  // located: Name decides (not run here)

  // Name keeping "none" on holds-only relaxation: the verdict says that the missing physics is
  // time-dependent, of a kind not named; not when a loading branch differs too.
  Diagnosis none;
  none.name.possible = true;
  none.name.mechanism = Mechanism::kNone;
  none.name.confidence = 0.6;
  EXPECT_NE(verdict_in_words(r, none).find("the missing physics is time-dependent"),
            std::string::npos)
      << verdict_in_words(r, none);
  LocateResult also_loading = r;
  also_loading.located.front().only_in_phase = false;
  EXPECT_EQ(verdict_in_words(also_loading, none).find("time-dependent"), std::string::npos);
}

// The same distribution on both sides in four groups of 4 + 4 holds: the pooled families (one
// test per metric, Bonferroni over the families at alpha = 0.05) locate something across rates
// on at most alpha of the seeds — 400 seeds, at most 30 (7.5 %: 0.05 plus 2.3 binomial sd).
TEST(DiagnosePhases, MatchingHoldsArePooledAtTheFamilyWiseRate) {
  int false_alarms = 0;
  for (unsigned seed = 0; seed < 400; ++seed) {
    std::vector<PhaseGroupInput> groups;
    for (unsigned k = 0; k < 4; ++k) {
      groups.push_back(hold_group(holds(4, 0.80, 0.10, 1.4, 0.2, 1000 + seed * 10 + k),
                                  holds(4, 0.80, 0.10, 1.4, 0.2, 1000 + seed * 10 + k + 5)));
      groups.back().rate_mm_s = k % 2 == 0 ? 0.1 : 0.3;
    }
    const LocateResult r = locate({}, groups);
    ASSERT_EQ(r.phase_families.size(), 4u);  // F(t_c)/F(t0), t50, t80, stretched tau
    if (std::any_of(r.located.begin(), r.located.end(),
                    [](const Located& l) { return !l.rate_mm_s; }))
      ++false_alarms;
  }
  EXPECT_LE(false_alarms, 30);
  RecordProperty("false_alarms_of_400", false_alarms);
}

TEST(DiagnosePhases, OneRealisationUsesTheRecordingsScatterOnly) {
  const auto rec = holds(6, 0.62, 0.03, 1.4, 0.15, 5);
  const auto sim = holds(1, 0.98, 0.0, 1.0, 0.0, 6);
  const LocateResult r = locate({}, {hold_group(sim, rec)});
  const PhaseMetricResult& ratio = metric(r, "final_ratio");
  ASSERT_TRUE(ratio.compared);
  EXPECT_TRUE(ratio.recordings_scatter_only);
  EXPECT_NEAR(ratio.se, *ratio.metric.recorded.s / std::sqrt(6.0), 1e-12);
  EXPECT_NEAR(ratio.df, 5.0, 1e-9);  // n_rec - 1
  EXPECT_TRUE(ratio.significant);
}

TEST(DiagnosePhases, AHoldMismatchBesideALoadingMismatchIsNotOnlyInHolds) {
  GroupInput loading{std::string("p"),
                     std::string("relaxation"),
                     std::string("loading"),
                     3.0,
                     {},
                     {},
                     std::nullopt,
                     std::nullopt};
  for (std::size_t i = 0; i <= 60; ++i) {
    const double f = 0.02 * std::exp(6.5 * 0.005 * static_cast<double>(i));
    loading.recorded.push_back(PointStats{10, f, 0.05});
    loading.simulated.push_back(PointStats{10, 1.3 * f, 0.05});  // 30 % stiffer throughout
  }
  const auto rec = holds(6, 0.62, 0.03, 1.4, 0.15, 7);
  const auto sim = holds(5, 0.98, 0.005, 0.2, 0.5, 8);
  const LocateResult r = locate({loading}, {hold_group(sim, rec)});
  ASSERT_FALSE(r.phase_groups.empty());
  EXPECT_FALSE(r.phase_groups[0].loading_matches);
  bool hold_found = false;
  for (const Located& l : r.located) {
    if (l.phase != "hold") continue;
    hold_found = true;
    EXPECT_FALSE(l.only_in_phase);
  }
  EXPECT_TRUE(hold_found);
}

// A cyclic group at `rate`: 5 loops a side, hysteresis (= loss ratio, loading work 1 mJ) around
// h_sim and h_rec by 5 % steps, residual strains around r_sim and r_rec by steps of dr_sim and
// dr_rec (in opposite order on the two sides).
PhaseGroupInput cyclic_group(double rate, double h_sim, double h_rec, double r_sim, double dr_sim,
                             double r_rec, double dr_rec) {
  std::vector<CyclicMetrics> sim, rec;
  for (int i = 0; i < 5; ++i) {
    CyclicMetrics m;
    m.loading_work_mj = 1.0;
    m.hysteresis_mj = h_sim * (1.0 + 0.05 * (i - 2));
    m.loss_ratio = m.hysteresis_mj;
    m.residual_strain = r_sim + dr_sim * (i - 2);
    sim.push_back(m);
    m.hysteresis_mj = h_rec * (1.0 + 0.05 * (i - 2));
    m.loss_ratio = m.hysteresis_mj;
    m.residual_strain = r_rec + dr_rec * (2 - i);
    rec.push_back(m);
  }
  PhaseGroupInput g;
  g.param_set_id = "p";
  g.protocol = "cyclic";
  g.phase = "unloading";
  g.rate_mm_s = rate;
  g.window_hi = 0.3;
  g.window_unit = "strain";
  g.metrics = unloading_metrics(sim, rec);
  return g;
}

TEST(DiagnosePhases, UnloadingMetricsLocateTooLittleHysteresis) {
  const LocateResult r = locate({}, {cyclic_group(1.0, 0.10, 0.40, 0.09, 0.002, 0.09, 0.003)});
  EXPECT_EQ(r.phase_tests, 3u);
  EXPECT_EQ(metric(r, "hysteresis_mj").direction, Pattern::kHysteresisTooSmall);
  EXPECT_NEAR(*metric(r, "hysteresis_mj").ratio, 0.25, 1e-3);
  EXPECT_EQ(metric(r, "loss_ratio").direction, Pattern::kHysteresisTooSmall);
  EXPECT_FALSE(metric(r, "residual_strain").significant);
  EXPECT_EQ(r.located.size(), 2u);
  // The same residual strain on both sides: nothing left unscored.
  EXPECT_FALSE(unscored_residual_strain(r).has_value());
}

TEST(DiagnosePhases, AResidualStrainMismatchIsSaidToBeOutsideTheRegistry) {
  // The model keeps 0.27 of its compression after a cycle, the beads 0.09 (the plastic small
  // bead against recordings of an elastic unloading): located, and named as what Name's
  // candidates do not predict.
  std::vector<PhaseGroupInput> groups;
  for (const double rate : {0.3, 3.0})
    groups.push_back(cyclic_group(rate, 0.4, 0.4, 0.27, 0.004, 0.09, 0.005));
  const LocateResult r = locate({}, groups);
  EXPECT_EQ(metric(r, "residual_strain").direction, Pattern::kResidualStrainTooLarge);
  const std::optional<std::string> note = unscored_residual_strain(r);
  ASSERT_TRUE(note.has_value());
  EXPECT_NE(note->find("differs at 2 of 2 compared cycles (0.3–3 mm/s)"), std::string::npos)
      << *note;
  EXPECT_NE(note->find("the model 0.27 against the recordings' 0.09"), std::string::npos) << *note;
  EXPECT_NE(note->find("more plastic"), std::string::npos) << *note;
}

// A simulated run with a closed-form hold: loading at constant speed to travel s1, then
// F = F0 (c + (1 - c) exp(-t / tau)) while the wall stands still, sampled every dt of simulated
// time; real time = alpha x simulated time.
stats::BeadSeries relaxing_series(double alpha, double tau_real, double hold_real, double c) {
  stats::BeadSeries s;
  const double height = 1.2e-3, top0 = 1.3e-3, rate = 0.1;  // m, m, m/s (simulated)
  const double dt = tau_real / alpha / 2000.0;
  const double f0 = 0.01, s1 = 0.3 * height;
  double t = 0.0;
  // Approach (no force), loading (F grows), hold.
  for (; t < 1e-3; t += dt) {
    s.time_s.push_back(t);
    s.top_wall_z_m.push_back(top0 - rate * t);
    s.force_n.push_back(0.0);
    s.phase.push_back(0);
  }
  const double tc = t;
  const double z_contact = top0 - rate * tc;
  for (; rate * (t - tc) < s1; t += dt) {
    const double travel = rate * (t - tc);
    s.time_s.push_back(t);
    s.top_wall_z_m.push_back(z_contact - travel);
    s.force_n.push_back(f0 * std::pow(travel / s1, 1.5));
    s.phase.push_back(1);
  }
  const double th = t;
  for (; t <= th + hold_real / alpha + 1e-15; t += dt) {
    const double real = alpha * (t - th);
    s.time_s.push_back(t);
    s.top_wall_z_m.push_back(z_contact - s1);
    s.force_n.push_back(f0 * (c + (1.0 - c) * std::exp(-real / tau_real)));
    s.phase.push_back(3);
  }
  s.bottom_wall_z_m.assign(s.time_s.size(), z_contact - height);
  s.strain.assign(s.time_s.size(), 0.0);
  return s;
}

TEST(DiagnosePhases, TheSimulatedHoldIsAnalysedByTheRecordingsFunctions) {
  const double tau = 2.0, hold = 10.0, c = 0.6;
  for (const double alpha : {1.0, 50.0}) {
    const auto test = simulated_test(relaxing_series(alpha, tau, hold, c), alpha);
    ASSERT_TRUE(test);
    EXPECT_NEAR(test->diameter_mm, 1.2, 1e-9);
    const auto m = simulated_relaxation(*test, std::nullopt);
    ASSERT_TRUE(m);
    EXPECT_NEAR(m->hold_duration_s, hold, 1e-3 * tau);
    const double end = c + (1.0 - c) * std::exp(-hold / tau);
    EXPECT_NEAR(m->final_ratio, end, 2e-3) << alpha;
    // t50: F falls by half the total drop, e^{-t/tau} = 1 - (1 - e^{-T/tau}) / 2.
    const double t50 = -tau * std::log(1.0 - 0.5 * (1.0 - std::exp(-hold / tau)));
    ASSERT_TRUE(m->t50_s);
    EXPECT_NEAR(*m->t50_s, t50, 0.01 * t50) << alpha;
    ASSERT_TRUE(m->stretched);
    EXPECT_NEAR(m->stretched->tau_s, tau, 0.05 * tau) << alpha;
    // Over the first 2 s only: the ratio at 2 s.
    const auto cut = simulated_relaxation(*test, 2.0);
    ASSERT_TRUE(cut);
    EXPECT_NEAR(cut->hold_duration_s, 2.0, 1e-3 * tau);
    EXPECT_NEAR(cut->final_ratio, c + (1.0 - c) * std::exp(-1.0), 2e-3) << alpha;
  }
}

// An accelerated run's force drops at the stop within one sample (its contact damping, which goes
// with the wall's speed): the hold's metrics start at the first sample at rest, so the step is
// not read as relaxation (the recordings' synthesis starts the hold there too).
TEST(DiagnosePhases, TheStepAtTheStopIsNotPartOfTheHold) {
  const double tau = 2.0, hold = 10.0, c = 0.6, alpha = 50.0;
  stats::BeadSeries s = relaxing_series(alpha, tau, hold, c);
  std::size_t rest = 0;
  while (s.phase[rest] != 3) ++rest;
  // The turn: the last loading sample already at the hold's position, 20 % above the hold.
  const double dt = s.time_s[rest + 1] - s.time_s[rest];
  s.time_s.insert(s.time_s.begin() + static_cast<long>(rest), s.time_s[rest] - 0.5 * dt);
  s.top_wall_z_m.insert(s.top_wall_z_m.begin() + static_cast<long>(rest), s.top_wall_z_m[rest]);
  s.bottom_wall_z_m.insert(s.bottom_wall_z_m.begin() + static_cast<long>(rest),
                           s.bottom_wall_z_m[rest]);
  s.force_n.insert(s.force_n.begin() + static_cast<long>(rest), 1.2 * s.force_n[rest]);
  s.phase.insert(s.phase.begin() + static_cast<long>(rest), 1);
  s.strain.insert(s.strain.begin() + static_cast<long>(rest), s.strain[rest]);
  const auto test = simulated_test(s, alpha);
  ASSERT_TRUE(test);
  EXPECT_EQ(test->rest_index, rest + 1);
  const auto m = simulated_relaxation(*test, std::nullopt);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->hold_start_index, rest + 1);
  EXPECT_NEAR(m->final_ratio, c + (1.0 - c) * std::exp(-hold / tau), 2e-3);
  // Without the phases (a hand-made test) the turn sample opens the hold, and its step enters
  // F(t0), the mean over the hold's first 0.01 %: the turn and the rest samples of that window.
  SimulatedTest unmarked = *test;
  unmarked.rest_index = 0;
  const auto with_step = simulated_relaxation(unmarked, std::nullopt);
  ASSERT_TRUE(with_step);
  double sum = 0.0;
  std::size_t count = 0;
  const double turn = test->time_s[rest];
  const double window = recordings::RelaxationOptions{}.t0_fraction * with_step->hold_duration_s;
  for (std::size_t i = rest; test->time_s[i] - turn <= window; ++i) {
    sum += test->force_n[i];
    ++count;
  }
  ASSERT_GE(count, 2u);
  EXPECT_NEAR(with_step->peak_force_n, sum / static_cast<double>(count), 1e-12);
  EXPECT_LT(with_step->final_ratio, m->final_ratio - 0.005);
}

// A simulated loading at 50 mm/s onto a d = 1.2 mm bead: `foot_mm` of travel at a constant
// 0.05 mN after the solver's first contact force, then Hertz F = (Y*/3) sqrt(d) H^1.5 from the
// end of the foot; `approach` samples at zero force before contact.
stats::BeadSeries hertz_loading(double foot_mm, std::size_t approach) {
  stats::BeadSeries s;
  const double d = 1.2e-3, y = 3e5, speed = 0.05, dt = 1e-5, top0 = 1.3e-3;
  const double bottom = top0 - approach * speed * dt - d;
  for (std::size_t i = 0; i * speed * dt <= 0.5 * d + approach * speed * dt; ++i) {
    const double travel = static_cast<double>(i) * speed * dt;
    const double pressed = travel - static_cast<double>(approach) * speed * dt;  // since contact
    const double h = pressed - foot_mm * 1e-3;
    s.time_s.push_back(static_cast<double>(i) * dt);
    s.top_wall_z_m.push_back(top0 - travel);
    s.bottom_wall_z_m.push_back(bottom);
    s.force_n.push_back(pressed < 0.0 ? 0.0
                        : h <= 0.0    ? 5e-5
                                      : 5e-5 + y / 3.0 * std::sqrt(d) * std::pow(h, 1.5));
    s.phase.push_back(pressed < 0.0 ? 0 : 1);
    s.strain.push_back(std::max(0.0, pressed) / d);
  }
  return s;
}

TEST(DiagnosePhases, TheSimulatedLoadingCurveIsMeasuredFromTheRecordingsContactPoint) {
  recordings::AnalysisOptions options;
  const double d = 1.2, y = 3e5;
  for (const std::size_t approach : {std::size_t{60}, std::size_t{3}}) {
    for (const double foot : {0.0, 0.005}) {
      const auto test = simulated_test(hertz_loading(foot, approach), 1.0);
      ASSERT_TRUE(test);
      std::string why;
      const auto curve = simulated_loading_curve(*test, 50.0, options, why);
      ASSERT_TRUE(curve) << why;
      // The analysis finds the Hertz onset at the foot's end and the diameter there: the curve
      // on the grid is Hertz from that origin (within 1 %: the smoothing of the travel), F(e) =
      // (Y*/3) sqrt(d') (e d')^1.5, d' = d - foot.
      const double dd = d - foot;
      std::size_t checked = 0;
      for (const double strain : {0.1, 0.2, 0.3, 0.4}) {
        const auto i = static_cast<std::size_t>(std::lround(strain / options.grid.step));
        ASSERT_LT(i, curve->size());
        ASSERT_TRUE((*curve)[i]) << strain;
        // (The foot's constant force is the fitted force offset, which the analysis removes.)
        const double expected = y / 3.0 * std::sqrt(dd * 1e-3) * std::pow(strain * dd * 1e-3, 1.5);
        EXPECT_NEAR((*curve)[i].value() / expected, 1.0, 0.01)
            << "foot " << foot << " approach " << approach << " strain " << strain;
        ++checked;
      }
      EXPECT_EQ(checked, 4u);
    }
  }
}

TEST(DiagnosePhases, TheSimulatedCycleIsAnalysedByTheRecordingsFunctions) {
  // Loading F = k s^1.5 to s_max, unloading F = F_p ((s - s_r)/(s_max - s_r))^2, the solver
  // stopping at zero force; travel in mm, force in N.
  stats::BeadSeries s;
  const double d = 1.2, s_max = 0.36, s_r = 0.12, f_p = 0.01, k = f_p / std::pow(s_max, 1.5);
  const double step = 1e-4;  // mm
  double t = 0.0;
  const double top0 = 2.0e-3;
  auto push = [&](double travel, double f, int phase) {
    s.time_s.push_back(t);
    t += 1e-4;
    s.top_wall_z_m.push_back(top0 - travel * 1e-3);
    s.bottom_wall_z_m.push_back(top0 - d * 1e-3);
    s.force_n.push_back(f);
    s.strain.push_back(travel / d);
    s.phase.push_back(phase);
  };
  for (double x = 0.0; x < s_max - 1e-12; x += step) push(x, k * std::pow(x, 1.5), 1);
  push(s_max, f_p, 1);
  for (double x = s_max - step; x > s_r; x -= step)
    push(x, f_p * std::pow((x - s_r) / (s_max - s_r), 2.0), 2);
  push(s_r, 0.0, 2);
  const auto test = simulated_test(s, 1.0);
  ASSERT_TRUE(test);
  const auto m = simulated_cycle(*test);
  ASSERT_TRUE(m);
  const double loading = k * std::pow(s_max, 2.5) / 2.5, unloading = f_p * (s_max - s_r) / 3.0;
  EXPECT_NEAR(m->loading_work_mj, loading, 0.01 * loading);
  EXPECT_NEAR(m->unloading_work_mj, unloading, 0.01 * unloading);
  EXPECT_NEAR(m->hysteresis_mj, loading - unloading, 0.02 * (loading - unloading));
  ASSERT_TRUE(m->residual_strain);
  EXPECT_NEAR(*m->residual_strain, s_r / d, 0.005);
}

}  // namespace
}  // namespace tetragel::diagnose
