#include "orchestrator/diagnose/locate_inputs.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "orchestrator/calibrate/objective.h"
#include "orchestrator/diagnose/phase_metrics.h"
#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/repository.h"
#include "orchestrator/stats/aggregate.h"
#include "orchestrator/stats/result_reader.h"

namespace tetragel::diagnose {

namespace {

using stats::same_rate;

// Model bead sizes within this ratio are one size (the group means of one nominal bead differ
// by a per cent or two between protocols and seeds).
constexpr double kSameSizeRatio = 1.05;

bool several_sizes(const std::vector<double>& sizes_mm) {
  if (sizes_mm.empty()) return false;
  const auto [lo, hi] = std::minmax_element(sizes_mm.begin(), sizes_mm.end());
  return !same_bead_size(*lo, *hi);
}

// Is `own` (a model bead's size) the size nearest to a recording of diameter d: the same
// size as the model size nearest d in ln d? (Every protocol's model of one bead has its own
// mean size, a per cent or two apart.) A recording without a diameter (d <= 0) goes to the
// first model listed.
bool nearest_size(double d, double own, const std::vector<double>& models) {
  double nearest = models.front();
  if (d > 0.0) {
    for (const double m : models) {
      if (std::abs(std::log(d / m)) < std::abs(std::log(d / nearest))) nearest = m;
    }
  }
  return same_bead_size(nearest, own);
}

// Several distinct ages among the models (a day apart or more).
bool several_ages(const std::vector<double>& ages_days) {
  if (ages_days.empty()) return false;
  const auto [lo, hi] = std::minmax_element(ages_days.begin(), ages_days.end());
  return *hi - *lo >= 1.0;
}

// Is `own` (a model's age) the model age nearest a recording of age `age` [days]?
bool nearest_age(const std::optional<double>& age, double own, const std::vector<double>& models) {
  if (!age) return false;
  double nearest = models.front();
  for (const double m : models) {
    if (std::abs(*age - m) < std::abs(*age - nearest)) nearest = m;
  }
  return std::abs(nearest - own) < 0.5;
}

std::string describe(const char* name, const recordings::Stats& s, const char* unit) {
  std::ostringstream out;
  out << name << " " << s.mean << unit;
  if (s.s) out << " (s " << *s.s << unit << ", n " << s.n << ")";
  return out.str();
}

// The recordings' phase metrics in words, for a phase that is not compared.
std::string recorded_summary(const recordings::RateGroup& r) {
  if (r.protocol == recordings::ProtocolKind::kRelaxation) {
    return "recordings: " + describe("t50", r.t50_s, " s") + ", " +
           describe("final ratio", r.final_ratio, "");
  }
  return "recordings: " + describe("hysteresis", r.hysteresis_mj, " mJ") + ", " +
         describe("residual strain", r.residual_strain, "");
}

// The done realisations of a group as tests in the recordings' terms, from their result files.
std::vector<SimulatedTest> simulated_tests(store::Database& db, std::int64_t campaign_id,
                                           const stats::StoredGroup& g,
                                           std::vector<std::string>& problems) {
  store::Statement q = db.prepare(
      "SELECT r.path FROM campaign_jobs cj JOIN jobs j ON j.job_id = cj.job_id "
      "JOIN results r ON r.job_id = j.job_id WHERE cj.campaign_id = ?1 AND j.state = 'done' "
      "AND j.param_set_id = ?2 AND j.rate_mm_s = ?3 AND j.protocol = ?4 ORDER BY j.job_id");
  q.bind(1, campaign_id).bind(2, g.key.param_set_id).bind(3, g.key.rate_mm_s);
  q.bind(4, g.key.protocol);
  std::vector<SimulatedTest> out;
  while (q.step()) {
    const std::string path = q.column_text(0);
    try {
      const stats::ResultFile file = stats::read_result_file(path);
      double alpha = 1.0;
      if (file.derived.is_object() && file.derived.contains("time_scale") &&
          file.derived["time_scale"].is_number())
        alpha = file.derived["time_scale"].get<double>();
      const std::optional<SimulatedTest> t = simulated_test(stats::read_bead_series(path), alpha);
      if (t) {
        out.push_back(*t);
      } else {
        problems.push_back(path + ": the series never reaches contact");
      }
    } catch (const stats::ResultFileError& e) {
      problems.push_back(e.what());
    }
  }
  return out;
}

// The simulated envelope of a group on the grid, every done realisation's loading curve taken
// through the recordings' contact analysis (simulated_loading_curve): mean and CV per point
// where every analysed curve has a value. `why_not` says which realisations were left out (all
// of them: the envelope is empty).
std::vector<std::optional<PointStats>> aligned_envelope(const std::vector<SimulatedTest>& tests,
                                                        std::vector<std::string> problems,
                                                        double rate_mm_s,
                                                        const recordings::AnalysisOptions& options,
                                                        std::size_t points, std::string& why_not) {
  std::vector<std::vector<std::optional<double>>> curves;
  for (const SimulatedTest& t : tests) {
    std::string reason;
    if (auto curve = simulated_loading_curve(t, rate_mm_s, options, reason)) {
      curve->resize(points);
      curves.push_back(std::move(*curve));
    } else {
      problems.push_back(reason);
    }
  }
  if (!problems.empty()) {
    why_not = std::to_string(problems.size()) + " of " +
              std::to_string(problems.size() + curves.size()) +
              " realisation(s) left out of the loading comparison: " + problems.front();
  }
  std::vector<std::optional<PointStats>> out(points);
  if (curves.empty()) return out;
  for (std::size_t i = 0; i < points; ++i) {
    double sum = 0.0, sum2 = 0.0;
    bool all = true;
    for (const auto& c : curves) {
      if (!c[i]) {
        all = false;
        break;
      }
      sum += *c[i];
      sum2 += *c[i] * *c[i];
    }
    if (!all) continue;
    const double n = static_cast<double>(curves.size());
    const double mean = sum / n;
    if (!(mean > 0.0)) continue;
    PointStats p{curves.size(), mean, std::nullopt};
    if (curves.size() >= 2) {
      const double var = std::max(0.0, (sum2 - n * mean * mean) / (n - 1.0));
      p.cv = std::sqrt(var) / mean;
    }
    out[i] = p;
  }
  return out;
}

void add_problems(PhaseGroupInput& in, const std::vector<std::string>& problems) {
  if (problems.empty()) return;
  in.notes.push_back(std::to_string(problems.size()) +
                     " realisation(s) left out of the phase metrics: " + problems.front());
}

// A simulated hold relaxed by more than this (1 - F(end)/F(t0), ensemble mean) is not taken as
// rate-independent under --quasi-static.
constexpr double kQuasiStaticHoldRelaxation = 0.05;

// --quasi-static holds: a rate-independent model's hold is the same on every time scale, so each
// simulated hold's time axis is stretched (from the hold's start) to the shortest recorded hold of
// the group, and the two are compared over the same real seconds. Refused (nullopt, `why_not`)
// when the simulated holds relax by more than kQuasiStaticHoldRelaxation: then the model has a
// time scale of its own and its holds must be run at the recorded rates.
std::optional<std::vector<SimulatedTest>> stretched_holds(const std::vector<SimulatedTest>& tests,
                                                          const recordings::RateGroup& match,
                                                          const recordings::SetAnalysis& analysis,
                                                          std::string& note, std::string& why_not) {
  double recorded = std::numeric_limits<double>::infinity();
  for (const std::size_t m : match.members) {
    if (analysis.recordings[m].relaxation)
      recorded = std::min(recorded, analysis.recordings[m].relaxation->hold_duration_s);
  }
  if (!std::isfinite(recorded)) {
    why_not = "no recording with a hold";
    return std::nullopt;
  }
  std::vector<SimulatedTest> out;
  double relaxed = 0.0, simulated = std::numeric_limits<double>::infinity();
  std::size_t without = 0;
  for (const SimulatedTest& t : tests) {
    const std::optional<recordings::RelaxationMetrics> m = simulated_relaxation(t, std::nullopt);
    if (!m || !(m->hold_duration_s > 0.0)) {
      ++without;
      continue;
    }
    const double factor = recorded / m->hold_duration_s;
    SimulatedTest stretched = t;
    for (double& time : stretched.time_s) {
      if (time > m->hold_start_time_s)
        time = m->hold_start_time_s + (time - m->hold_start_time_s) * factor;
    }
    relaxed += 1.0 - m->final_ratio;
    simulated = std::min(simulated, m->hold_duration_s);
    out.push_back(std::move(stretched));
  }
  if (out.empty()) {
    why_not = "the campaign's result files give no simulated hold";
    return std::nullopt;
  }
  relaxed /= static_cast<double>(out.size());
  std::ostringstream words;
  words.precision(3);
  if (relaxed > kQuasiStaticHoldRelaxation) {
    words << "--quasi-static: the model's own holds relax by " << 100.0 * relaxed
          << " % (1 - F(end)/F(t0), ensemble mean) over " << simulated << " s, more than "
          << 100.0 * kQuasiStaticHoldRelaxation
          << " %: not rate-independent on hold; run the holds at the recorded rates";
    why_not = words.str();
    return std::nullopt;
  }
  words << "--quasi-static: the model's holds (" << simulated << " s, relaxed by "
        << 100.0 * relaxed << " %) stretched to the recordings' " << recorded
        << " s (a rate-independent model's hold is the same on every time scale)";
  if (without > 0) words << "; " << without << " realisation(s) without a hold left out";
  note = words.str();
  return out;
}

// Mean and sample variance (0 for one value) of the logs of the positive values, and their count.
void log_stats(const std::vector<double>& values, double& mean, double& var, std::size_t& n) {
  std::vector<double> logs;
  for (const double v : values) {
    if (v > 0.0) logs.push_back(std::log(v));
  }
  n = logs.size();
  mean = var = 0.0;
  if (n == 0) return;
  for (const double x : logs) mean += x;
  mean /= static_cast<double>(n);
  for (const double x : logs) var += (x - mean) * (x - mean);
  var = n >= 2 ? var / static_cast<double>(n - 1) : 0.0;
}

// ln F(t_c)/F(t0) of both sides and the recordings' ln t50, for Name's hold tests; nullopt when a
// side has no positive ratio.
std::optional<HoldEvidence> hold_evidence(const std::vector<recordings::RelaxationMetrics>& sim,
                                          const std::vector<recordings::RelaxationMetrics>& rec,
                                          double duration_s, double strain) {
  const auto final_ratios = [](const std::vector<recordings::RelaxationMetrics>& side) {
    std::vector<double> out;
    for (const recordings::RelaxationMetrics& m : side) out.push_back(m.final_ratio);
    return out;
  };
  HoldEvidence h;
  h.duration_s = duration_s;
  h.strain = strain;
  log_stats(final_ratios(sim), h.sim_mean, h.sim_var, h.n_sim);
  log_stats(final_ratios(rec), h.rec_mean, h.rec_var, h.n_rec);
  if (h.n_sim == 0 || h.n_rec == 0) return std::nullopt;
  std::vector<double> t50;
  for (const recordings::RelaxationMetrics& m : rec) {
    if (m.t50_s) t50.push_back(*m.t50_s);
  }
  log_stats(t50, h.rec_log_t50_mean, h.rec_log_t50_var, h.n_rec_t50);
  return h;
}

// The hold curve of one test for the overlays: F(t)/F(t0) averaged over the bins [edges[k],
// edges[k+1]) of the time since the hold's start; the force less `baseline_n` (the analysis's).
std::vector<std::optional<double>> hold_curve(const std::vector<double>& time_s,
                                              const std::vector<double>& force_n,
                                              const recordings::RelaxationMetrics& m,
                                              const std::vector<double>& edges, double baseline_n) {
  std::vector<double> sum(edges.size() - 1, 0.0);
  std::vector<std::size_t> count(edges.size() - 1, 0);
  if (m.peak_force_n > 0.0) {
    for (std::size_t i = 0; i < time_s.size() && i < force_n.size(); ++i) {
      const double t = time_s[i] - m.hold_start_time_s;
      if (t < edges.front() || t >= edges.back()) continue;
      const std::size_t k = static_cast<std::size_t>(
          std::upper_bound(edges.begin(), edges.end(), t) - edges.begin() - 1);
      sum[k] += (force_n[i] - baseline_n) / m.peak_force_n;
      ++count[k];
    }
  }
  std::vector<std::optional<double>> out(sum.size());
  for (std::size_t k = 0; k < sum.size(); ++k) {
    if (count[k] > 0) out[k] = sum[k] / static_cast<double>(count[k]);
  }
  return out;
}

// Both sides' hold curves over [0, common]: 40 bins evenly in ln t from common / 1000.
PhaseCurves hold_curves(
    const std::vector<std::pair<const SimulatedTest*, recordings::RelaxationMetrics>>& sim,
    const std::vector<std::size_t>& rec, const recordings::RecordingSet& set,
    const recordings::SetAnalysis& analysis, double common) {
  constexpr std::size_t kBins = 40;
  std::vector<double> edges;
  for (std::size_t k = 0; k <= kBins; ++k)
    edges.push_back(common * std::pow(1e-3, 1.0 - static_cast<double>(k) / kBins));
  PhaseCurves c;
  for (std::size_t k = 0; k < kBins; ++k) c.x.push_back(std::sqrt(edges[k] * edges[k + 1]));
  for (const auto& [t, m] : sim)
    c.simulated.push_back(hold_curve(t->time_s, t->force_n, m, edges, 0.0));
  for (const std::size_t m : rec) {
    const recordings::RecordingAnalysis& a = analysis.recordings[m];
    const recordings::Samples& samples = set.recordings[m].samples;
    c.recorded.push_back(hold_curve(samples.time_s, samples.force_n, *a.relaxation, edges,
                                    a.trigger ? a.trigger->baseline_n : 0.0));
  }
  return c;
}

std::optional<PhaseGroupInput> hold_input(
    const std::vector<SimulatedTest>& tests, std::vector<std::string> problems,
    const stats::StoredGroup& g, const recordings::RateGroup& match,
    const recordings::RecordingSet& set, const recordings::SetAnalysis& analysis, double rate_mm_s,
    std::optional<HoldEvidence>& evidence, std::string& why_not) {
  std::vector<std::pair<const SimulatedTest*, recordings::RelaxationMetrics>> sim;
  for (const SimulatedTest& t : tests) {
    if (auto m = simulated_relaxation(t, std::nullopt)) {
      sim.emplace_back(&t, *m);
    } else {
      problems.push_back("a series without a hold (did the run end before it?)");
    }
  }
  std::vector<std::size_t> rec;
  for (const std::size_t m : match.members) {
    if (analysis.recordings[m].relaxation) rec.push_back(m);
  }
  if (sim.empty() || rec.empty()) {
    why_not = sim.empty() ? "the campaign's result files give no simulated hold (" +
                                std::to_string(tests.size()) + " readable series" +
                                (problems.empty() ? "" : "; " + problems.front()) + ")"
                          : "no recording with a hold";
    return std::nullopt;
  }
  // Both sides over the same hold duration: the shortest hold of either.
  double common = sim.front().second.hold_duration_s;
  double sim_longest = 0.0, rec_longest = 0.0;
  for (const auto& [t, m] : sim) {
    common = std::min(common, m.hold_duration_s);
    sim_longest = std::max(sim_longest, m.hold_duration_s);
  }
  for (const std::size_t m : rec) {
    common = std::min(common, analysis.recordings[m].relaxation->hold_duration_s);
    rec_longest = std::max(rec_longest, analysis.recordings[m].relaxation->hold_duration_s);
  }
  const auto longer = [&](double duration) { return duration > common * (1.0 + 1e-9); };
  std::vector<recordings::RelaxationMetrics> sim_metrics, rec_metrics;
  for (const auto& [t, m] : sim) {
    if (!longer(m.hold_duration_s)) {
      sim_metrics.push_back(m);
    } else if (auto cut = simulated_relaxation(*t, common)) {
      sim_metrics.push_back(*cut);
    }
  }
  for (const std::size_t m : rec) {
    const recordings::RelaxationMetrics& full = *analysis.recordings[m].relaxation;
    if (!longer(full.hold_duration_s)) {
      rec_metrics.push_back(full);
    } else if (auto cut = recorded_relaxation(set.recordings[m], analysis.options,
                                              full.hold_start_time_s, common)) {
      rec_metrics.push_back(*cut);
    }
  }
  PhaseGroupInput in;
  in.param_set_id = g.key.param_set_id;
  in.protocol = g.key.protocol;
  in.phase = "hold";
  in.rate_mm_s = rate_mm_s;
  in.target_strain = analysis.recordings[rec.front()].metadata.protocol.target_strain;
  in.window_lo = 0.0;
  in.window_hi = common;
  in.window_unit = "s";
  in.metrics = hold_metrics(sim_metrics, rec_metrics);
  in.curves = hold_curves(sim, rec, set, analysis, common);
  // Name's hold test needs the hold strain for the loading time before the hold.
  if (in.target_strain)
    evidence = hold_evidence(sim_metrics, rec_metrics, common, *in.target_strain);
  if (longer(sim_longest) || longer(rec_longest)) {
    std::ostringstream note;
    note << "compared over the first " << common << " s of the hold (the longest simulated hold "
         << sim_longest << " s, recorded " << rec_longest << " s)";
    in.notes.push_back(note.str());
  }
  add_problems(in, problems);
  return in;
}

// ln hysteresis of both sides, the recordings' mean turning strain and the model's mean loading
// and hysteresis work, for Name's cycle test; nullopt when a side has no positive hysteresis.
std::optional<CycleEvidence> cycle_evidence(const std::vector<recordings::CyclicMetrics>& sim,
                                            const std::vector<recordings::CyclicMetrics>& rec) {
  std::vector<double> sim_w, rec_w;
  CycleEvidence e;
  for (const recordings::CyclicMetrics& m : sim) {
    sim_w.push_back(m.hysteresis_mj);
    e.sim_loading_work_mj += m.loading_work_mj / static_cast<double>(sim.size());
    e.sim_hysteresis_mj += m.hysteresis_mj / static_cast<double>(sim.size());
  }
  for (const recordings::CyclicMetrics& m : rec) {
    rec_w.push_back(m.hysteresis_mj);
    e.strain += m.max_strain / static_cast<double>(rec.size());
  }
  log_stats(sim_w, e.sim_mean, e.sim_var, e.n_sim);
  log_stats(rec_w, e.rec_mean, e.rec_var, e.n_rec);
  if (e.n_sim == 0 || e.n_rec == 0 || !(e.sim_hysteresis_mj > 0.0)) return std::nullopt;
  return e;
}

std::optional<PhaseGroupInput> unloading_input(
    const std::vector<SimulatedTest>& tests, std::vector<std::string> problems,
    const stats::StoredGroup& g, const recordings::RateGroup& match,
    const recordings::SetAnalysis& analysis, double rate_mm_s,
    std::optional<CycleEvidence>& evidence, std::string& why_not) {
  std::vector<recordings::CyclicMetrics> sim, rec;
  for (const SimulatedTest& t : tests) {
    if (auto m = simulated_cycle(t, analysis.options.cyclic)) {
      sim.push_back(*m);
    } else {
      problems.push_back("a series without an unloading branch (did the run end before it?)");
    }
  }
  for (const std::size_t m : match.members) {
    if (analysis.recordings[m].cyclic) rec.push_back(*analysis.recordings[m].cyclic);
  }
  if (sim.empty() || rec.empty()) {
    why_not = sim.empty() ? "the campaign's result files give no simulated unloading branch (" +
                                std::to_string(tests.size()) + " readable series" +
                                (problems.empty() ? "" : "; " + problems.front()) + ")"
                          : "no recording with an unloading branch";
    return std::nullopt;
  }
  PhaseGroupInput in;
  in.param_set_id = g.key.param_set_id;
  in.protocol = g.key.protocol;
  in.phase = "unloading";
  in.rate_mm_s = rate_mm_s;
  in.target_strain = analysis.recordings[match.members.front()].metadata.protocol.target_strain;
  in.window_lo = 0.0;
  in.window_hi = match.max_strain.mean;
  in.window_unit = "strain";
  in.metrics = unloading_metrics(sim, rec);
  for (std::size_t k = 0; k < recordings::kCycleBins; ++k)
    in.curves.x.push_back((static_cast<double>(k) + 0.5) * recordings::kCycleBinStrain);
  for (const recordings::CyclicMetrics& m : sim) {
    in.curves.simulated.push_back(m.unloading_ratio);
    in.curves.simulated_loading.push_back(m.loading_ratio);
  }
  for (const recordings::CyclicMetrics& m : rec) {
    in.curves.recorded.push_back(m.unloading_ratio);
    in.curves.recorded_loading.push_back(m.loading_ratio);
  }
  evidence = cycle_evidence(sim, rec);
  add_problems(in, problems);
  return in;
}

}  // namespace

std::optional<double> run_age_days(const nlohmann::json& run) {
  if (!run.is_object() || !run.contains("mechanisms")) return std::nullopt;
  const nlohmann::json& m = run.at("mechanisms");
  if (!m.is_object() || !m.contains("aging") || !m.at("aging").is_object()) return std::nullopt;
  const nlohmann::json& age = m.at("aging").value("age_days", nlohmann::json());
  if (!age.is_number()) return std::nullopt;
  return age.get<double>();
}

bool same_bead_size(double a_mm, double b_mm) {
  return std::max(a_mm, b_mm) <= kSameSizeRatio * std::min(a_mm, b_mm);
}

std::vector<double> model_bead_sizes_mm(store::Database& db, std::int64_t campaign_id,
                                        const stats::StrainGrid& grid) {
  stats::aggregate_campaign(db, campaign_id, grid);
  std::vector<double> out;
  for (const stats::StoredGroup& g : stats::stored_groups(db, campaign_id)) {
    for (const auto& [name, summary] : stats::stored_scalars(db, g.id)) {
      if (name == "initial_height_m" && summary.mean) out.push_back(*summary.mean * 1e3);
    }
  }
  return out;
}

LocateInputs gather_inputs(store::Database& db, std::int64_t campaign_id,
                           const std::string& recording_set, const stats::StrainGrid& grid,
                           const GatherOptions& gather) {
  recordings::RecordingSet set;
  try {
    set = recordings::load_recording_set(db, recording_set);
  } catch (const std::exception& e) {
    throw std::invalid_argument("recording set '" + recording_set + "': " + e.what());
  }
  recordings::AnalysisOptions options;
  options.grid = calibrate::recordings_grid(grid);
  const recordings::SetAnalysis analysis = recordings::analyse_set(set, options);

  stats::aggregate_campaign(db, campaign_id, grid);
  LocateInputs out;
  const std::vector<stats::StoredGroup> stored = stats::stored_groups(db, campaign_id);
  // Quasi-static: a parameter set and protocol the campaign has at one rate stands for every
  // recorded rate; at several rates (its holds run at the recorded rates, say), each is compared
  // with its own rate.
  std::map<std::pair<std::string, std::string>, std::set<double>> rates_of;
  for (const stats::StoredGroup& g : stored)
    rates_of[{g.key.param_set_id, g.key.protocol}].insert(g.key.rate_mm_s);
  const auto stands_for_every_rate = [&](const stats::StoredGroup& g) {
    if (!gather.quasi_static) return false;
    const std::set<double>& rates = rates_of.at({g.key.param_set_id, g.key.protocol});
    return std::all_of(rates.begin(), rates.end(),
                       [&](double r) { return same_rate(r, *rates.begin()); });
  };
  std::vector<bool> used(analysis.groups.size(), false);
  // Several bead sizes among the models: each recording goes to the nearest one's groups only.
  const bool by_size = several_sizes(gather.model_bead_sizes_mm);
  // Several ages among the models (aging in the solver): each recording goes to the model of
  // its batch's age only.
  const bool by_age = gather.own_age_days && several_ages(gather.model_ages_days);
  std::deque<recordings::RateGroup> nearest_members;  // the groups' subsets (stable addresses)
  for (const stats::StoredGroup& g : stored) {
    std::optional<double> sim_diameter_mm, sim_size_mm, sim_reduced_modulus_pa;
    std::optional<double> share_tt, share_tw, share_ww;
    for (const auto& [name, summary] : stats::stored_scalars(db, g.id)) {
      if (name == "bead_diameter_m" && summary.mean) sim_diameter_mm = *summary.mean * 1e3;
      if (name == "initial_height_m" && summary.mean) sim_size_mm = *summary.mean * 1e3;
      if (name == "reduced_modulus_apparent_pa" && summary.mean)
        sim_reduced_modulus_pa = *summary.mean;
      if (name == "contact_share_tt_at_0.3") share_tt = summary.mean;
      if (name == "contact_share_tw_at_0.3") share_tw = summary.mean;
      if (name == "contact_share_ww_at_0.3") share_ww = summary.mean;
    }
    const bool every_rate = stands_for_every_rate(g);
    std::vector<const recordings::RateGroup*> matches;
    for (std::size_t k = 0; k < analysis.groups.size(); ++k) {
      const recordings::RateGroup& r = analysis.groups[k];
      if (std::string(recordings::to_string(r.protocol)) != g.key.protocol ||
          !(every_rate || same_rate(r.rate_mm_s, g.key.rate_mm_s)) || r.members.empty())
        continue;
      if ((by_size && sim_size_mm) || by_age) {
        recordings::RateGroup sub;
        sub.protocol = r.protocol;
        sub.rate_mm_s = r.rate_mm_s;
        for (const std::size_t m : r.members) {
          const recordings::RecordingAnalysis& a = analysis.recordings[m];
          if (by_size && sim_size_mm &&
              !nearest_size(a.diameter_mm, *sim_size_mm, gather.model_bead_sizes_mm))
            continue;
          if (by_age &&
              !nearest_age(a.metadata.age_days, *gather.own_age_days, gather.model_ages_days))
            continue;
          sub.members.push_back(m);
        }
        if (sub.members.empty()) continue;
        recordings::summarise_group(sub, analysis.recordings, analysis.options);
        nearest_members.push_back(std::move(sub));
        matches.push_back(&nearest_members.back());
      } else {
        matches.push_back(&r);
      }
      used[k] = true;
    }
    if (matches.empty() || g.n_done == 0) {
      const std::string none = "in the campaign only: no analysed " + g.key.protocol +
                               " recording at this rate" +
                               (by_size ? " whose diameter is nearest this model's bead" : "") +
                               (by_age ? " whose age is nearest this model's" : "");
      out.not_compared.push_back({g.key.protocol, "loading", g.key.rate_mm_s,
                                  matches.empty() ? none : "no done realisation"});
      continue;
    }
    // Every done realisation's result file, read once for the loading, hold and unloading.
    std::vector<std::string> read_problems;
    const std::vector<SimulatedTest> tests = simulated_tests(db, campaign_id, g, read_problems);
    std::string why_not;
    std::vector<std::optional<PointStats>> simulated =
        aligned_envelope(tests, read_problems, g.key.rate_mm_s, options, grid.points, why_not);
    if (!why_not.empty())
      out.not_compared.push_back({g.key.protocol, "loading", g.key.rate_mm_s, why_not});
    if (std::none_of(simulated.begin(), simulated.end(),
                     [](const std::optional<PointStats>& p) { return p.has_value(); })) {
      // No realisation passes the recordings' contact analysis: the stored envelope, strain from
      // the solver's own contact.
      for (const stats::EnvelopePoint& p : stats::stored_envelope(db, g.id)) {
        const long i = std::lround((p.strain - grid.start) / grid.step);
        if (i < 0 || static_cast<std::size_t>(i) >= grid.points || p.force.n != g.n_done ||
            !p.force.mean)
          continue;
        simulated[static_cast<std::size_t>(i)] = PointStats{p.force.n, *p.force.mean, p.force.cv};
      }
    }
    for (const recordings::RateGroup* match : matches) {
      GroupInput in;
      in.param_set_id = g.key.param_set_id;
      in.protocol = g.key.protocol;
      // Quasi-static: the simulated group is compared at the recordings' rate.
      in.rate_mm_s = every_rate ? match->rate_mm_s : g.key.rate_mm_s;
      in.simulated = simulated;
      in.sim_size_mm = sim_size_mm;
      if (by_age) in.model_age_days = gather.own_age_days;
      in.recorded.resize(grid.points);
      for (std::size_t i = 0; i < grid.points && i < match->envelope.size(); ++i) {
        const recordings::Stats& s = match->envelope[i];
        if (s.n != match->members.size()) continue;
        in.recorded[i] = PointStats{s.n, s.mean, s.cv};
      }
      NameGroup named;
      named.param_set_id = in.param_set_id;
      named.protocol = in.protocol;
      named.rate_mm_s = in.rate_mm_s;
      named.simulated = in.simulated;
      named.model_age_days = in.model_age_days;
      for (const std::size_t m : match->members) {
        const recordings::RecordingAnalysis& a = analysis.recordings[m];
        ReplicateCurve r;
        r.force_n = a.loading_curve;
        r.force_n.resize(grid.points);
        r.diameter_mm = a.diameter_mm;
        r.age_days = a.metadata.age_days;
        r.batch = a.metadata.batch.value_or("");
        named.replicates.push_back(std::move(r));
      }
      if (sim_diameter_mm) named.sim_diameter_mm = *sim_diameter_mm;
      if (sim_reduced_modulus_pa) named.sim_reduced_modulus_pa = *sim_reduced_modulus_pa;
      if (share_tt && share_tw && share_ww)
        named.sim_contact_shares = ContactShares{*share_tt, *share_tw, *share_ww};
      const double in_rate = in.rate_mm_s;
      out.groups.push_back(std::move(in));
      out.name_groups.push_back(std::move(named));
      // The hold and the unloading branch: the recordings' metrics against the same metrics of
      // the simulated series.
      if (match->protocol != recordings::ProtocolKind::kRelaxation &&
          match->protocol != recordings::ProtocolKind::kCyclic)
        continue;
      const bool hold = match->protocol == recordings::ProtocolKind::kRelaxation;
      std::string note, quasi_static_note;
      std::optional<PhaseGroupInput> phase;
      std::optional<HoldEvidence> evidence;
      std::optional<CycleEvidence> cycle;
      if (hold && every_rate) {
        // The simulated holds on the recordings' clock; an unloading branch of a rate-independent
        // model is the same at every rate and is compared as it is.
        if (const auto stretched =
                stretched_holds(tests, *match, analysis, quasi_static_note, note))
          phase = hold_input(*stretched, read_problems, g, *match, set, analysis, in_rate, evidence,
                             note);
      } else if (hold) {
        phase = hold_input(tests, read_problems, g, *match, set, analysis, in_rate, evidence, note);
      } else {
        phase = unloading_input(tests, read_problems, g, *match, analysis, in_rate, cycle, note);
      }
      if (phase && evidence) out.name_groups.back().hold = evidence;
      if (phase && cycle) out.name_groups.back().cycle = cycle;
      if (phase) {
        phase->sim_size_mm = sim_size_mm;
        if (!quasi_static_note.empty())
          phase->notes.insert(phase->notes.begin(), quasi_static_note);
        if (every_rate && !hold) {
          std::ostringstream words;
          words << "--quasi-static: the model's unloading branch at its own rate ("
                << g.key.rate_mm_s << " mm/s) stands for this rate's";
          phase->notes.insert(phase->notes.begin(), words.str());
        }
        out.phases.push_back(std::move(*phase));
      } else {
        out.not_compared.push_back({g.key.protocol, hold ? "hold" : "unloading", in_rate,
                                    recorded_summary(*match) + "; " + note});
      }
    }
  }
  for (std::size_t k = 0; k < analysis.groups.size(); ++k) {
    const recordings::RateGroup& r = analysis.groups[k];
    if (used[k] || r.members.empty()) continue;
    out.not_compared.push_back({std::string(recordings::to_string(r.protocol)), "loading",
                                r.rate_mm_s,
                                "in the recordings only: the campaign has no group "
                                "at this protocol and rate"});
  }
  return out;
}

}  // namespace tetragel::diagnose
