#include "orchestrator/calibrate/objective.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/repository.h"

namespace tetragel::calibrate {

namespace {

using stats::same_rate;

recordings::SetAnalysis analyse(store::Database& db, const std::string& set,
                                const stats::StrainGrid& grid) {
  recordings::RecordingSet recordings;
  try {
    recordings = recordings::load_recording_set(db, set);
  } catch (const std::exception& e) {
    throw std::invalid_argument("recording set '" + set + "': " + e.what());
  }
  recordings::AnalysisOptions options;
  options.grid = recordings_grid(grid);
  return recordings::analyse_set(recordings, options);
}

}  // namespace

recordings::StrainGrid recordings_grid(const stats::StrainGrid& grid) {
  recordings::StrainGrid g;
  g.start = grid.start;
  g.step = grid.step;
  g.stop = grid.strain(grid.points - 1);
  return g;
}

std::vector<RateCurve> recording_mean_curves(store::Database& db, const std::string& set,
                                             const stats::StrainGrid& grid,
                                             const std::optional<DiameterRange>& diameter_mm) {
  const recordings::SetAnalysis analysis = analyse(db, set, grid);
  std::vector<RateCurve> out;
  for (const recordings::RateGroup& all : analysis.groups) {
    if (all.protocol != recordings::ProtocolKind::kMonotonic) continue;
    // The group as analysed, or its replicates of the diameter range summarised again.
    std::optional<recordings::RateGroup> subset;
    if (diameter_mm) {
      subset = all;
      std::erase_if(subset->members, [&](std::size_t i) {
        const double d = analysis.recordings[i].diameter_mm;
        return d < diameter_mm->lo_mm || d > diameter_mm->hi_mm;
      });
      recordings::summarise_group(*subset, analysis.recordings, analysis.options);
    }
    const recordings::RateGroup& g = subset ? *subset : all;
    if (g.members.empty()) continue;
    RateCurve r{g.rate_mm_s, {}};
    r.curve.force_n.resize(grid.points);
    for (std::size_t i = 0; i < grid.points && i < g.envelope.size(); ++i) {
      // The mean where every replicate reaches the point: past the shortest replicate the mean
      // of the survivors would be biased towards the stiffer beads.
      if (g.envelope[i].n == g.members.size()) r.curve.force_n[i] = g.envelope[i].mean;
    }
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(),
            [](const RateCurve& x, const RateCurve& y) { return x.rate_mm_s < y.rate_mm_s; });
  return out;
}

const Curve* curve_at(const std::vector<RateCurve>& curves, double rate_mm_s) {
  for (const RateCurve& r : curves) {
    if (same_rate(r.rate_mm_s, rate_mm_s)) return &r.curve;
  }
  return nullptr;
}

std::vector<double> recording_rates(store::Database& db, const std::string& set) {
  std::vector<double> rates;
  for (const RateCurve& r : recording_mean_curves(db, set, stats::StrainGrid{})) {
    rates.push_back(r.rate_mm_s);
  }
  return rates;
}

std::vector<RateCurve> target_curves(store::Database& db, const nlohmann::json& target,
                                     const stats::StrainGrid& grid) {
  if (const auto e = target.find("exponential"); e != target.end()) {
    const double a = e->at("a_n").get<double>(), b = e->at("b").get<double>();
    RateCurve c;
    for (std::size_t i = 0; i < grid.points; ++i)
      c.curve.force_n.push_back(a * std::exp(b * grid.strain(i)));
    return {c};
  }
  const std::string set = target.at("recordings").get<std::string>();
  std::vector<double> wanted;
  if (const auto r = target.find("rates_mm_s"); r != target.end()) {
    wanted = r->get<std::vector<double>>();
    std::sort(wanted.begin(), wanted.end());
  } else {
    wanted = {target.at("rate_mm_s").get<double>()};
  }
  std::optional<DiameterRange> diameter;
  std::string within;
  if (const auto d = target.find("diameter_mm"); d != target.end()) {
    diameter = DiameterRange{d->at(0).get<double>(), d->at(1).get<double>()};
    within = " with a diameter in [" + d->at(0).dump() + ", " + d->at(1).dump() + "] mm";
  }
  const std::vector<RateCurve> curves = recording_mean_curves(db, set, grid, diameter);
  std::vector<RateCurve> out;
  for (const double rate : wanted) {
    if (const Curve* c = curve_at(curves, rate)) {
      out.push_back({rate, *c});
      continue;
    }
    std::string rates;
    for (const RateCurve& r : curves) {
      rates += (rates.empty() ? "" : ", ") + nlohmann::json(r.rate_mm_s).dump();
    }
    throw std::invalid_argument("recording set '" + set + "' has no analysed monotonic replicate" +
                                within + " at " + nlohmann::json(rate).dump() +
                                " mm/s (its monotonic rates" + (within.empty() ? "" : " so") +
                                ": " + (rates.empty() ? "none" : rates) + ")");
  }
  return out;
}

Curve target_curve(store::Database& db, const nlohmann::json& target,
                   const stats::StrainGrid& grid) {
  if (target.contains("rates_mm_s")) {
    throw std::invalid_argument(
        "the target has several rates (rates_mm_s); it has no single curve");
  }
  return target_curves(db, target, grid).front().curve;
}

std::optional<Curve> simulated_mean_curve(store::Database& db, std::int64_t campaign_id,
                                          const stats::GroupKey& key,
                                          const stats::StrainGrid& grid) {
  for (const stats::StoredGroup& g : stats::stored_groups(db, campaign_id)) {
    if (g.key.param_set_id != key.param_set_id || g.key.protocol != key.protocol ||
        !same_rate(g.key.rate_mm_s, key.rate_mm_s))
      continue;
    if (g.n_done == 0) return std::nullopt;
    Curve c;
    c.force_n.resize(grid.points);
    for (const stats::EnvelopePoint& p : stats::stored_envelope(db, g.id)) {
      const long i = std::lround((p.strain - grid.start) / grid.step);
      if (i < 0 || static_cast<std::size_t>(i) >= grid.points) continue;
      // As for recordings: only where every done realisation reaches the point.
      if (p.force.n == g.n_done) c.force_n[static_cast<std::size_t>(i)] = p.force.mean;
    }
    return c;
  }
  return std::nullopt;
}

Comparison compare(const Curve& simulated, const Curve& target, const stats::StrainGrid& grid,
                   const recordings::StrainWindow& window) {
  Comparison out;
  const recordings::StrainGrid g = recordings_grid(grid);
  out.rmsle_log1p = recordings::rmsle(g, simulated.force_n, target.force_n,
                                      recordings::RmsleForm::kLog1p, window);
  out.rmsle_relative = recordings::rmsle(g, simulated.force_n, target.force_n,
                                         recordings::RmsleForm::kRelative, window);
  double worst = -1.0;
  const std::size_t n = std::min({grid.points, simulated.force_n.size(), target.force_n.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const double strain = grid.strain(i);
    if (!window.contains(strain) || !simulated.force_n[i] || !target.force_n[i]) continue;
    ++out.points;
    if (*simulated.force_n[i] <= 0.0 || *target.force_n[i] <= 0.0) continue;
    const double ratio = *simulated.force_n[i] / *target.force_n[i];
    if (std::abs(std::log(ratio)) > worst) {
      worst = std::abs(std::log(ratio));
      out.worst_strain = strain;
      out.worst_ratio = ratio;
    }
  }
  return out;
}

}  // namespace tetragel::calibrate
