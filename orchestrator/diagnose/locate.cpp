#include "orchestrator/diagnose/locate.h"

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

#include "orchestrator/stats/statistics.h"

namespace tetragel::diagnose {

std::string to_string(StrainExtent extent) {
  switch (extent) {
    case StrainExtent::kNone:
      return "none";
    case StrainExtent::kThroughout:
      return "throughout";
    case StrainExtent::kSmallStrain:
      return "small strain only";
    case StrainExtent::kLargeStrain:
      return "large strain only";
    case StrainExtent::kVaries:
      return "varies with strain";
  }
  return "none";
}

std::string to_string(Pattern pattern) {
  switch (pattern) {
    case Pattern::kNone:
      return "none";
    case Pattern::kUniformFactor:
      return "uniform factor";
    case Pattern::kGrowsAsRateFalls:
      return "grows as rate falls";
    case Pattern::kGrowsAsRateRises:
      return "grows as rate rises";
    case Pattern::kChangesSignWithRate:
      return "changes sign with rate";
    case Pattern::kSmallStrainOnly:
      return "only at small strain";
    case Pattern::kLargeStrainOnly:
      return "only at large strain";
    case Pattern::kVariesWithStrain:
      return "varies with strain";
    case Pattern::kSomeRatesOnly:
      return "at some rates only";
    case Pattern::kRelaxationTooSmall:
      return "relaxation too small";
    case Pattern::kRelaxationTooLarge:
      return "relaxation too large";
    case Pattern::kRelaxesTooFast:
      return "relaxes too fast";
    case Pattern::kRelaxesTooSlowly:
      return "relaxes too slowly";
    case Pattern::kHysteresisTooSmall:
      return "hysteresis too small";
    case Pattern::kHysteresisTooLarge:
      return "hysteresis too large";
    case Pattern::kResidualStrainTooSmall:
      return "residual strain too small";
    case Pattern::kResidualStrainTooLarge:
      return "residual strain too large";
  }
  return "none";
}

MetricSummary summarise(const std::vector<double>& values, bool log_scale) {
  std::vector<double> x;
  for (const double v : values) {
    if (!std::isfinite(v) || (log_scale && !(v > 0.0))) continue;
    x.push_back(log_scale ? std::log(v) : v);
  }
  MetricSummary m;
  m.n = x.size();
  if (x.empty()) return m;
  double sum = 0.0;
  for (const double v : x) sum += v;
  m.mean = sum / static_cast<double>(x.size());
  if (x.size() >= 2) {
    double ss = 0.0;
    for (const double v : x) ss += (v - m.mean) * (v - m.mean);
    m.s = std::sqrt(ss / static_cast<double>(x.size() - 1));
  }
  return m;
}

namespace {

double normal_quantile(double p) { return boost::math::quantile(boost::math::normal(), p); }

double t_quantile(double df, double p) {
  // Beyond ~1e6 degrees of freedom Student's t is the normal to many digits.
  if (df > 1e6) return normal_quantile(p);
  return boost::math::quantile(boost::math::students_t(df), p);
}

std::optional<double> variance_of_log_mean(const PointStats& p) {
  if (p.n < 2 || !p.cv) return std::nullopt;
  return *p.cv * *p.cv / static_cast<double>(p.n);
}

// The residuals of one group at the compared points, or notes on why there are none.
GroupResult residuals(const GroupInput& in, const LocateOptions& o) {
  GroupResult g;
  g.param_set_id = in.param_set_id;
  g.protocol = in.protocol;
  g.phase = in.phase;
  g.rate_mm_s = in.rate_mm_s;
  g.sim_size_mm = in.sim_size_mm;
  const std::size_t n = std::min(in.simulated.size(), in.recorded.size());
  std::size_t without_scatter = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double strain = o.grid_start + o.grid_step * static_cast<double>(i);
    if (strain < o.window_lo - 1e-9 || strain > o.window_hi + 1e-9) continue;
    const auto& s = in.simulated[i];
    const auto& r = in.recorded[i];
    if (!s || !r || s->mean_n <= 0.0 || r->mean_n <= 0.0) continue;
    g.n_sim = std::max(g.n_sim, s->n);
    g.n_rec = std::max(g.n_rec, r->n);
    const auto vs = variance_of_log_mean(*s), vr = variance_of_log_mean(*r);
    if (!vs && !vr) {
      ++without_scatter;
      continue;
    }
    if (!vs) g.recordings_scatter_only = true;
    const double a = vs.value_or(0.0), b = vr.value_or(0.0);
    // Welch-Satterthwaite degrees of freedom of the combined variance.
    double denominator = 0.0;
    if (vs) denominator += a * a / static_cast<double>(s->n - 1);
    if (vr) denominator += b * b / static_cast<double>(r->n - 1);
    PointResidual p;
    p.strain = strain;
    p.log_ratio = std::log(s->mean_n) - std::log(r->mean_n);
    p.se = std::sqrt(a + b);
    p.df = denominator > 0.0 ? (a + b) * (a + b) / denominator : 1e9;
    p.z = p.se > 0.0 ? p.log_ratio / p.se : 0.0;
    if (p.se > 0.0) g.points.push_back(p);
  }
  if (g.recordings_scatter_only) {
    g.notes.push_back(g.n_sim <= 1
                          ? "the simulation has one realisation: its scatter is unknown, z uses "
                            "the recordings' scatter only (the combined scatter is larger)"
                          : "the simulation's scatter is missing at some points: z uses the "
                            "recordings' scatter only there");
  }
  if (without_scatter > 0) {
    g.notes.push_back(std::to_string(without_scatter) +
                      " grid points have no scatter on either side (a single curve each) and "
                      "are not compared");
  }
  if (g.points.empty()) g.notes.push_back("no grid point of the window could be compared");
  return g;
}

void find_windows(GroupResult& g, double alpha, std::size_t blocks, const LocateOptions& o) {
  if (g.points.empty()) return;
  const double p = 1.0 - alpha / (2.0 * static_cast<double>(blocks));
  std::vector<double> crit(g.points.size());
  double sum_r = 0.0, sum_se = 0.0;
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    crit[i] = t_quantile(g.points[i].df, p);
    sum_r += g.points[i].log_ratio;
    sum_se += g.points[i].se;
    g.max_abs_z = std::max(g.max_abs_z, std::abs(g.points[i].z));
  }
  g.z_crit = *std::max_element(crit.begin(), crit.end());
  const double count = static_cast<double>(g.points.size());
  g.mean_log_ratio = sum_r / count;
  g.mean_se = sum_se / count;

  // Runs of consecutive grid points, each beyond its critical value, with one sign.
  std::vector<bool> in_window(g.points.size(), false);
  std::size_t start = 0;
  auto close_run = [&](std::size_t end) {  // [start, end)
    if (end - start < o.min_run) return;
    Window w;
    w.lo = g.points[start].strain;
    w.hi = g.points[end - 1].strain;
    w.points = end - start;
    for (std::size_t k = start; k < end; ++k) {
      w.mean_log_ratio += g.points[k].log_ratio;
      w.max_abs_z = std::max(w.max_abs_z, std::abs(g.points[k].z));
      in_window[k] = true;
    }
    w.mean_log_ratio /= static_cast<double>(w.points);
    g.windows.push_back(w);
  };
  auto significant = [&](std::size_t k) { return std::abs(g.points[k].z) > crit[k]; };
  bool open = false;
  for (std::size_t k = 0; k < g.points.size(); ++k) {
    const bool continues =
        open && significant(k) && (g.points[k].z > 0) == (g.points[k - 1].z > 0) &&
        std::abs(g.points[k].strain - g.points[k - 1].strain - o.grid_step) < 1e-6;
    if (continues) continue;
    if (open) close_run(k);
    open = significant(k);
    start = k;
  }
  if (open) close_run(g.points.size());
  if (g.windows.empty()) return;

  // Is the mismatch at small strain the same as at large strain? Conservative se per part (the
  // mean pointwise se), so "throughout" is the default unless the parts clearly differ.
  double ys = 0.0, ses = 0.0, yl = 0.0, sel = 0.0;
  std::size_t ns = 0, nl = 0;
  bool sig_small = false, sig_large = false;
  for (std::size_t k = 0; k < g.points.size(); ++k) {
    const bool small = g.points[k].strain <= o.small_strain_limit + 1e-9;
    (small ? ys : yl) += g.points[k].log_ratio;
    (small ? ses : sel) += g.points[k].se;
    ++(small ? ns : nl);
    if (in_window[k]) (small ? sig_small : sig_large) = true;
  }
  g.extent = StrainExtent::kThroughout;
  if (ns == 0 || nl == 0) return;
  ys /= static_cast<double>(ns);
  ses /= static_cast<double>(ns);
  yl /= static_cast<double>(nl);
  sel /= static_cast<double>(nl);
  g.strain_difference_z = (ys - yl) / std::sqrt(ses * ses + sel * sel);
  if (std::abs(*g.strain_difference_z) <= normal_quantile(1.0 - alpha / 2.0)) return;
  g.extent = sig_small && sig_large ? StrainExtent::kVaries
             : sig_small            ? StrainExtent::kSmallStrain
                                    : StrainExtent::kLargeStrain;
}

void across_rates(FamilyResult& f, const std::vector<GroupResult>& groups, double alpha,
                  std::size_t families) {
  f.z_crit_across = normal_quantile(1.0 - alpha / (4.0 * static_cast<double>(families)));
  std::vector<double> x, y, w;
  for (const std::size_t i : f.groups) {
    const GroupResult& g = groups[i];
    if (!g.mean_log_ratio || !g.mean_se || *g.mean_se <= 0.0 || g.rate_mm_s <= 0.0) continue;
    x.push_back(std::log(g.rate_mm_s));
    y.push_back(*g.mean_log_ratio);
    w.push_back(1.0 / (*g.mean_se * *g.mean_se));
  }
  const std::size_t k = y.size();
  if (k >= 2) {
    double sw = 0.0, swy = 0.0, swx = 0.0;
    for (std::size_t i = 0; i < k; ++i) {
      sw += w[i];
      swy += w[i] * y[i];
      swx += w[i] * x[i];
    }
    const double ybar = swy / sw, xbar = swx / sw;
    f.pooled_log_ratio = ybar;
    f.pooled_z = ybar * std::sqrt(sw);
    f.pooled_significant = std::abs(*f.pooled_z) > f.z_crit_across;
    double q = 0.0, sxx = 0.0, sxy = 0.0;
    for (std::size_t i = 0; i < k; ++i) {
      q += w[i] * (y[i] - ybar) * (y[i] - ybar);
      sxx += w[i] * (x[i] - xbar) * (x[i] - xbar);
      sxy += w[i] * (x[i] - xbar) * (y[i] - ybar);
    }
    f.heterogeneity_p = boost::math::cdf(
        boost::math::complement(boost::math::chi_squared(static_cast<double>(k - 1)), q));
    if (sxx > 0.0) {
      const double slope = sxy / sxx;
      // Over-dispersion: with three or more rates the residual scatter about the line may exceed
      // what the standard errors say; the slope's se is then inflated by it.
      double phi = 1.0;
      if (k >= 3) {
        double chi2 = 0.0;
        for (std::size_t i = 0; i < k; ++i) {
          const double e = y[i] - (ybar + slope * (x[i] - xbar));
          chi2 += w[i] * e * e;
        }
        phi = std::max(1.0, chi2 / static_cast<double>(k - 2));
      }
      f.slope = slope;
      f.slope_se = std::sqrt(phi / sxx);
      f.slope_z = slope / *f.slope_se;
      f.slope_significant = std::abs(*f.slope_z) > f.z_crit_across;
    }
  }

  std::vector<const GroupResult*> located;
  for (const std::size_t i : f.groups) {
    if (!groups[i].windows.empty()) located.push_back(&groups[i]);
  }
  if (located.empty() && !f.pooled_significant && !f.slope_significant) {
    f.pattern = Pattern::kNone;
    return;
  }
  if (f.slope_significant) {
    // Signs that count: per-rate means beyond twice their se (a rate that matches is neutral).
    bool positive = false, negative = false;
    for (std::size_t i = 0; i < k; ++i) {
      const double se = 1.0 / std::sqrt(w[i]);
      positive = positive || y[i] > 2.0 * se;
      negative = negative || y[i] < -2.0 * se;
    }
    if (positive && negative) {
      f.pattern = Pattern::kChangesSignWithRate;
    } else {
      const bool below = negative || (!positive && *f.pooled_log_ratio < 0.0);
      // |y| grows as ln(rate) falls when the slope has the opposite sign to y.
      f.pattern = (*f.slope > 0) == below ? Pattern::kGrowsAsRateFalls : Pattern::kGrowsAsRateRises;
    }
    return;
  }
  auto all_extent = [&](StrainExtent e) {
    return !located.empty() && std::all_of(located.begin(), located.end(),
                                           [e](const GroupResult* g) { return g->extent == e; });
  };
  if (all_extent(StrainExtent::kSmallStrain)) {
    f.pattern = Pattern::kSmallStrainOnly;
  } else if (all_extent(StrainExtent::kLargeStrain)) {
    f.pattern = Pattern::kLargeStrainOnly;
  } else if (std::any_of(located.begin(), located.end(), [](const GroupResult* g) {
               return g->extent != StrainExtent::kThroughout;
             })) {
    f.pattern = Pattern::kVariesWithStrain;
  } else {
    bool one_sign = true;
    for (const GroupResult* g : located) {
      for (const Window& w : g->windows) {
        one_sign = one_sign &&
                   (w.mean_log_ratio > 0) == (located.front()->windows.front().mean_log_ratio > 0);
      }
    }
    const bool homogeneous = !f.heterogeneity_p || *f.heterogeneity_p >= alpha;
    const bool every_rate = located.size() == k || k <= 1 || f.pooled_significant;
    f.pattern =
        one_sign && homogeneous && every_rate ? Pattern::kUniformFactor : Pattern::kSomeRatesOnly;
  }
}

// The statistics of one phase metric, without the critical value (it needs every group's count).
PhaseMetricResult compare_metric(const PhaseMetric& m, bool relaxes, const PhaseOptions& o) {
  PhaseMetricResult r;
  r.metric = m;
  const MetricSummary& s = m.simulated;
  const MetricSummary& c = m.recorded;
  if (s.n == 0 || c.n == 0) {
    r.not_compared = s.n == 0 ? "no simulated value" : "no recorded value";
    return r;
  }
  if (m.needs_relaxation && !relaxes) {
    std::ostringstream why;
    why << "a side relaxes by less than " << o.min_drop * 100.0
        << " % over the compared hold: its relaxation times are those of its noise";
    r.not_compared = why.str();
    return r;
  }
  const bool has_s = s.n >= 2 && s.s, has_c = c.n >= 2 && c.s;
  const double a = has_s ? *s.s * *s.s / static_cast<double>(s.n) : 0.0;
  const double b = has_c ? *c.s * *c.s / static_cast<double>(c.n) : 0.0;
  if (!(a + b > 0.0)) {
    r.not_compared = "no scatter on either side";
    return r;
  }
  double denominator = 0.0;
  if (has_s) denominator += a * a / static_cast<double>(s.n - 1);
  if (has_c) denominator += b * b / static_cast<double>(c.n - 1);
  r.compared = true;
  r.recordings_scatter_only = !has_s;
  r.difference = s.mean - c.mean;
  r.se = std::sqrt(a + b);
  r.df = denominator > 0.0 ? (a + b) * (a + b) / denominator : 1e9;
  r.z = r.difference / r.se;
  if (m.log_scale) {
    r.ratio = std::exp(r.difference);
  } else if (c.mean != 0.0) {
    r.ratio = s.mean / c.mean;
  }
  return r;
}

// Whether both sides relax over the compared hold: the mean F(t_c)/F(t0) of each is at most
// 1 - min_drop. Without a final ratio the times are compared as they are.
bool both_relax(const PhaseGroupInput& g, const PhaseOptions& o) {
  for (const PhaseMetric& m : g.metrics) {
    if (m.name != "final_ratio") continue;
    return m.simulated.n > 0 && m.recorded.n > 0 && m.simulated.mean <= 1.0 - o.min_drop &&
           m.recorded.mean <= 1.0 - o.min_drop;
  }
  return true;
}

// The phase families (locate.h, PhaseFamilyResult): every metric compared in two or more groups
// of one parameter set, protocol and phase, pooled; a significant family is located across its
// rates (rate nullopt), "only in holds" when every group's loading branch matches.
void pool_phase_families(LocateResult& out) {
  std::map<std::tuple<std::string, std::string, std::string, std::string>, PhaseFamilyResult> of;
  for (std::size_t i = 0; i < out.phase_groups.size(); ++i) {
    const PhaseGroupResult& g = out.phase_groups[i];
    for (const PhaseMetricResult& m : g.metrics) {
      if (!m.compared || !(m.se > 0.0)) continue;
      PhaseFamilyResult& f = of[{g.param_set_id, g.protocol, g.phase, m.metric.name}];
      f.param_set_id = g.param_set_id;
      f.protocol = g.protocol;
      f.phase = g.phase;
      f.metric = m.metric.name;
      f.groups.push_back(i);
    }
  }
  std::vector<PhaseFamilyResult> families;
  for (auto& [key, f] : of) {
    if (f.groups.size() >= 2) families.push_back(std::move(f));
  }
  if (families.empty()) return;
  const double p = 1.0 - out.options.alpha / (2.0 * static_cast<double>(families.size()));
  for (PhaseFamilyResult& f : families) {
    const PhaseMetric* metric = nullptr;
    std::vector<const PhaseMetricResult*> members;
    for (const std::size_t i : f.groups) {
      for (const PhaseMetricResult& m : out.phase_groups[i].metrics) {
        if (m.metric.name == f.metric) members.push_back(&m);
      }
    }
    // Equal weights: weights 1 / se_g^2 estimated from 3-4 replicates per side favour the
    // groups whose scatter came out small and make the test anti-conservative (8 % false alarms
    // at alpha 5 % in diagnose_phases_test); the plain mean of the differences is not.
    const double k = static_cast<double>(members.size());
    double variance = 0.0, denominator = 0.0, sum = 0.0, sim = 0.0, rec = 0.0;
    for (const PhaseMetricResult* m : members) {
      const double v = m->se * m->se / (k * k);
      sum += m->difference;
      sim += m->metric.simulated.mean;
      rec += m->metric.recorded.mean;
      variance += v;
      denominator += v * v / m->df;
      metric = &m->metric;
    }
    f.difference = sum / k;
    f.simulated_mean = sim / k;
    f.recorded_mean = rec / k;
    f.se = std::sqrt(variance);
    f.df = denominator > 0.0 ? variance * variance / denominator : 1e9;
    f.z = f.difference / f.se;
    f.z_crit = t_quantile(f.df, p);
    f.significant = std::abs(f.z) > f.z_crit;
    f.direction = f.difference > 0.0 ? metric->sim_higher : metric->sim_lower;
    if (metric->log_scale) {
      f.ratio = std::exp(f.difference);
    } else if (rec != 0.0) {
      f.ratio = sim / rec;
    }
    if (!f.significant) continue;
    Located l;
    l.param_set_id = f.param_set_id;
    l.protocol = f.protocol;
    l.phase = f.phase;
    l.window_lo = out.phase_groups[f.groups.front()].window_lo;
    l.window_hi = out.phase_groups[f.groups.front()].window_hi;
    l.only_in_phase = true;
    for (const std::size_t i : f.groups) {
      const PhaseGroupResult& g = out.phase_groups[i];
      l.window_lo = std::min(l.window_lo, g.window_lo);
      l.window_hi = std::max(l.window_hi, g.window_hi);
      l.window_unit = g.window_unit;
      l.only_in_phase = l.only_in_phase && g.loading_matches;
    }
    l.pattern = f.direction;
    l.mean_ratio = f.ratio.value_or(std::nan(""));
    l.max_abs_z = std::abs(f.z);
    l.metric = f.metric;
    out.located.push_back(l);
  }
  out.phase_families = std::move(families);
}

void compare_phases(LocateResult& out, const std::vector<PhaseGroupInput>& phases) {
  const PhaseOptions& o = out.phase_options;
  for (const PhaseGroupInput& in : phases) {
    PhaseGroupResult g;
    g.param_set_id = in.param_set_id;
    g.protocol = in.protocol;
    g.phase = in.phase;
    g.rate_mm_s = in.rate_mm_s;
    g.target_strain = in.target_strain;
    g.window_lo = in.window_lo;
    g.window_hi = in.window_hi;
    g.window_unit = in.window_unit;
    g.notes = in.notes;
    g.curves = in.curves;
    g.sim_size_mm = in.sim_size_mm;
    const bool relaxes = both_relax(in, o);
    for (const PhaseMetric& m : in.metrics) {
      g.metrics.push_back(compare_metric(m, relaxes, o));
      if (g.metrics.back().compared) ++out.phase_tests;
    }
    // Does the loading branch of the same parameter set, protocol and rate match?
    for (const GroupResult& l : out.groups) {
      if (l.param_set_id == in.param_set_id && l.protocol == in.protocol &&
          stats::same_rate(l.rate_mm_s, in.rate_mm_s) && !l.windows.empty())
        g.loading_matches = false;
    }
    for (const FamilyResult& f : out.families) {
      if (f.param_set_id == in.param_set_id && f.protocol == in.protocol &&
          (f.pooled_significant || f.slope_significant))
        g.loading_matches = false;
    }
    out.phase_groups.push_back(std::move(g));
  }
  const double p = 1.0 - out.options.alpha /
                             (2.0 * static_cast<double>(std::max<std::size_t>(1, out.phase_tests)));
  for (PhaseGroupResult& g : out.phase_groups) {
    for (PhaseMetricResult& m : g.metrics) {
      if (!m.compared) continue;
      m.z_crit = t_quantile(m.df, p);
      m.significant = std::abs(m.z) > m.z_crit;
      if (!m.significant) continue;
      m.direction = m.difference > 0.0 ? m.metric.sim_higher : m.metric.sim_lower;
      Located l;
      l.rate_mm_s = g.rate_mm_s;
      l.param_set_id = g.param_set_id;
      l.protocol = g.protocol;
      l.phase = g.phase;
      l.window_lo = g.window_lo;
      l.window_hi = g.window_hi;
      l.window_unit = g.window_unit;
      l.pattern = m.direction;
      l.mean_ratio = m.ratio.value_or(std::nan(""));
      l.max_abs_z = std::abs(m.z);
      l.metric = m.metric.name;
      l.only_in_phase = g.loading_matches;
      out.located.push_back(l);
    }
  }
  pool_phase_families(out);
}

}  // namespace

LocateResult locate(const std::vector<GroupInput>& inputs, const LocateOptions& options) {
  return locate(inputs, {}, options, {});
}

LocateResult locate(const std::vector<GroupInput>& inputs,
                    const std::vector<PhaseGroupInput>& phases, const LocateOptions& options,
                    const PhaseOptions& phase_options) {
  LocateResult out;
  out.options = options;
  out.phase_options = phase_options;
  for (const GroupInput& in : inputs) out.groups.push_back(residuals(in, options));
  for (const GroupResult& g : out.groups) {
    if (!g.points.empty())
      out.blocks += std::max<std::size_t>(1, g.points.size() / options.min_run);
  }
  for (GroupResult& g : out.groups)
    find_windows(g, options.alpha, std::max<std::size_t>(1, out.blocks), options);

  std::map<std::tuple<std::string, std::string, std::string>, std::size_t> family_of;
  for (std::size_t i = 0; i < out.groups.size(); ++i) {
    const GroupResult& g = out.groups[i];
    const auto key = std::make_tuple(g.param_set_id, g.protocol, g.phase);
    auto [it, fresh] = family_of.emplace(key, out.families.size());
    if (fresh) {
      FamilyResult f;
      f.param_set_id = g.param_set_id;
      f.protocol = g.protocol;
      f.phase = g.phase;
      out.families.push_back(f);
    }
    out.families[it->second].groups.push_back(i);
  }
  for (FamilyResult& f : out.families) {
    std::sort(f.groups.begin(), f.groups.end(), [&](std::size_t a, std::size_t b) {
      return out.groups[a].rate_mm_s < out.groups[b].rate_mm_s;
    });
    across_rates(f, out.groups, options.alpha, out.families.size());
    double lo = options.window_hi, hi = options.window_lo;
    for (const std::size_t i : f.groups) {
      const GroupResult& g = out.groups[i];
      if (!g.points.empty()) {
        lo = std::min(lo, g.points.front().strain);
        hi = std::max(hi, g.points.back().strain);
      }
      for (const Window& w : g.windows) {
        out.located.push_back({g.rate_mm_s, g.param_set_id, g.protocol, g.phase, w.lo, w.hi,
                               f.pattern, std::exp(w.mean_log_ratio), w.max_abs_z, "", "strain",
                               false});
      }
    }
    if (f.pooled_significant || f.slope_significant) {
      double z = 0.0;
      if (f.pooled_significant) z = std::abs(*f.pooled_z);
      if (f.slope_significant) z = std::max(z, std::abs(*f.slope_z));
      out.located.push_back({std::nullopt, f.param_set_id, f.protocol, f.phase, lo, hi, f.pattern,
                             std::exp(*f.pooled_log_ratio), z, "", "strain", false});
    }
  }
  compare_phases(out, phases);
  return out;
}

std::optional<std::string> unscored_residual_strain(const LocateResult& result) {
  std::size_t cycles = 0, significant = 0, larger = 0;
  double sim = 0.0, rec = 0.0, lo = 0.0, hi = 0.0;
  for (const PhaseGroupResult& g : result.phase_groups) {
    if (g.phase != "unloading") continue;
    for (const PhaseMetricResult& m : g.metrics) {
      if (m.metric.name != "residual_strain" || !m.compared) continue;
      ++cycles;
      if (!m.significant) continue;
      if (significant == 0) lo = hi = g.rate_mm_s;
      lo = std::min(lo, g.rate_mm_s);
      hi = std::max(hi, g.rate_mm_s);
      ++significant;
      larger += m.metric.simulated.mean > m.metric.recorded.mean;
      sim += m.metric.simulated.mean;
      rec += m.metric.recorded.mean;
    }
  }
  if (significant == 0) return std::nullopt;
  const double n = static_cast<double>(significant);
  std::ostringstream s;
  s.precision(3);
  s << "not scored by Name: the residual strain after a cycle differs at " << significant << " of "
    << cycles << " compared cycles (" << lo;
  if (hi > lo) s << "–" << hi;
  s << " mm/s), the model " << sim / n << " against the recordings' " << rec / n << " (mean); ";
  if (larger == significant) {
    s << "the model keeps more of its compression than the beads (it is more plastic)";
  } else if (larger == 0) {
    s << "the model recovers more of its compression than the beads";
  } else {
    s << "in both directions";
  }
  s << ". Name scores cycles by their hysteresis, and no candidate predicts the set, so the "
       "winner's fit cannot take this up: it points at the network's plasticity (the bonds' "
       "breaking, cohesion s_max) or at how the recordings' unloading was made";
  return s.str();
}

}  // namespace tetragel::diagnose
