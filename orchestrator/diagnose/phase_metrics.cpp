#include "orchestrator/diagnose/phase_metrics.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <span>

namespace tetragel::diagnose {

namespace {

using recordings::CyclicMetrics;
using recordings::RelaxationMetrics;

template <typename M>
std::vector<double> values_of(const std::vector<M>& all,
                              const std::function<std::optional<double>(const M&)>& get) {
  std::vector<double> out;
  for (const M& m : all) {
    if (const std::optional<double> v = get(m)) out.push_back(*v);
  }
  return out;
}

template <typename M>
PhaseMetric metric(const std::string& name, const std::string& label, const std::string& unit,
                   bool log_scale, bool needs_relaxation, Pattern higher, Pattern lower,
                   const std::vector<M>& simulated, const std::vector<M>& recorded,
                   const std::function<std::optional<double>(const M&)>& get) {
  PhaseMetric m;
  m.name = name;
  m.label = label;
  m.unit = unit;
  m.log_scale = log_scale;
  m.needs_relaxation = needs_relaxation;
  m.sim_higher = higher;
  m.sim_lower = lower;
  m.simulated = summarise(values_of(simulated, get), log_scale);
  m.recorded = summarise(values_of(recorded, get), log_scale);
  return m;
}

}  // namespace

std::optional<SimulatedTest> simulated_test(const stats::BeadSeries& series, double time_scale) {
  const std::size_t n = series.time_s.size();
  if (n == 0 || series.top_wall_z_m.size() != n || series.force_n.size() != n ||
      series.phase.size() != n || series.bottom_wall_z_m.size() != n)
    return std::nullopt;
  std::size_t contact = 0;
  while (contact < n && series.phase[contact] < 1) ++contact;
  if (contact == n) return std::nullopt;
  SimulatedTest t;
  t.time_s.resize(n);
  t.travel_mm.resize(n);
  t.force_n = series.force_n;
  const double top0 = series.top_wall_z_m.front();
  for (std::size_t i = 0; i < n; ++i) {
    t.time_s[i] = time_scale * series.time_s[i];
    t.travel_mm[i] = (top0 - series.top_wall_z_m[i]) * 1e3;
  }
  t.rest_index = n;
  for (std::size_t i = contact; i < n; ++i) {
    if (series.phase[i] == 3) {
      t.rest_index = i;
      break;
    }
  }
  t.contact_travel_mm = t.travel_mm[contact];
  t.diameter_mm = (series.top_wall_z_m[contact] - series.bottom_wall_z_m[contact]) * 1e3;
  return t;
}

std::optional<std::vector<std::optional<double>>> simulated_loading_curve(
    const SimulatedTest& test, double rate_mm_s, const recordings::AnalysisOptions& options,
    std::string& why_not) {
  const std::size_t n = test.time_s.size();
  std::size_t contact = 0;
  while (contact < n && test.travel_mm[contact] < test.contact_travel_mm) ++contact;
  if (n < 2 || contact + 1 >= n) {
    why_not = "the series has no loading branch";
    return std::nullopt;
  }
  recordings::Recording r;
  r.file_name = "(simulated)";
  r.metadata.replicate = "sim";
  r.metadata.rate_mm_s = rate_mm_s;
  r.metadata.protocol.kind = recordings::ProtocolKind::kMonotonic;
  // The probe's start height: the bead's height at contact plus the travel before it.
  r.metadata.start_height_mm = test.diameter_mm + test.contact_travel_mm;
  // The approach at zero force, lengthened backwards at the first interval's speed when it has
  // fewer samples than the trigger's baseline needs (twice, for the running average).
  const std::size_t needed = 2 * std::max(options.contact.baseline_samples, options.contact.window);
  const double dt = test.time_s[1] - test.time_s[0];
  const double speed = dt > 0.0 ? (test.travel_mm[1] - test.travel_mm[0]) / dt : 0.0;
  const std::size_t extra = contact < needed ? needed - contact : 0;
  if (extra > 0 && !(dt > 0.0 && speed > 0.0)) {
    why_not = "the series has too short an approach to place the trigger's baseline";
    return std::nullopt;
  }
  r.metadata.start_height_mm =
      *r.metadata.start_height_mm + static_cast<double>(extra) * dt * speed;
  r.samples.reserve(n + extra);
  for (std::size_t i = extra; i > 0; --i) {
    r.samples.push_back(test.time_s[0] - static_cast<double>(i) * dt,
                        test.travel_mm[0] - static_cast<double>(i) * dt * speed, 0.0);
  }
  for (std::size_t i = 0; i < n; ++i) {
    r.samples.push_back(test.time_s[i], test.travel_mm[i], i < contact ? 0.0 : test.force_n[i]);
  }
  // Times from zero, travel from zero, as an instrument writes them.
  const double t0 = r.samples.time_s.front(), x0 = r.samples.displacement_mm.front();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    r.samples.time_s[i] -= t0;
    r.samples.displacement_mm[i] -= x0;
  }
  const recordings::RecordingAnalysis a = recordings::analyse_recording(r, options);
  if (a.failure) {
    why_not = "the recordings' analysis fails on it: " + *a.failure;
    return std::nullopt;
  }
  return a.loading_curve;
}

std::optional<RelaxationMetrics> simulated_relaxation(
    const SimulatedTest& test, std::optional<double> limit_s,
    const recordings::RelaxationOptions& options) {
  recordings::RelaxationOptions o = options;
  o.hold_tolerance_mm = 1e-6;
  // From the first sample at rest when the series marks one (the step at the stop left out).
  const std::size_t from = test.rest_index < test.time_s.size() ? test.rest_index : 0;
  const auto analyse = [&](std::size_t count) {
    auto m = recordings::analyse_relaxation(
        std::span<const double>(test.time_s).subspan(from, count - from),
        std::span<const double>(test.travel_mm).subspan(from, count - from),
        std::span<const double>(test.force_n).subspan(from, count - from), o);
    if (m) m->hold_start_index += from;
    return m;
  };
  const auto full = analyse(test.time_s.size());
  if (!full || !limit_s || *limit_s >= full->hold_duration_s) return full;
  const double end_time = full->hold_start_time_s + *limit_s;
  std::size_t end = full->hold_start_index;
  while (end + 1 < test.time_s.size() && test.time_s[end + 1] <= end_time * (1.0 + 1e-12)) ++end;
  return analyse(end + 1);
}

std::optional<CyclicMetrics> simulated_cycle(const SimulatedTest& test,
                                             const recordings::CyclicOptions& options) {
  if (test.force_n.empty()) return std::nullopt;
  recordings::CyclicOptions o = options;
  const double peak = *std::max_element(test.force_n.begin(), test.force_n.end());
  if (!(peak > 0.0)) return std::nullopt;
  o.zero_force_n = std::min(o.zero_force_n, 0.01 * peak);
  return recordings::analyse_cycle(test.travel_mm, test.force_n, test.contact_travel_mm,
                                   test.diameter_mm, o);
}

std::optional<RelaxationMetrics> recorded_relaxation(const recordings::Recording& recording,
                                                     const recordings::AnalysisOptions& options,
                                                     double hold_start_s, double limit_s) {
  recordings::Recording cut = recording;
  const recordings::Samples& s = recording.samples;
  const double end_time = hold_start_s + limit_s;
  recordings::Samples kept;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.time_s[i] > end_time * (1.0 + 1e-12)) break;
    kept.push_back(s.time_s[i], s.displacement_mm[i], s.force_n[i]);
  }
  cut.samples = std::move(kept);
  const recordings::RecordingAnalysis a = recordings::analyse_recording(cut, options);
  if (a.failure) return std::nullopt;
  return a.relaxation;
}

std::vector<PhaseMetric> hold_metrics(const std::vector<RelaxationMetrics>& simulated,
                                      const std::vector<RelaxationMetrics>& recorded) {
  using R = RelaxationMetrics;
  using Get = std::function<std::optional<double>(const R&)>;
  return {
      metric<R>("final_ratio", "F(t_c)/F(t0)", "-", false, false, Pattern::kRelaxationTooSmall,
                Pattern::kRelaxationTooLarge, simulated, recorded,
                Get([](const R& m) -> std::optional<double> { return m.final_ratio; })),
      metric<R>("t50_s", "t50", "s", true, true, Pattern::kRelaxesTooSlowly,
                Pattern::kRelaxesTooFast, simulated, recorded,
                Get([](const R& m) { return m.t50_s; })),
      metric<R>("t80_s", "t80", "s", true, true, Pattern::kRelaxesTooSlowly,
                Pattern::kRelaxesTooFast, simulated, recorded,
                Get([](const R& m) { return m.t80_s; })),
      metric<R>("stretched_tau_s", "stretched-exponential tau", "s", true, true,
                Pattern::kRelaxesTooSlowly, Pattern::kRelaxesTooFast, simulated, recorded,
                Get([](const R& m) -> std::optional<double> {
                  if (!m.stretched) return std::nullopt;
                  return m.stretched->tau_s;
                })),
  };
}

std::vector<PhaseMetric> unloading_metrics(const std::vector<CyclicMetrics>& simulated,
                                           const std::vector<CyclicMetrics>& recorded) {
  using C = CyclicMetrics;
  using Get = std::function<std::optional<double>(const C&)>;
  return {
      metric<C>("hysteresis_mj", "hysteresis", "mJ", true, false, Pattern::kHysteresisTooLarge,
                Pattern::kHysteresisTooSmall, simulated, recorded,
                Get([](const C& m) -> std::optional<double> { return m.hysteresis_mj; })),
      metric<C>("loss_ratio", "loss ratio", "-", false, false, Pattern::kHysteresisTooLarge,
                Pattern::kHysteresisTooSmall, simulated, recorded,
                Get([](const C& m) -> std::optional<double> { return m.loss_ratio; })),
      metric<C>("residual_strain", "residual strain", "-", false, false,
                Pattern::kResidualStrainTooLarge, Pattern::kResidualStrainTooSmall, simulated,
                recorded, Get([](const C& m) { return m.residual_strain; })),
  };
}

}  // namespace tetragel::diagnose
