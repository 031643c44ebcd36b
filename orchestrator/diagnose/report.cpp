#include "orchestrator/diagnose/report.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "orchestrator/stats/statistics.h"

namespace tetragel::diagnose {

namespace {

using Json = nlohmann::json;

constexpr const char* kNaming =
    "not named: Name (issue 8 §3 step 2) was not run on this result, which only locates where the "
    "model and the recordings differ";

Json opt(const std::optional<double>& x) { return x ? Json(*x) : Json(nullptr); }

std::string fmt(double x, int digits = 3) {
  std::ostringstream out;
  out.precision(digits);
  out << x;
  return out.str();
}

std::string rates_text(const std::vector<double>& rates) {
  if (rates.size() == 1) return std::string("at ") + fmt(rates.front()) + " mm/s";
  return std::string("between ") + fmt(rates.front()) + std::string(" and ") + fmt(rates.back()) +
         " mm/s";
}

// The recordings relative to the model: F_rec / F_sim - 1 = 1 / ratio - 1.
std::string softer_stiffer(const std::vector<double>& ratios) {
  std::vector<double> pct;
  for (const double r : ratios) pct.push_back((1.0 / r - 1.0) * 100.0);
  const bool softer = std::all_of(pct.begin(), pct.end(), [](double p) { return p < 0; });
  const bool stiffer = std::all_of(pct.begin(), pct.end(), [](double p) { return p > 0; });
  std::vector<double> mag;
  for (const double p : pct) mag.push_back(std::abs(p));
  const auto [lo, hi] = std::minmax_element(mag.begin(), mag.end());
  const std::string range =
      std::abs(*hi - *lo) < 0.5 ? fmt(*lo, 3) : fmt(*lo, 3) + std::string("–") + fmt(*hi, 3);
  if (softer) return "the recordings are " + range + " % softer than the model";
  if (stiffer) return "the recordings are " + range + " % stiffer than the model";
  return "the recordings are by turns softer and stiffer than the model (by " + range + " %)";
}

constexpr const char* kAfterNote =
    "screening level: rmsle_after is the surrogate's held-out prediction (fitted without the "
    "held-out cell), not a solver run";
constexpr const char* kVerification =
    "not done: switch the winner on with model.settings[0].run_fragment in the campaign's "
    "RUN.json, run the held-out rates, and compare with query validation (issue 8 §3 step 4)";

// What is missing, in a researcher's words, when `m` wins.
std::string verdict_of(Mechanism m) {
  switch (m) {
    case Mechanism::kNone:
      return "no candidate explains it better than the model as it is on held-out data";
    case Mechanism::kDrainage:
      return "water drainage through the network (poroelasticity) is missing";
    case Mechanism::kViscoelastic:
      return "viscoelastic network bonds (a Maxwell element) are missing";
    case Mechanism::kCompliance:
      return "the testing machine's compliance (frame deflection counted as bead strain) is "
             "missing from the comparison";
    case Mechanism::kPreCompression:
      return "a strain-origin offset (pre-compression by the approach, or the contact point) "
             "separates the recordings from the model";
    case Mechanism::kAging:
      return "aging of the beads with storage time is missing";
    case Mechanism::kSizeScatter:
      return "the spread of bead diameters is missing from the simulated ensemble";
  }
  return "";
}

std::string mechanism_label(const NameResult& n) {
  std::string s = to_string(n.mechanism);
  for (const Mechanism m : n.tied) {
    s += '|';
    s += to_string(m);
  }
  return s;
}

Json parameters_json(const Evidence& e) {
  Json out = Json::array();
  for (const FittedParameter& p : e.parameters) {
    out.push_back({{"name", p.name},
                   {"value", p.value},
                   {"unit", p.unit},
                   {"prior", {p.lo, p.hi}},
                   {"at_bound", p.at_bound}});
  }
  return out;
}

std::string parameters_text(const Evidence& e) {
  std::string s;
  for (const FittedParameter& p : e.parameters) {
    if (!s.empty()) s += ", ";
    s += p.name + " = " + fmt(p.value) + (p.unit == "-" ? "" : " " + p.unit);
    if (p.at_bound) s += " (at its prior bound)";
  }
  return s;
}

// Mean over the rows of one RMSLE column.
std::optional<double> mean_of(const std::vector<RmsleRow>& rows,
                              std::optional<double> RmsleRow::*column) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const RmsleRow& r : rows) {
    if (!(r.*column)) continue;
    sum += *(r.*column);
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / static_cast<double>(n);
}

// What the named mechanism's fit leaves: the held-out cells whose RMSLE after stays above
// kLeftFactor times their scatter floor. The floor is the RMS standard error of the cell's
// comparison, so an exact model exceeds 3 x it in about 0.3 % of its cells (2 x: 5 %, one of
// a six-rate set's cells in four such sets). Each such cell's residual ln(F_rec / F_fit) is
// read by halves of the window: its shape (lower half minus upper half) and its level (their
// mean). A shape over strain is reported when every such cell has one of the same sign and
// larger than its floor; the level's range is reported with the rates at its ends.
constexpr double kLeftFactor = 3.0;

struct Left {
  std::vector<const RmsleRow*> cells;
  bool shape = false;                     // one sign, every |shape| above its cell's floor
  double shape_lo = 0.0, shape_hi = 0.0;  // the smallest and largest |shape|, signed as the cells
  const RmsleRow* level_lo = nullptr;     // the cells at the ends of the level's range
  const RmsleRow* level_hi = nullptr;
};

double shape_of(const RmsleRow& r) { return *r.left_low - *r.left_high; }
double level_of(const RmsleRow& r) { return 0.5 * (*r.left_low + *r.left_high); }

std::optional<Left> left_by_fit(const NameResult& n) {
  if (!n.possible || n.mechanism == Mechanism::kNone) return std::nullopt;
  Left l;
  for (const RmsleRow& r : n.rmsle) {
    // A cell without a scatter to compare with (a floor of 0) cannot be judged.
    if (!r.after_relative || !r.floor_relative || !r.left_low || !r.left_high) continue;
    if (*r.floor_relative <= 0.0) continue;
    if (*r.after_relative > kLeftFactor * *r.floor_relative) l.cells.push_back(&r);
  }
  if (l.cells.empty()) return std::nullopt;
  const double sign = shape_of(*l.cells.front()) >= 0.0 ? 1.0 : -1.0;
  l.shape = true;
  l.shape_lo = l.shape_hi = shape_of(*l.cells.front());
  l.level_lo = l.level_hi = l.cells.front();
  for (const RmsleRow* r : l.cells) {
    const double shape = shape_of(*r);
    l.shape = l.shape && sign * shape > *r->floor_relative;
    if (std::abs(shape) < std::abs(l.shape_lo)) l.shape_lo = shape;
    if (std::abs(shape) > std::abs(l.shape_hi)) l.shape_hi = shape;
    if (level_of(*r) < level_of(*l.level_lo)) l.level_lo = r;
    if (level_of(*r) > level_of(*l.level_hi)) l.level_hi = r;
  }
  return l;
}

// "35 % stiffer" or "20 % softer" for a mean ln(F_rec / F_fit).
std::string stiffer_by(double log_ratio) {
  const double pct = (std::exp(log_ratio) - 1.0) * 100.0;
  return fmt(std::abs(pct), 2) + (pct >= 0.0 ? " % stiffer" : " % softer");
}

// e.g. "the fit leaves more than 3 × the scatter floor in 6 of 6 held-out cells (0.1, 0.3 …
// mm/s): in each, relative to the fit, the recordings are 35–59 % stiffer at ε 0.1–0.3 than at
// 0.3–0.5, a shape over strain that no candidate of the registry was fitted to; their level
// against the fit goes from 37 % softer (0.1 mm/s) to 47 % stiffer (0.3 mm/s)".
std::string left_in_words(const NameResult& n, const Left& l) {
  std::vector<double> rates;
  for (const RmsleRow* r : l.cells) {
    if (std::none_of(rates.begin(), rates.end(),
                     [&](double x) { return stats::same_rate(x, r->rate_mm_s); }))
      rates.push_back(r->rate_mm_s);
  }
  std::sort(rates.begin(), rates.end());
  std::string at;
  for (const double r : rates) at += (at.empty() ? "" : ", ") + fmt(r);
  const double middle = n.options.rmsle_middle();
  std::string s = "the fit leaves more than " + fmt(kLeftFactor) + " × the scatter floor in " +
                  std::to_string(l.cells.size()) + " of " + std::to_string(n.rmsle.size()) +
                  " held-out cells (" + at + " mm/s)";
  if (l.shape) {
    const auto pct = [](double x) { return fmt(std::abs(std::exp(x) - 1.0) * 100.0, 2); };
    s += ": in each, relative to the fit, the recordings are " + pct(l.shape_lo) +
         (std::abs(l.shape_hi - l.shape_lo) > 0.01 ? "–" + pct(l.shape_hi) : std::string()) +
         (l.shape_lo > 0.0 ? " % stiffer" : " % softer") + " at ε " + fmt(n.options.rmsle_lo) +
         "–" + fmt(middle) + " than at " + fmt(middle) + "–" + fmt(n.options.rmsle_hi) +
         ", a shape over strain that no candidate of the registry was fitted to; their level";
  } else {
    s += ", with no shape over strain common to them; their level";
  }
  s += " against the fit ";
  if (l.level_lo == l.level_hi) return s + "is " + stiffer_by(level_of(*l.level_lo));
  return s + "goes from " + stiffer_by(level_of(*l.level_lo)) + " (" + fmt(l.level_lo->rate_mm_s) +
         " mm/s) to " + stiffer_by(level_of(*l.level_hi)) + " (" + fmt(l.level_hi->rate_mm_s) +
         " mm/s)";
}

Json left_json(const NameResult& n) {
  const std::optional<Left> l = left_by_fit(n);
  if (!l) return nullptr;
  const double middle = n.options.rmsle_middle();
  Json cells = Json::array();
  for (const RmsleRow* r : l->cells) {
    Json c = {{"protocol", r->protocol},
              {"rate", r->rate_mm_s},
              {"relative", opt(r->after_relative)},
              {"floor_relative", opt(r->floor_relative)},
              {"low", opt(r->left_low)},
              {"high", opt(r->left_high)},
              {"shape", shape_of(*r)},
              {"level", level_of(*r)}};
    if (!r->batch.empty()) c["batch"] = r->batch;
    cells.push_back(c);
  }
  return {{"rule", "held-out cells whose relative RMSLE after exceeds " + fmt(kLeftFactor) +
                       " x their scatter floor; low / high: mean ln(F_rec / F_fit) over each "
                       "half of the window; shape = low - high, level = (low + high) / 2; a "
                       "shape over strain when every cell's has one sign and exceeds its floor"},
          {"halves", {{n.options.rmsle_lo, middle}, {middle, n.options.rmsle_hi}}},
          {"shape_over_strain", l->shape},
          {"cells", cells},
          {"words", left_in_words(n, *l)}};
}

Json rmsle_json(const std::vector<RmsleRow>& rows, bool after) {
  Json out = Json::array();
  for (const RmsleRow& r : rows) {
    Json row = {{"protocol", r.protocol},
                {"rate", r.rate_mm_s},
                {"log1p", opt(after ? r.after_log1p : r.before_log1p)},
                {"relative", opt(after ? r.after_relative : r.before_relative)},
                {"floor_relative", opt(r.floor_relative)},
                {"points", r.points}};
    if (!r.batch.empty()) row["batch"] = r.batch;
    if (r.diameter_mm > 0.0) row["diameter_mm"] = r.diameter_mm;
    if (after) row["left"] = {opt(r.left_low), opt(r.left_high)};
    out.push_back(row);
  }
  return out;
}

bool named(const Diagnosis* d) { return d && d->name.possible; }

// Something is missing: Locate found a difference in the rate-group means, or Name, which also
// sees the batches and the replicates' scatter, named a candidate on held-out cells.
bool found(const LocateResult& r, const Diagnosis* d) {
  return r.significant() || (named(d) && d->name.mechanism != Mechanism::kNone);
}

// When Name keeps "none" but the recordings relax more on hold than the model while every
// loading branch matches: only a time-dependent mechanism relaxes on hold, and the surrogates of
// both (name.h) tie the hold's relaxation to a rate stiffening of the loading, which the loading
// curves do not show. Said, so that "none" is not read as "nothing is missing".
std::string hold_only_caveat(const LocateResult& r) {
  const bool hold_only =
      std::any_of(r.located.begin(), r.located.end(),
                  [](const Located& l) {
                    return l.phase == "hold" && l.pattern == Pattern::kRelaxationTooSmall;
                  }) &&
      std::all_of(r.located.begin(), r.located.end(),
                  [](const Located& l) { return l.phase == "hold" && l.only_in_phase; });
  if (!hold_only) return "";
  return "; but the recordings relax more on hold than the model while the loading matches at "
         "every rate: only a time-dependent mechanism (drainage or viscoelastic bonds) relaxes on "
         "hold, and the surrogates of both tie that relaxation to a rate stiffening of the "
         "loading that these loading curves do not show (a bead whose loading force is set by "
         "its rearrangements can relax on hold without it); the missing physics is time-dependent, "
         "its kind is not named";
}

}  // namespace

std::string verdict_in_words(const LocateResult& result, const Diagnosis& d) {
  const NameResult& n = d.name;
  std::string s = findings_in_words(result).front();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (!result.significant()) {
    if (!n.possible || n.mechanism == Mechanism::kNone) {
      s += " → no significant missing physics";
      if (n.possible) s += " (Name: none, weight " + fmt(n.confidence, 2) + ")";
      return s + ".";
    }
    s = "Nothing is located in the rate-group means, but the held-out cells (protocol × rate × "
        "batch, with the replicates' scatter) differ";
  }
  if (!n.possible) return s + " → not named: " + n.reason + ".";
  s += " → ";
  if (n.mechanism == Mechanism::kNone) {
    s += verdict_of(Mechanism::kNone) + " (mechanism none, weight " + fmt(n.confidence, 2) + ")";
    return s + hold_only_caveat(result) + ".";
  }
  s += verdict_of(n.mechanism);
  for (const Mechanism m : n.tied) s += ", or " + verdict_of(m);
  if (!n.tied.empty()) s += " — this set cannot tell them apart (tied)";
  const std::string fit = parameters_text(n.of(n.mechanism));
  if (!fit.empty()) s += "; screening fit " + fit;
  const auto before = mean_of(n.rmsle, &RmsleRow::before_relative);
  const auto after = mean_of(n.rmsle, &RmsleRow::after_relative);
  const auto before1 = mean_of(n.rmsle, &RmsleRow::before_log1p);
  const auto after1 = mean_of(n.rmsle, &RmsleRow::after_log1p);
  if (before && after) {
    s += "; held-out RMSLE " + fmt(*before, 2) + " → " + fmt(*after, 2) + " (log ratio";
    if (before1 && after1) s += "; log1p " + fmt(*before1, 2) + " → " + fmt(*after1, 2);
    s += ", mean over the held-out " + std::string(n.rmsle.size() == 1 ? "cell" : "cells");
    if (const auto floor = mean_of(n.rmsle, &RmsleRow::floor_relative))
      s += "; the scatter alone would leave " + fmt(*floor, 2);
    s += ")";
  }
  if (const std::optional<Left> l = left_by_fit(n)) s += "; " + left_in_words(n, *l);
  s += "; confidence " + fmt(n.confidence, 2) + " (screening level: surrogate, no solver run).";
  return s;
}

namespace {

// A phase metric's mean on one side, in its units (the geometric mean on the log scale; ratios
// in %).
std::string metric_value(const PhaseMetric& m, const MetricSummary& s) {
  if (s.n == 0) return "–";
  const double v = m.log_scale ? std::exp(s.mean) : s.mean;
  if (m.name == "final_ratio") return fmt(100.0 * v, 3) + " %";
  return fmt(v, 3) + (m.unit == "-" ? "" : " " + m.unit);
}

const PhaseMetricResult* metric_named(const PhaseGroupResult& g, const std::string& name) {
  for (const PhaseMetricResult& m : g.metrics) {
    if (m.metric.name == name) return &m;
  }
  return nullptr;
}

// One sentence for a hold or unloading group with a significant metric, e.g. "relaxation hold
// at 3 mm/s (ε = 0.3), over the first 10 s: the recordings relax to 62 % (t50 1.4 s); the model
// does not relax (98 %) …".
std::string phase_finding(const PhaseGroupResult& g, const PhaseOptions& o) {
  std::string s = g.protocol + " " + g.phase + " at " + fmt(g.rate_mm_s) + " mm/s";
  if (g.target_strain) s += " (ε = " + fmt(*g.target_strain) + ")";
  if (g.phase == "hold") {
    s += ", over the first " + fmt(g.window_hi) + " s of the hold: ";
    const PhaseMetricResult* ratio = metric_named(g, "final_ratio");
    const PhaseMetricResult* t50 = metric_named(g, "t50_s");
    const auto side = [&](bool sim) {
      if (!ratio) return std::string("–");
      const MetricSummary& r = sim ? ratio->metric.simulated : ratio->metric.recorded;
      if (r.n == 0) return std::string("no value");
      std::string t =
          r.mean > 1.0 - o.min_drop
              ? "does not relax (" + metric_value(ratio->metric, r) + ")"
              : "relax" + std::string(sim ? "es" : "") + " to " + metric_value(ratio->metric, r);
      if (t50 && r.mean <= 1.0 - o.min_drop) {
        const MetricSummary& h = sim ? t50->metric.simulated : t50->metric.recorded;
        if (h.n > 0) t += " (t½ " + metric_value(t50->metric, h) + ")";
      }
      return t;
    };
    s += "the recordings " + side(false) + "; the model " + side(true);
  } else {
    const PhaseMetricResult* h = metric_named(g, "hysteresis_mj");
    const PhaseMetricResult* r = metric_named(g, "residual_strain");
    const auto side = [&](bool sim) {
      std::string t;
      if (h) t += metric_value(h->metric, sim ? h->metric.simulated : h->metric.recorded);
      if (r)
        t += " (residual strain " +
             metric_value(r->metric, sim ? r->metric.simulated : r->metric.recorded) + ")";
      return t;
    };
    s += ": the recordings dissipate " + side(false) + " per cycle; the model " + side(true);
  }
  std::vector<std::string> patterns;
  for (const PhaseMetricResult& m : g.metrics) {
    if (!m.significant) continue;
    s += "; " + m.metric.label + ": " + to_string(m.direction) + " (model " +
         metric_value(m.metric, m.metric.simulated) + " against " +
         metric_value(m.metric, m.metric.recorded) + ", z = " + fmt(m.z) + ")";
    const std::string p = to_string(m.direction);
    if (std::find(patterns.begin(), patterns.end(), p) == patterns.end()) patterns.push_back(p);
  }
  s += g.loading_matches ? "; only in " + std::string(g.phase == "hold" ? "holds" : "unloading") +
                               ": the loading branch matches"
                         : "; the loading branch differs too";
  std::string tag;
  for (const std::string& p : patterns) tag += (tag.empty() ? "" : "; ") + p;
  return s + " [" + tag + "].";
}

// One sentence for a significant phase family, e.g. "relaxation hold across 0.1–0.3 mm/s (4
// groups, none significant on its own), F(t_c)/F(t0): relaxation too small, the model 96.3 %
// against 62.1 % (mean over the groups), pooled z = 5.2 (critical 2.6); only in holds".
std::string phase_family_finding(const LocateResult& result, const PhaseFamilyResult& f) {
  std::vector<double> rates;
  std::size_t alone = 0;
  const PhaseMetric* metric = nullptr;
  bool loading_matches = true;
  for (const std::size_t i : f.groups) {
    const PhaseGroupResult& g = result.phase_groups[i];
    rates.push_back(g.rate_mm_s);
    loading_matches = loading_matches && g.loading_matches;
    const PhaseMetricResult* m = metric_named(g, f.metric);
    if (!m) continue;
    metric = &m->metric;
    if (m->significant) ++alone;
  }
  std::sort(rates.begin(), rates.end());
  std::string s =
      f.protocol + " " + f.phase + " across " + fmt(rates.front()) +
      (stats::same_rate(rates.front(), rates.back()) ? std::string("")
                                                     : std::string("–") + fmt(rates.back())) +
      " mm/s (" + std::to_string(f.groups.size()) + " groups, " +
      (alone == 0 ? std::string("none") : std::to_string(alone)) + " significant on its own)";
  if (metric) {
    MetricSummary sim = metric->simulated, rec = metric->recorded;
    sim.mean = f.simulated_mean;
    rec.mean = f.recorded_mean;
    s += ", " + metric->label + ": " + to_string(f.direction) + ", the model " +
         metric_value(*metric, sim) + " against " + metric_value(*metric, rec) +
         " (mean over the groups)";
  }
  s += ", pooled z = " + fmt(f.z) + " (critical " + fmt(f.z_crit) + ")";
  s += loading_matches ? "; only in " + std::string(f.phase == "hold" ? "holds" : "unloading") +
                             ": the loading branches match"
                       : "; the loading branches differ too";
  return s + " [" + to_string(f.direction) + ", across rates].";
}

}  // namespace

std::vector<std::string> findings_in_words(const LocateResult& result) {
  std::vector<std::string> out;
  for (const FamilyResult& f : result.families) {
    if (f.pattern == Pattern::kNone) continue;
    std::vector<double> rates, ratios, quiet;
    double lo = 1.0, hi = 0.0;
    for (const std::size_t i : f.groups) {
      const GroupResult& g = result.groups[i];
      if (g.windows.empty()) {
        quiet.push_back(g.rate_mm_s);
        continue;
      }
      rates.push_back(g.rate_mm_s);
      double sum = 0.0;
      std::size_t n = 0;
      for (const Window& w : g.windows) {
        sum += w.mean_log_ratio * static_cast<double>(w.points);
        n += w.points;
        lo = std::min(lo, w.lo);
        hi = std::max(hi, w.hi);
      }
      ratios.push_back(std::exp(sum / static_cast<double>(n)));
    }
    std::string s = f.protocol + " " + f.phase + ": ";
    if (rates.empty()) {
      std::vector<double> all;
      for (const std::size_t i : f.groups) all.push_back(result.groups[i].rate_mm_s);
      s += std::string("across ") + fmt(all.front()) + std::string("–") + fmt(all.back()) +
           std::string(" mm/s (no single rate significant on its own) ") +
           softer_stiffer({std::exp(f.pooled_log_ratio.value_or(0.0))}) + " on average";
    } else {
      s += rates_text(rates) + std::string(" ") + softer_stiffer(ratios);
      switch (f.pattern) {
        case Pattern::kSmallStrainOnly:
          s += std::string(" at small strain only (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
          break;
        case Pattern::kLargeStrainOnly:
          s += std::string(" at large strain only (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
          break;
        case Pattern::kVariesWithStrain:
          s += std::string(" over strains ") + fmt(lo) + std::string("–") + fmt(hi) +
               ", by an amount that varies with strain";
          break;
        default:
          s += std::string(" at every strain (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
      }
    }
    if (f.pattern == Pattern::kGrowsAsRateFalls) s += ", more so as the rate falls";
    if (f.pattern == Pattern::kGrowsAsRateRises) s += ", more so as the rate rises";
    if (f.pattern == Pattern::kChangesSignWithRate) s += "; the difference changes sign with rate";
    if (f.slope_significant)
      s += std::string(" (slope of ln ratio on ln rate ") + fmt(*f.slope) + std::string(", z ") +
           fmt(*f.slope_z) + ")";
    if (f.pattern == Pattern::kSomeRatesOnly && !quiet.empty()) {
      s += "; not significant at";
      for (const double r : quiet) s += std::string(" ") + fmt(r);
      s += " mm/s";
    }
    out.push_back(s + std::string(" [") + to_string(f.pattern) + "].");
  }
  for (const PhaseGroupResult& g : result.phase_groups) {
    if (std::any_of(g.metrics.begin(), g.metrics.end(),
                    [](const PhaseMetricResult& m) { return m.significant; }))
      out.push_back(phase_finding(g, result.phase_options));
  }
  for (const PhaseFamilyResult& f : result.phase_families) {
    if (!f.significant) continue;
    out.push_back(phase_family_finding(result, f));
  }
  if (out.empty()) {
    out.push_back(
        std::string("No significant difference: at every compared rate, protocol and "
                    "strain") +
        (result.phase_tests > 0 ? " (and every hold and unloading metric compared)" : "") +
        " the model lies within the combined scatter of the ensembles and the "
        "recordings.");
  }
  return out;
}

Json report_json(const LocateResult& r, const ReportContext& c, const Diagnosis* d) {
  Json located = Json::array();
  for (const Located& l : r.located) {
    located.push_back({{"rate", opt(l.rate_mm_s)},
                       {"protocol", l.protocol},
                       {"phase", l.phase},
                       {"param_set_id", l.param_set_id},
                       {"window", {l.window_lo, l.window_hi}},
                       {"pattern", to_string(l.pattern)},
                       {"mean_ratio", l.mean_ratio},
                       {"max_abs_z", l.max_abs_z},
                       {"metric", l.metric.empty() ? Json(nullptr) : Json(l.metric)},
                       {"window_unit", l.window_unit},
                       {"only_in_phase", l.only_in_phase}});
  }
  Json phase_groups = Json::array();
  for (const PhaseGroupResult& g : r.phase_groups) {
    Json metrics = Json::array();
    for (const PhaseMetricResult& m : g.metrics) {
      const auto side = [](const MetricSummary& x) {
        return Json{{"n", x.n}, {"mean", x.n ? Json(x.mean) : Json()}, {"s", opt(x.s)}};
      };
      metrics.push_back({{"metric", m.metric.name},
                         {"label", m.metric.label},
                         {"unit", m.metric.unit},
                         {"scale", m.metric.log_scale ? "ln" : "linear"},
                         {"simulated", side(m.metric.simulated)},
                         {"recorded", side(m.metric.recorded)},
                         {"compared", m.compared},
                         {"not_compared", m.not_compared},
                         {"difference", m.compared ? Json(m.difference) : Json()},
                         {"se", m.compared ? Json(m.se) : Json()},
                         {"df", m.compared ? Json(m.df) : Json()},
                         {"z", m.compared ? Json(m.z) : Json()},
                         {"z_crit", m.compared ? Json(m.z_crit) : Json()},
                         {"recordings_scatter_only", m.recordings_scatter_only},
                         {"significant", m.significant},
                         {"pattern", to_string(m.direction)},
                         {"ratio", opt(m.ratio)}});
    }
    phase_groups.push_back({{"rate", g.rate_mm_s},
                            {"protocol", g.protocol},
                            {"phase", g.phase},
                            {"param_set_id", g.param_set_id},
                            {"target_strain", opt(g.target_strain)},
                            {"window", {g.window_lo, g.window_hi}},
                            {"window_unit", g.window_unit},
                            {"loading_matches", g.loading_matches},
                            {"metrics", metrics},
                            {"notes", g.notes}});
  }
  Json groups = Json::array();
  for (const GroupResult& g : r.groups) {
    Json windows = Json::array();
    for (const Window& w : g.windows) {
      windows.push_back({{"window", {w.lo, w.hi}},
                         {"points", w.points},
                         {"mean_ratio", std::exp(w.mean_log_ratio)},
                         {"max_abs_z", w.max_abs_z}});
    }
    Json z = Json::array(), strain = Json::array(), log_ratio = Json::array();
    for (const PointResidual& p : g.points) {
      strain.push_back(p.strain);
      log_ratio.push_back(p.log_ratio);
      z.push_back(p.z);
    }
    groups.push_back({{"rate", g.rate_mm_s},
                      {"protocol", g.protocol},
                      {"phase", g.phase},
                      {"param_set_id", g.param_set_id},
                      {"model_bead_size_mm", opt(g.sim_size_mm)},
                      {"n_sim", g.n_sim},
                      {"n_rec", g.n_rec},
                      {"recordings_scatter_only", g.recordings_scatter_only},
                      {"points", g.points.size()},
                      {"z_crit", opt(g.z_crit)},
                      {"mean_log_ratio", opt(g.mean_log_ratio)},
                      {"mean_se", opt(g.mean_se)},
                      {"max_abs_z", g.max_abs_z},
                      {"extent", to_string(g.extent)},
                      {"strain_difference_z", opt(g.strain_difference_z)},
                      {"windows", windows},
                      {"notes", g.notes},
                      {"strain", strain},
                      {"log_ratio", log_ratio},
                      {"z", z}});
  }
  Json families = Json::array();
  for (const FamilyResult& f : r.families) {
    Json rates = Json::array();
    for (const std::size_t i : f.groups) rates.push_back(r.groups[i].rate_mm_s);
    families.push_back({{"protocol", f.protocol},
                        {"phase", f.phase},
                        {"param_set_id", f.param_set_id},
                        {"rates", rates},
                        {"pattern", to_string(f.pattern)},
                        {"pooled_log_ratio", opt(f.pooled_log_ratio)},
                        {"pooled_z", opt(f.pooled_z)},
                        {"slope", opt(f.slope)},
                        {"slope_se", opt(f.slope_se)},
                        {"slope_z", opt(f.slope_z)},
                        {"heterogeneity_p", opt(f.heterogeneity_p)},
                        {"z_crit_across", f.z_crit_across}});
  }
  Json phase_families = Json::array();
  for (const PhaseFamilyResult& f : r.phase_families) {
    Json rates = Json::array();
    for (const std::size_t i : f.groups) rates.push_back(r.phase_groups[i].rate_mm_s);
    phase_families.push_back({{"protocol", f.protocol},
                              {"phase", f.phase},
                              {"metric", f.metric},
                              {"param_set_id", f.param_set_id},
                              {"rates", rates},
                              {"difference", f.difference},
                              {"se", f.se},
                              {"df", f.df},
                              {"z", f.z},
                              {"z_crit", f.z_crit},
                              {"significant", f.significant},
                              {"pattern", to_string(f.direction)},
                              {"ratio", opt(f.ratio)},
                              {"simulated_mean", f.simulated_mean},
                              {"recorded_mean", f.recorded_mean}});
  }
  Json not_compared = Json::array();
  for (const PhaseNote& n : c.not_compared) {
    not_compared.push_back(
        {{"protocol", n.protocol}, {"phase", n.phase}, {"rate", n.rate_mm_s}, {"note", n.note}});
  }
  const LocateOptions& o = r.options;
  const bool is_named = named(d);
  Json mechanism = !found(r, d) ? Json("none") : Json(nullptr);
  std::string naming = r.significant() ? kNaming : "not run: nothing was located";
  Json confidence = nullptr, tied = Json::array(), parameters = Json::array(),
       before = Json::array(), after = Json::array(), evidence = Json::array(), model = nullptr,
       name_rule = nullptr, verdict = nullptr;
  if (d) {
    const NameResult& n = d->name;
    naming = n.possible ? "screening level (orchestrator/diagnose/name.h): every candidate's "
                          "surrogate fitted on training cells, scored on held-out cells"
                        : "not named: " + n.reason;
    verdict = verdict_in_words(r, *d);
    if (n.possible) {
      if (found(r, d)) mechanism = mechanism_label(n);
      confidence = n.confidence;
      for (const Mechanism m : n.tied) tied.push_back(to_string(m));
      parameters = parameters_json(n.of(n.mechanism));
      before = rmsle_json(n.rmsle, false);
      after = rmsle_json(n.rmsle, true);
      for (const Evidence& e : n.evidence) {
        evidence.push_back({{"mechanism", to_string(e.mechanism)},
                            {"physics", candidate(e.mechanism).physics},
                            {"signature", candidate(e.mechanism).signature},
                            {"applicable", e.applicable},
                            {"not_applicable", e.not_applicable},
                            {"parameters", parameters_json(e)},
                            {"training_score", e.applicable ? Json(e.training_score) : Json()},
                            {"heldout_score", e.applicable ? Json(e.heldout_score) : Json()},
                            {"heldout_chi2", e.applicable ? Json(e.heldout_chi2) : Json()},
                            {"observations", e.heldout_observations},
                            {"penalty", e.applicable ? Json(e.penalty) : Json()},
                            {"delta", e.applicable ? Json(e.delta) : Json()},
                            {"weight", e.applicable ? Json(e.weight) : Json()}});
      }
      Json settings = Json::array();
      for (const ModelSetting& m : d->model) settings.push_back(to_json(m));
      model = {{"stored_in_database", false},
               {"why_not_stored",
                "the store has no parameter-set table (a parameter set is the hash of a job's "
                "resolved RUN.json, docs/database.md) and no migration adds one"},
               {"settings", settings}};
      name_rule = {
          {"param_set_id", d->param_set_id},
          {"holdout", to_string(n.options.holdout)},
          {"cells", n.cells},
          {"observations", n.observations},
          {"score",
           "held-out chi2 / n: per cell the mean z^2 of ln mean F_rec - ln mean F_hat "
           "(se^2 = cv_sim^2/n_sim + s_pool^2/n_cell) and, with n_sim >= 2, the squared "
           "z of the scatter test"},
          {"penalty", "k ln(n) / n (BIC-style, k fitted parameters, n held-out observations)"},
          {"delta", "chi2_none - chi2_c - k ln(n)"},
          {"margin", n.options.margin},
          {"tie", n.options.tie},
          {"weights", "exp(delta / 2), normalised over the applicable candidates"},
          {"window", {n.options.window_lo, n.options.window_hi}},
          {"rmsle_window", {n.options.rmsle_lo, n.options.rmsle_hi}},
          {"reference_diameter_mm", n.reference.diameter_mm},
          {"reference_age_days", opt(n.reference.age_days)},
          {"notes", n.notes}};
      for (const std::string& note : d->notes) name_rule["notes"].push_back(note);
    }
  }
  return {{"campaign", c.campaign},
          {"recordings", c.recordings},
          {"step", d ? "name" : "locate"},
          {"mechanism", mechanism},
          {"named", is_named},
          {"naming", naming},
          {"verdict", verdict},
          {"confidence", confidence},
          {"tied", tied},
          {"parameters", parameters},
          {"rmsle_before", before},
          {"rmsle_after", after},
          {"left_by_fit", d && d->name.possible ? left_json(d->name) : Json(nullptr)},
          {"after_source", "surrogate"},
          {"after_note", kAfterNote},
          {"verification", d && !d->verification.is_null() ? d->verification : Json(kVerification)},
          {"overlays", d && !d->overlays_figure.empty()
                           ? Json{{"figure", d->overlays_figure}, {"data", "overlays.json"}}
                           : Json(nullptr)},
          {"evidence", evidence},
          {"model", model},
          {"name_rule", name_rule},
          {"findings", findings_in_words(r)},
          {"located", located},
          {"groups", groups},
          {"families", families},
          {"phase_families", phase_families},
          {"phase_groups", phase_groups},
          {"not_compared", not_compared},
          {"rule",
           {{"residual", "ln F_sim - ln F_rec; z = r / sqrt(cv_sim^2/n_sim + cv_rec^2/n_rec)"},
            {"window", {o.window_lo, o.window_hi}},
            {"min_run", o.min_run},
            {"alpha", o.alpha},
            {"bonferroni_blocks", r.blocks},
            {"small_strain_limit", o.small_strain_limit},
            {"phase",
             "hold and unloading metrics per group: z = (mean_sim - mean_rec) / sqrt(s_sim^2/n_sim "
             "+ s_rec^2/n_rec), ln scale for times and areas; Student's t (Welch df) at 1 - alpha "
             "/ (2 x phase_tests); times only when both sides relax by min_drop"},
            {"phase_tests", r.phase_tests},
            {"min_drop", r.phase_options.min_drop}}}};
}

namespace {

std::string evidence_value(const Evidence& e, double x) { return e.applicable ? fmt(x) : "–"; }

// The Name / Model / Show sections, as terminal text (markdown = false) or Markdown.
void diagnosis_sections(std::ostringstream& out, const LocateResult& r, const Diagnosis& d,
                        bool markdown) {
  const NameResult& n = d.name;
  const std::string verdict = verdict_in_words(r, d);
  if (!n.possible) {
    out << (markdown ? "\n## Name\n\n" : "\n") << verdict << '\n';
    if (markdown && !d.overlays_figure.empty())
      out << "\n![The holds: F(t)/F(t0) of the recordings and the model](" << d.overlays_figure
          << ")\n";
    return;
  }
  if (markdown) {
    out << "\n## Name (screening level)\n\n"
        << verdict << "\n\nParameter set `" << d.param_set_id << "`, leave-one-"
        << to_string(n.options.holdout) << "-out, " << n.cells << " cells, " << n.observations
        << " held-out observations. Score: held-out χ²/n; penalty k ln(n)/n; Δ = χ²_none − χ² − "
           "k ln(n); named when Δ ≥ "
        << fmt(n.options.margin) << ", tied within " << fmt(n.options.tie)
        << "; weight ∝ exp(Δ/2).\n\n| candidate | parameters | training χ²/n | held-out χ²/n "
           "| penalty | Δ | weight |\n|---|---|---|---|---|---|---|\n";
  } else {
    out << "\nname (screening level): parameter set " << d.param_set_id << ", leave-one-"
        << to_string(n.options.holdout) << "-out, " << n.cells << " cells, " << n.observations
        << " held-out observations\n";
    out << "candidate        training  held-out  penalty     delta   weight  parameters\n";
  }
  for (const Evidence& e : n.evidence) {
    const std::string params = e.applicable ? parameters_text(e) : "n/a: " + e.not_applicable;
    if (markdown) {
      out << "| " << to_string(e.mechanism) << " | " << (params.empty() ? "–" : params) << " | "
          << evidence_value(e, e.training_score) << " | " << evidence_value(e, e.heldout_score)
          << " | " << evidence_value(e, e.penalty) << " | " << evidence_value(e, e.delta) << " | "
          << evidence_value(e, e.weight) << " |\n";
    } else {
      char line[160];
      std::snprintf(line, sizeof line, "%-15s %9s %9s %8s %9s %8s  ",
                    to_string(e.mechanism).c_str(), evidence_value(e, e.training_score).c_str(),
                    evidence_value(e, e.heldout_score).c_str(),
                    evidence_value(e, e.penalty).c_str(), evidence_value(e, e.delta).c_str(),
                    evidence_value(e, e.weight).c_str());
      out << line << params << '\n';
    }
  }
  for (const std::string& note : n.notes) out << (markdown ? "\n- " : "note: ") << note << '\n';
  for (const std::string& note : d.notes) out << (markdown ? "\n- " : "note: ") << note << '\n';
  if (!markdown) out << '\n' << verdict << '\n';

  out << (markdown ? "\n## Show: held-out RMSLE " : "\nheld-out RMSLE ") << fmt(n.options.rmsle_lo)
      << "–" << fmt(n.options.rmsle_hi) << " strain, before (baseline) and after ("
      << to_string(n.mechanism) << " surrogate; " << kAfterNote << ")\n";
  if (markdown) {
    const double middle = n.options.rmsle_middle();
    out << "\n| protocol | rate [mm/s] | batch | before (log ratio) | after (log ratio) | scatter "
           "floor (log ratio) | before (log1p) | after (log1p) | left at ε "
        << fmt(n.options.rmsle_lo) << "–" << fmt(middle) << " / " << fmt(middle) << "–"
        << fmt(n.options.rmsle_hi)
        << " (mean ln F_rec/F_after) |\n|---|---|---|---|---|---|---|---|---|\n";
  } else {
    out << "protocol    rate[mm/s]  batch     before  after   floor (log ratio)   before  after "
           "(log1p)\n";
  }
  auto cell = [](const std::optional<double>& x) { return x ? fmt(*x, 3) : std::string("–"); };
  for (const RmsleRow& row : n.rmsle) {
    if (markdown) {
      out << "| " << row.protocol << " | " << fmt(row.rate_mm_s, 4) << " | "
          << (row.batch.empty() ? "–" : row.batch) << " | " << cell(row.before_relative) << " | "
          << cell(row.after_relative) << " | " << cell(row.floor_relative) << " | "
          << cell(row.before_log1p) << " | " << cell(row.after_log1p) << " | " << cell(row.left_low)
          << " / " << cell(row.left_high) << " |\n";
    } else {
      char line[160];
      std::snprintf(line, sizeof line, "%-11s %10.4g  %-8s %7s %7s %7s             %7s %7s\n",
                    row.protocol.c_str(), row.rate_mm_s,
                    row.batch.empty() ? "-" : row.batch.c_str(), cell(row.before_relative).c_str(),
                    cell(row.after_relative).c_str(), cell(row.floor_relative).c_str(),
                    cell(row.before_log1p).c_str(), cell(row.after_log1p).c_str());
      out << line;
    }
  }
  if (const std::optional<Left> l = left_by_fit(n)) {
    std::string words = left_in_words(n, *l);
    words[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(words[0])));
    out << (markdown ? "\n" : "") << words << ".\n";
  }
  if (markdown && !d.overlays_figure.empty()) {
    out << "\n![Held-out cells (and holds): the recordings (mean and range), the model without "
           "a mechanism (mean ± s)"
        << (n.mechanism == Mechanism::kNone
                ? std::string()
                : " and the " + to_string(n.mechanism) + " surrogate's held-out prediction")
        << "](" << d.overlays_figure << ")\n";
  }
  out << (markdown ? "\n## Model\n\n"
                   : "\nmodel (in report.json; with --report, a verification campaign that "
                     "switches it on, below)\n");
  if (d.model.empty()) out << (markdown ? "Nothing to switch on (mechanism none).\n" : "  none\n");
  for (const ModelSetting& m : d.model) {
    out << (markdown ? "- **" : "  ") << to_string(m.mechanism) << (markdown ? "** (" : " (")
        << m.where << "): " << m.settings.dump();
    if (!m.run_fragment.is_null())
      out << (markdown ? "; RUN.json: `" : "; RUN.json: ") << m.run_fragment.dump()
          << (markdown ? "`" : "");
    out << '\n';
    for (const std::string& note : m.notes)
      out << (markdown ? "  - " : "    note: ") << note << '\n';
  }
  out << (markdown ? "\n**Verification:** " : "verification: ");
  if (d.verification.is_null()) {
    out << kVerification << ".\n";
    return;
  }
  out << d.verification.value("status", std::string()) << '\n';
  if (d.verification.contains("command")) {
    out << (markdown ? "\n    " : "  ") << d.verification.at("command").get<std::string>()
        << (markdown ? "\n\nor step by step, with the surrogate's values:\n\n"
                     : "\n  or step by step, with the surrogate's values:\n");
  }
  for (const Json& c : d.verification.value("commands", Json::array()))
    out << (markdown ? "    " : "  ") << c.get<std::string>() << '\n';
}

}  // namespace

namespace {

// The hold and unloading metrics, one row per metric, as terminal text or Markdown.
void phase_rows(std::ostringstream& out, const LocateResult& r, bool markdown) {
  if (r.phase_groups.empty()) return;
  if (markdown) {
    out << "\n## Hold and unloading\n\n| protocol | phase | rate [mm/s] | window | metric | model "
           "(n) | recordings (n) | z | z crit | result "
           "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  } else {
    out << "\nprotocol    phase      rate[mm/s]  metric                     model (n)        "
           "recordings (n)      z  z_crit  result\n";
  }
  for (const PhaseGroupResult& g : r.phase_groups) {
    const std::string window = fmt(g.window_lo) + "–" + fmt(g.window_hi) + " " + g.window_unit;
    for (const PhaseMetricResult& m : g.metrics) {
      const std::string sim = metric_value(m.metric, m.metric.simulated) + " (" +
                              std::to_string(m.metric.simulated.n) + ")";
      const std::string rec = metric_value(m.metric, m.metric.recorded) + " (" +
                              std::to_string(m.metric.recorded.n) + ")";
      const std::string result = !m.compared     ? "not compared: " + m.not_compared
                                 : m.significant ? to_string(m.direction)
                                                 : "within the scatter";
      if (markdown) {
        out << "| " << g.protocol << " | " << g.phase << " | " << fmt(g.rate_mm_s, 4) << " | "
            << window << " | " << m.metric.label << " | " << sim << " | " << rec << " | "
            << (m.compared ? fmt(m.z) : "–") << " | " << (m.compared ? fmt(m.z_crit) : "–") << " | "
            << result << " |\n";
      } else {
        char line[200];
        std::snprintf(line, sizeof line, "%-11s %-9s %10.4g  %-26s %-16s %-16s %6s  %6s  ",
                      g.protocol.c_str(), g.phase.c_str(), g.rate_mm_s, m.metric.label.c_str(),
                      sim.c_str(), rec.c_str(), m.compared ? fmt(m.z).c_str() : "-",
                      m.compared ? fmt(m.z_crit).c_str() : "-");
        out << line << result << '\n';
      }
    }
    for (const std::string& n : g.notes) {
      out << (markdown ? "\n- " : "    note: ") << g.protocol << " " << g.phase << " at "
          << fmt(g.rate_mm_s) << " mm/s: " << n << '\n';
    }
  }
}

}  // namespace

std::string report_text(const LocateResult& r, const ReportContext& c, const Diagnosis* d) {
  std::ostringstream out;
  out << "diagnose: campaign '" << c.campaign << "' against recordings '" << c.recordings
      << "'\n\n";
  out << "protocol    phase    rate[mm/s]  n_sim n_rec  points  z_crit  mean F_sim/F_rec  max|z|  "
         "significant windows\n";
  for (const GroupResult& g : r.groups) {
    char line[160];
    std::snprintf(line, sizeof line, "%-11s %-8s %10.4g  %5zu %5zu  %6zu  %6s  %16s  %6.3g  ",
                  g.protocol.c_str(), g.phase.c_str(), g.rate_mm_s, g.n_sim, g.n_rec,
                  g.points.size(), g.z_crit ? fmt(*g.z_crit).c_str() : "-",
                  g.mean_log_ratio ? fmt(std::exp(*g.mean_log_ratio)).c_str() : "-", g.max_abs_z);
    out << line;
    if (g.windows.empty()) out << "none";
    for (std::size_t k = 0; k < g.windows.size(); ++k) {
      out << (k ? ", " : "") << fmt(g.windows[k].lo) << "–" << fmt(g.windows[k].hi) << " (x"
          << fmt(std::exp(g.windows[k].mean_log_ratio)) << ")";
    }
    out << '\n';
    for (const std::string& n : g.notes) out << "    note: " << n << '\n';
  }
  phase_rows(out, r, false);
  out << "\n";
  for (const std::string& s : findings_in_words(r)) out << s << '\n';
  for (const PhaseNote& n : c.not_compared) {
    out << "not compared: " << n.protocol << " " << n.phase << " at " << fmt(n.rate_mm_s)
        << " mm/s: " << n.note << '\n';
  }
  if (d) diagnosis_sections(out, r, *d, false);
  if (!found(r, d)) {
    out << "\nmechanism: none — no significant missing physics\n";
  } else if (!d) {
    out << "\nmechanism: not named (" << kNaming << ")\n";
  } else {
    out << "\nmechanism: " << (d->name.possible ? mechanism_label(d->name) : "not named") << '\n';
  }
  out << "rule: |z| beyond Student's t at 1 - " << r.options.alpha << "/(2 x " << r.blocks
      << " blocks) over at least " << r.options.min_run << " consecutive grid points of "
      << r.options.window_lo << "–" << r.options.window_hi << " strain";
  if (r.phase_tests > 0)
    out << "; " << r.phase_tests << " hold and unloading metrics, each beyond Student's t at 1 - "
        << r.options.alpha << "/(2 x " << r.phase_tests << ")";
  out << " (docs/diagnose.md)\n";
  return out.str();
}

std::string report_markdown(const LocateResult& r, const ReportContext& c, const Diagnosis* d) {
  std::ostringstream out;
  out << "# Diagnosis\n\nCampaign `" << c.campaign << "` against recording set `" << c.recordings
      << "`.\n\n## Findings\n\n";
  for (const std::string& s : findings_in_words(r)) out << "- " << s << '\n';
  if (!found(r, d)) {
    out << "\n**Mechanism:** none — no significant missing physics.\n";
  } else if (!d) {
    out << "\n**Mechanism:** not named. " << kNaming << ".\n";
  } else {
    out << "\n**Mechanism:** ";
    if (d->name.possible) {
      out << '`' << mechanism_label(d->name) << '`';
    } else {
      out << "not named";
    }
    out << ".\n";
  }
  if (d) diagnosis_sections(out, r, *d, true);
  out << "\n## Per rate\n\n| protocol | phase | rate [mm/s] | model bead [mm] | n sim | n rec | "
         "points | z crit | mean F_sim/F_rec | max abs z | significant windows "
         "|\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const GroupResult& g : r.groups) {
    out << "| " << g.protocol << " | " << g.phase << " | " << fmt(g.rate_mm_s, 4) << " | "
        << (g.sim_size_mm ? fmt(*g.sim_size_mm, 3) : "–") << " | " << g.n_sim << " | " << g.n_rec
        << " | " << g.points.size() << " | " << (g.z_crit ? fmt(*g.z_crit) : "–") << " | "
        << (g.mean_log_ratio ? fmt(std::exp(*g.mean_log_ratio)) : "–") << " | " << fmt(g.max_abs_z)
        << " | ";
    if (g.windows.empty()) out << "none";
    for (std::size_t k = 0; k < g.windows.size(); ++k) {
      out << (k ? ", " : "") << fmt(g.windows[k].lo) << "–" << fmt(g.windows[k].hi) << " (×"
          << fmt(std::exp(g.windows[k].mean_log_ratio)) << ")";
    }
    out << " |\n";
  }
  phase_rows(out, r, true);
  bool notes = false;
  for (const GroupResult& g : r.groups) {
    for (const std::string& n : g.notes) {
      if (!notes) out << "\n## Notes\n\n";
      notes = true;
      out << "- " << g.protocol << " at " << fmt(g.rate_mm_s) << " mm/s: " << n << '\n';
    }
  }
  if (!c.not_compared.empty()) out << "\n## Not compared\n\n";
  for (const PhaseNote& n : c.not_compared) {
    out << "- " << n.protocol << " " << n.phase << " at " << fmt(n.rate_mm_s) << " mm/s: " << n.note
        << '\n';
  }
  out << "\n## Rule\n\nr = ln F_sim − ln F_rec per grid point, z = r / sqrt(cv_sim²/n_sim + "
         "cv_rec²/n_rec); a window is significant where |z| exceeds Student's t (Welch degrees of "
         "freedom) at 1 − "
      << r.options.alpha << "/(2 × " << r.blocks << ") over at least " << r.options.min_run
      << " consecutive grid points of the strain range " << r.options.window_lo << "–"
      << r.options.window_hi << " (docs/diagnose.md).\n";
  return out.str();
}

namespace {

// The mean, minimum and maximum over the tests of one side at each bin of a hold curve.
void side_summary(const std::vector<std::vector<std::optional<double>>>& tests, std::size_t k,
                  Json& point, const std::string& key) {
  double sum = 0.0, lo = 0.0, hi = 0.0;
  std::size_t n = 0;
  for (const auto& t : tests) {
    if (k >= t.size() || !t[k]) continue;
    lo = n == 0 ? *t[k] : std::min(lo, *t[k]);
    hi = n == 0 ? *t[k] : std::max(hi, *t[k]);
    sum += *t[k];
    ++n;
  }
  point[key] = n == 0 ? Json(nullptr) : Json(sum / static_cast<double>(n));
  point[key + "_min"] = n == 0 ? Json(nullptr) : Json(lo);
  point[key + "_max"] = n == 0 ? Json(nullptr) : Json(hi);
}

// A phase metric's comparison for an overlay's title: both sides' means and z; null when the
// group has no such metric.
Json metric_comparison(const PhaseGroupResult& g, const std::string& name) {
  const PhaseMetricResult* m = metric_named(g, name);
  if (m == nullptr) return nullptr;
  return {{"simulated", m->metric.simulated.mean},
          {"recorded", m->metric.recorded.mean},
          {"z", m->compared ? Json(m->z) : Json(nullptr)},
          {"significant", m->significant}};
}

Json hold_overlays(const LocateResult& r) {
  Json holds = Json::array();
  for (const PhaseGroupResult& g : r.phase_groups) {
    if (g.phase != "hold" || g.curves.x.empty()) continue;
    Json curve = Json::array();
    for (std::size_t k = 0; k < g.curves.x.size(); ++k) {
      Json point = {{"time_s", g.curves.x[k]}};
      side_summary(g.curves.simulated, k, point, "simulated");
      side_summary(g.curves.recorded, k, point, "recorded");
      curve.push_back(point);
    }
    const Json ratio = metric_comparison(g, "final_ratio");
    holds.push_back({{"protocol", g.protocol},
                     {"rate_mm_s", g.rate_mm_s},
                     {"strain", opt(g.target_strain)},
                     {"duration_s", g.window_hi},
                     {"n_sim", g.curves.simulated.size()},
                     {"n_rec", g.curves.recorded.size()},
                     {"final_ratio", ratio},
                     {"curve", curve}});
    if (g.sim_size_mm) holds.back()["model_bead_size_mm"] = *g.sim_size_mm;
  }
  return holds;
}

// The compared cycles' loops: F / F_peak over strain bins, both branches of both sides
// (mean, minimum and maximum over the tests), and the loss ratio's comparison.
Json cycle_overlays(const LocateResult& r) {
  Json cycles = Json::array();
  for (const PhaseGroupResult& g : r.phase_groups) {
    if (g.phase != "unloading" || g.curves.x.empty()) continue;
    Json curve = Json::array();
    for (std::size_t k = 0; k < g.curves.x.size(); ++k) {
      Json point = {{"strain", g.curves.x[k]}};
      side_summary(g.curves.simulated_loading, k, point, "simulated_loading");
      side_summary(g.curves.simulated, k, point, "simulated_unloading");
      side_summary(g.curves.recorded_loading, k, point, "recorded_loading");
      side_summary(g.curves.recorded, k, point, "recorded_unloading");
      curve.push_back(point);
    }
    const Json loss = metric_comparison(g, "loss_ratio");
    cycles.push_back({{"protocol", g.protocol},
                      {"rate_mm_s", g.rate_mm_s},
                      {"strain", opt(g.target_strain)},
                      {"n_sim", g.curves.simulated.size()},
                      {"n_rec", g.curves.recorded.size()},
                      {"loss_ratio", loss},
                      {"curve", curve}});
    if (g.sim_size_mm) cycles.back()["model_bead_size_mm"] = *g.sim_size_mm;
  }
  return cycles;
}

}  // namespace

Json overlays_json(const LocateResult& result, const ReportContext& context, const Diagnosis& d) {
  const NameResult& n = d.name;
  const Json holds = hold_overlays(result);
  const Json cycles = cycle_overlays(result);
  const bool cells_shown = n.possible && !n.rmsle.empty();
  if (!cells_shown && holds.empty() && cycles.empty()) return nullptr;
  Json tied = Json::array();
  for (const Mechanism m : n.tied) tied.push_back(to_string(m));
  Json cells = Json::array();
  for (const RmsleRow& row : n.rmsle) {
    Json curve = Json::array();
    for (const OverlayPoint& p : row.curve) {
      curve.push_back({{"strain", p.strain},
                       {"recorded_n", opt(p.recorded_n)},
                       {"recorded_min_n", opt(p.recorded_min_n)},
                       {"recorded_max_n", opt(p.recorded_max_n)},
                       {"before_n", opt(p.before_n)},
                       {"before_sd_n", opt(p.before_sd_n)},
                       {"after_n", opt(p.after_n)}});
    }
    Json cell = {{"protocol", row.protocol},
                 {"rate_mm_s", row.rate_mm_s},
                 {"replicates", row.replicates},
                 {"before_relative", opt(row.before_relative)},
                 {"after_relative", opt(row.after_relative)},
                 {"floor_relative", opt(row.floor_relative)},
                 {"curve", curve}};
    if (!row.batch.empty()) cell["batch"] = row.batch;
    if (row.diameter_mm > 0.0) cell["diameter_mm"] = row.diameter_mm;
    cells.push_back(cell);
  }
  return {{"campaign", context.campaign},
          {"recordings", context.recordings},
          {"mechanism", cells_shown ? Json(to_string(n.mechanism)) : Json(nullptr)},
          {"tied", tied},
          {"holdout", to_string(n.options.holdout)},
          {"after_source", "surrogate"},
          {"rmsle_window", {n.options.rmsle_lo, n.options.rmsle_hi}},
          {"force_unit", "N"},
          {"cells", cells},
          {"holds", holds},
          {"cycles", cycles}};
}

void write_report_file(const std::filesystem::path& dir, const std::string& name,
                       const std::string& text) {
  std::filesystem::create_directories(dir);
  const std::filesystem::path final_path = dir / name;
  const std::filesystem::path temp = dir / ("." + name + ".tmp." + std::to_string(::getpid()));
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + temp.string());
  }
  std::filesystem::rename(temp, final_path);
}

void write_report(const std::filesystem::path& dir, const LocateResult& result,
                  const ReportContext& context, const Diagnosis* diagnosis) {
  write_report_file(dir, "report.json", report_json(result, context, diagnosis).dump(2) + "\n");
  write_report_file(dir, "report.md", report_markdown(result, context, diagnosis));
}

}  // namespace tetragel::diagnose
