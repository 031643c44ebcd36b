#include "orchestrator/diagnose/name.h"

#include <nlopt.h>

#include <algorithm>
#include <boost/math/distributions/fisher_f.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "orchestrator/calibrate/objective.h"

namespace tetragel::diagnose {

std::string to_string(Mechanism mechanism) {
  switch (mechanism) {
    case Mechanism::kNone:
      return "none";
    case Mechanism::kDrainage:
      return "drainage";
    case Mechanism::kViscoelastic:
      return "viscoelastic";
    case Mechanism::kCompliance:
      return "compliance";
    case Mechanism::kPreCompression:
      return "pre_compression";
    case Mechanism::kAging:
      return "aging";
    case Mechanism::kSizeScatter:
      return "size_scatter";
  }
  return "none";
}

std::string to_string(Holdout holdout) {
  switch (holdout) {
    case Holdout::kRate:
      return "rate";
    case Holdout::kProtocol:
      return "protocol";
    case Holdout::kNone:
      return "none";
  }
  return "rate";
}

const std::vector<Candidate>& candidates() {
  // The rate-stiffening amplitude A of drainage and viscoelastic: A > 0, the baseline is the
  // slow (relaxed) limit and the recordings stiffen by up to 1 + A at fast rates; A < 0, the
  // baseline is the fast limit (a model calibrated at the fastest rate) and the recordings are
  // softer by up to |A| at slow rates.
  static const ParameterSpec kAmplitude{
      "A", "-", -0.8, 3.0, false, {-0.3, 0.3}, "rate-stiffening amplitude (fast / slow - 1)"};
  // Their relaxation on hold beyond what the loading's stiffening implies (name.h): on a bead
  // whose load the mechanism does not carry, it lets the packing rearrange on hold while the
  // loading hardly changes (the proof's paired runs: -5 ... +5 % on loading, 14-31 points off a
  // 5 s hold). Fitted only where the set has holds.
  static const ParameterSpec kHoldRelaxation{
      kHoldRelaxationParameter,
      "-",
      0.0,
      0.95,
      false,
      {0.0, 0.3},
      "fraction of the hold force relaxing with the same time after an instant loading, beyond "
      "the loading's stiffening"};
  static const std::vector<Candidate> kRegistry{
      {Mechanism::kNone, "nothing is missing: the model as it is", "-", {}},
      {Mechanism::kDrainage,
       "water drainage through the network (poroelasticity)",
       "stiffening with rate that saturates once the loading time eps d / v falls below the "
       "drainage time; t_d grows as d^2",
       {kAmplitude,
        {"t_d_ref",
         "s",
         1e-3,
         1e3,
         true,
         {0.1, 3.0},
         "drainage time at the set's mean diameter d_ref (t_d = t_d_ref (d / d_ref)^2)"},
        kHoldRelaxation}},
      {Mechanism::kViscoelastic,
       "viscoelastic network bonds (a Maxwell element beside the cohesion)",
       "stiffening with rate that saturates once the loading time eps d / v falls below tau; "
       "tau independent of the bead size",
       {kAmplitude, {"tau", "s", 1e-3, 1e3, true, {0.1, 3.0}, "relaxation time"}, kHoldRelaxation}},
      {Mechanism::kCompliance,
       "the testing machine's compliance (frame deflection counted as bead strain)",
       "recordings softer at large force, the same at every rate: eps_meas = eps + F / (k_c d)",
       {{"k_c", "N/m", 1e3, 1e7, true, {1e4, 1e5, 1e6}, "frame stiffness"}}},
      {Mechanism::kPreCompression,
       "a strain-origin offset (pre-compression by the approach, or the contact point)",
       "a shift of the strain axis: large at small strain (the Hertz onset), small at large "
       "strain, the same at every rate",
       {{"eps0",
         "-",
         -0.03,
         0.03,
         false,
         {-0.01, 0.0, 0.01},
         "strain already applied at the recordings' strain origin"}}},
      {Mechanism::kAging,
       "aging of the beads with storage time",
       "ln F shifted by beta (age - mean age): differences between batches of different age, "
       "at every rate and strain",
       {{"beta",
         "1/day",
         -0.02,
         0.02,
         false,
         {-0.002, 0.0, 0.002},
         "change of ln F per day of storage"}}},
      {Mechanism::kSizeScatter,
       "the spread of bead diameters (the simulated ensemble covers packing seeds only)",
       "replicate scatter beyond the simulation's, correlated with diameter: F ~ d^p at fixed "
       "strain",
       {{"p",
         "-",
         0.0,
         4.0,
         false,
         {0.5, 2.0},
         "exponent of the diameter at fixed strain (Hertz scaling: 2)"}}},
  };
  return kRegistry;
}

const Candidate& candidate(Mechanism mechanism) {
  for (const Candidate& c : candidates()) {
    if (c.mechanism == mechanism) return c;
  }
  throw std::logic_error("mechanism missing from the registry");
}

const Evidence& NameResult::of(Mechanism m) const {
  for (const Evidence& e : evidence) {
    if (e.mechanism == m) return e;
  }
  throw std::out_of_range("no evidence for " + to_string(m));
}

namespace {

constexpr double kMmToM = 1e-3;
// Observations beyond this z^2 carry no more information than "clearly wrong"; it keeps a
// candidate that cannot predict a cell (eps0 pushing the curve off the grid) finite.
constexpr double kUnpredictableCell = 1e4;
// The scatter test's z is taken no further than this (p-values beyond 1e-15 are roundoff).
constexpr double kMaxScatterZ = 8.0;
// Diameter ratio (largest / smallest cell mean) under which the set has "one bead size".
constexpr double kOneSizeRatio = 1.15;

double normal_quantile(double p) { return boost::math::quantile(boost::math::normal(), p); }

// Student's t with df degrees of freedom as the normal z of the same tail probability, at most
// +-kMaxScatterZ (the tests' observations are squared z's; a cap keeps one from drowning all).
double t_as_z(double t, double df) {
  const double p = std::clamp(boost::math::cdf(boost::math::students_t(df), t), 1e-15, 1.0 - 1e-15);
  return std::clamp(normal_quantile(p), -kMaxScatterZ, kMaxScatterZ);
}

// The weighted least-squares slope of y on x (weight w_k: point k stands for w_k observations
// at that x) and its standard error from the scatter about the line plus `extra_ss` (the sum of
// squares within the points, when each is a mean), on sum(w) - 2 degrees of freedom; se is 0 on
// an exact line.
struct Slope {
  double slope = 0.0, se = 0.0, df = 0.0;
};
Slope weighted_slope(const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<double>& w, double extra_ss = 0.0) {
  double sw = 0.0, mx = 0.0, my = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sw += w[k];
    mx += w[k] * x[k];
    my += w[k] * y[k];
  }
  mx /= sw;
  my /= sw;
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sxx += w[k] * (x[k] - mx) * (x[k] - mx);
    sxy += w[k] * (x[k] - mx) * (y[k] - my);
  }
  Slope out;
  out.slope = sxy / sxx;
  double ss = extra_ss;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double e = y[k] - my - out.slope * (x[k] - mx);
    ss += w[k] * e * e;
  }
  out.df = sw - 2.0;
  out.se = std::sqrt(ss / out.df / sxx);
  return out;
}

// Linear interpolation of ln F between grid points; nullopt off the grid or next to a gap.
std::optional<double> log_force_at(const std::vector<std::optional<double>>& log_f,
                                   const stats::StrainGrid& grid, double strain) {
  const double position = (strain - grid.start) / grid.step;
  if (position < 0.0) return std::nullopt;
  const auto i = static_cast<std::size_t>(std::floor(position));
  if (i >= log_f.size() || !log_f[i]) return std::nullopt;
  const double t = position - static_cast<double>(i);
  if (t < 1e-12) return log_f[i];
  if (i + 1 >= log_f.size() || !log_f[i + 1]) return std::nullopt;
  return *log_f[i] + t * (*log_f[i + 1] - *log_f[i]);
}

// The rate-stiffening factor with y = t_load / t_relax (0 at the onset of loading): A >= 0, the
// baseline is the relaxed limit (1); A < 0, the baseline is the fast limit and the relaxed one is
// 1 + A.
double rate_factor(double amplitude, double y) {
  return amplitude >= 0.0 ? 1.0 + amplitude / (1.0 + y) : 1.0 + amplitude * y / (1.0 + y);
}

double log_rate_factor(double amplitude, double y) { return std::log(rate_factor(amplitude, y)); }

// The relaxation time of drainage (t_d_ref (d / d_ref)^2) or viscoelastic bonds (tau) for a bead
// of diameter d.
double relaxation_time(Mechanism mechanism, const std::vector<double>& theta, double d,
                       const SetReference& ref) {
  const double t = theta.at(1);
  return mechanism == Mechanism::kDrainage ? t * ((d / ref.diameter_mm) * (d / ref.diameter_mm))
                                           : t;
}

}  // namespace

double predict_hold_log_shift(Mechanism mechanism, const std::vector<double>& theta, double strain,
                              double duration_s, const ReplicateContext& c,
                              const SetReference& ref) {
  if (mechanism != Mechanism::kDrainage && mechanism != Mechanism::kViscoelastic) return 0.0;
  const double d = c.diameter_mm > 0.0 ? c.diameter_mm : ref.diameter_mm;
  const double t_relax = relaxation_time(mechanism, theta, d, ref);
  const double amplitude = theta.at(0);
  const double y_loaded = strain * d / c.rate_mm_s / t_relax;
  const double loaded = rate_factor(amplitude, y_loaded);
  const double relaxed = amplitude >= 0.0 ? 1.0 : 1.0 + amplitude;
  const double decay = std::exp(-duration_s / t_relax);
  const double held = relaxed + (loaded - relaxed) * decay;
  // B is the share that would relax after an instant loading; loaded over t_L, the share still
  // unrelaxed at the hold's start is the rate factor's own 1 / (1 + t_L / t_relax).
  const double beyond = theta.size() > 2 ? theta[2] / (1.0 + y_loaded) : 0.0;
  return std::log(held / loaded) + std::log1p(-beyond * (1.0 - decay));
}

double maxwell_cycle_loss(double y) {
  if (!(y > 0.0)) return 0.0;
  if (y < 1e-3) return 4.0 * y / 3.0;      // the series' first term: no cancellation
  const double relaxed = -std::expm1(-y);  // 1 - e^-y
  return 2.0 * (2.0 * (y - relaxed) - relaxed * relaxed) / (y * y);
}

double predict_cycle_log_shift(Mechanism mechanism, const std::vector<double>& theta,
                               const CycleEvidence& cycle, double rate_mm_s,
                               const std::vector<ReplicateContext>& replicates,
                               const SetReference& ref) {
  if (replicates.empty()) return 0.0;
  const double n = static_cast<double>(replicates.size());
  switch (mechanism) {
    case Mechanism::kDrainage:
    case Mechanism::kViscoelastic: {
      if (!(cycle.sim_hysteresis_mj > 0.0)) return 0.0;
      double log_d = 0.0;
      for (const ReplicateContext& r : replicates)
        log_d += std::log(r.diameter_mm > 0.0 ? r.diameter_mm : ref.diameter_mm);
      const double d = std::exp(log_d / n);
      const double y = cycle.strain * d / rate_mm_s / relaxation_time(mechanism, theta, d, ref);
      const double added =
          std::abs(theta.at(0)) * maxwell_cycle_loss(y) * cycle.sim_loading_work_mj;
      return std::log1p(added / cycle.sim_hysteresis_mj);
    }
    case Mechanism::kAging: {
      if (!ref.age_days) return 0.0;
      double shift = 0.0;
      for (const ReplicateContext& r : replicates)
        shift += r.age_days ? theta.at(0) * (*r.age_days - *ref.age_days) : 0.0;
      return shift / n;
    }
    case Mechanism::kSizeScatter: {
      double shift = 0.0;
      for (const ReplicateContext& r : replicates) {
        const double d = r.diameter_mm > 0.0 ? r.diameter_mm : ref.diameter_mm;
        shift += (theta.at(0) + 1.0) * std::log(d / ref.diameter_mm);
      }
      return shift / n;
    }
    case Mechanism::kNone:
    case Mechanism::kCompliance:
    case Mechanism::kPreCompression:
      break;
  }
  return 0.0;
}

std::vector<std::optional<double>> predict_log_force(
    Mechanism mechanism, const std::vector<double>& theta,
    const std::vector<std::optional<double>>& log_baseline, const stats::StrainGrid& grid,
    const ReplicateContext& c, const SetReference& ref) {
  std::vector<std::optional<double>> out(log_baseline.size());
  const double d = c.diameter_mm > 0.0 ? c.diameter_mm : ref.diameter_mm;
  switch (mechanism) {
    case Mechanism::kNone:
      return log_baseline;
    case Mechanism::kDrainage:
    case Mechanism::kViscoelastic: {
      const double t_relax = relaxation_time(mechanism, theta, d, ref);
      for (std::size_t i = 0; i < out.size(); ++i) {
        if (!log_baseline[i]) continue;
        const double t_load = grid.strain(i) * d / c.rate_mm_s;  // mm / (mm/s)
        out[i] = *log_baseline[i] + log_rate_factor(theta.at(0), t_load / t_relax);
      }
      return out;
    }
    case Mechanism::kCompliance: {
      // The recorded strain includes the frame's deflection F / k_c over the diameter: the
      // recording at eps_meas is the baseline at the eps solving eps + F(eps) / (k_c d) = eps_meas.
      // Walk both axes at once (eps_meas(eps) increases with eps wherever F does).
      const double scale = 1.0 / (theta.at(0) * d * kMmToM);
      std::vector<double> measured, log_f;
      for (std::size_t i = 0; i < log_baseline.size(); ++i) {
        if (!log_baseline[i]) continue;
        const double e = grid.strain(i) + std::exp(*log_baseline[i]) * scale;
        if (!measured.empty() && e <= measured.back()) continue;
        measured.push_back(e);
        log_f.push_back(*log_baseline[i]);
      }
      std::size_t k = 0;
      for (std::size_t i = 0; i < out.size() && measured.size() >= 2; ++i) {
        const double e = grid.strain(i);
        if (e < measured.front()) continue;
        while (k + 2 < measured.size() && measured[k + 1] < e) ++k;
        if (e > measured[k + 1]) break;
        const double t = (e - measured[k]) / (measured[k + 1] - measured[k]);
        out[i] = log_f[k] + t * (log_f[k + 1] - log_f[k]);
      }
      return out;
    }
    case Mechanism::kPreCompression:
      for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = log_force_at(log_baseline, grid, grid.strain(i) + theta.at(0));
      return out;
    case Mechanism::kAging: {
      const double shift =
          c.age_days && ref.age_days ? theta.at(0) * (*c.age_days - *ref.age_days) : 0.0;
      for (std::size_t i = 0; i < out.size(); ++i) {
        if (log_baseline[i]) out[i] = *log_baseline[i] + shift;
      }
      return out;
    }
    case Mechanism::kSizeScatter: {
      const double shift = theta.at(0) * std::log(d / ref.diameter_mm);
      for (std::size_t i = 0; i < out.size(); ++i) {
        if (log_baseline[i]) out[i] = *log_baseline[i] + shift;
      }
      return out;
    }
  }
  return out;
}

namespace {

// Each side's variance of a phase test's ln metric pooled over the set's groups that have it,
// with the summed degrees of freedom (the groups' n - 1).
struct PooledScatter {
  double rec_var = 0.0, sim_var = 0.0, rec_df = 0.0, sim_df = 0.0;
};

// A group's hold or cycle evidence is scored when each side has two values for its variance.
template <class Evidence>
bool scored(const std::optional<Evidence>& e) {
  return e && e->n_rec >= 2 && e->n_sim >= 2 && e->rec_var + e->sim_var > 0.0;
}

// The scatter of a phase test's ln metric pooled over the set's groups, per side, as s_pool is
// for the loading points: three or four recordings give a variance of two or three degrees of
// freedom, whose Welch t is so heavy-tailed that four holds each 2-4 standard errors off (the
// proof's viscoelastic-f) weigh like noise.
template <class Evidence>
PooledScatter pooled_scatter(const std::vector<NameGroup>& groups,
                             std::optional<Evidence> NameGroup::*member) {
  double rec_ss = 0.0, sim_ss = 0.0;
  PooledScatter p;
  for (const NameGroup& group : groups) {
    const std::optional<Evidence>& e = group.*member;
    if (!scored(e)) continue;
    rec_ss += e->rec_var * static_cast<double>(e->n_rec - 1);
    sim_ss += e->sim_var * static_cast<double>(e->n_sim - 1);
    p.rec_df += static_cast<double>(e->n_rec - 1);
    p.sim_df += static_cast<double>(e->n_sim - 1);
  }
  if (p.rec_df > 0.0) p.rec_var = rec_ss / p.rec_df;
  if (p.sim_df > 0.0) p.sim_var = sim_ss / p.sim_df;
  return p;
}

// Welch's t of the sides' mean difference less a candidate's shift, each side's variance the
// pooled one, as a normal z (phase tests: holds, cycles).
double welch_z(double difference, const PooledScatter& p, std::size_t n_rec, std::size_t n_sim) {
  const double a = p.rec_var / static_cast<double>(n_rec);
  const double b = p.sim_var / static_cast<double>(n_sim);
  const double df = (a + b) * (a + b) / (a * a / p.rec_df + b * b / p.sim_df);
  return t_as_z(difference / std::sqrt(a + b), df);
}

// A cell: one protocol, rate and batch; what the score needs, computed once.
struct Cell {
  std::size_t group = 0;
  std::string protocol, batch;
  double rate_mm_s = 0.0;
  std::vector<std::optional<double>> log_baseline;
  std::vector<std::size_t> members;  // indices into the group's replicates
  std::vector<ReplicateContext> contexts;
  std::vector<std::vector<std::optional<double>>> log_rec;  // per member
  std::vector<std::size_t> points;                          // scored grid indices
  std::vector<double> rec_log_mean, se, sim_variance;       // per scored point
  std::size_t n_sim = 0;
  bool scatter = false;  // the scatter test applies (n_sim >= 2, n_cell >= 2)
  double mean_diameter_mm = 0.0;
  // The diameter-trend test applies: enough members whose measured diameters differ.
  bool diameter_trend = false;
  // The group's hold test, on the group's first cell that has scored points, and the group's
  // mean diameter (over every batch, as the hold's ratios are).
  const HoldEvidence* hold = nullptr;
  double hold_diameter_mm = 0.0;
  // Each side's variance of ln r pooled over every scored hold of the set, and its degrees of
  // freedom (the sum of the groups' n - 1): a hold of three recordings alone has two.
  PooledScatter hold_scatter;
  // The group's cycle test, the same way: on its first cell, with every member of the group (its
  // metrics are over all of them) and each side's variance pooled over the set's cycles.
  const CycleEvidence* cycle = nullptr;
  std::vector<ReplicateContext> cycle_contexts;
  PooledScatter cycle_scatter;
};

// The diameter-trend test: at least this many members, and a spread of ln d above this (sd).
constexpr std::size_t kTrendMembers = 4;
constexpr double kTrendLogDiameterSd = 0.03;

struct CellScore {
  double chi2 = 0.0;
  std::size_t observations = 0;
};

std::vector<Cell> make_cells(const std::vector<NameGroup>& groups, const SetReference& ref) {
  std::vector<Cell> cells;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const NameGroup& in = groups[g];
    std::map<std::string, std::vector<std::size_t>> by_batch;
    for (std::size_t i = 0; i < in.replicates.size(); ++i)
      by_batch[in.replicates[i].batch].push_back(i);
    for (const auto& [batch, members] : by_batch) {
      Cell c;
      c.group = g;
      c.protocol = in.protocol;
      c.batch = batch;
      c.rate_mm_s = in.rate_mm_s;
      c.members = members;
      c.log_baseline.resize(in.simulated.size());
      for (std::size_t i = 0; i < in.simulated.size(); ++i) {
        if (in.simulated[i] && in.simulated[i]->mean_n > 0.0)
          c.log_baseline[i] = std::log(in.simulated[i]->mean_n);
      }
      double log_d = 0.0;
      for (const std::size_t m : members) {
        const ReplicateCurve& r = in.replicates[m];
        c.contexts.push_back(
            {in.rate_mm_s, r.diameter_mm > 0.0 ? r.diameter_mm : ref.diameter_mm, r.age_days});
        log_d += std::log(c.contexts.back().diameter_mm);
        std::vector<std::optional<double>> l(in.simulated.size());
        for (std::size_t i = 0; i < l.size() && i < r.force_n.size(); ++i) {
          if (r.force_n[i] && *r.force_n[i] > 0.0) l[i] = std::log(*r.force_n[i]);
        }
        c.log_rec.push_back(std::move(l));
      }
      c.mean_diameter_mm = std::exp(log_d / static_cast<double>(members.size()));
      double sxx = 0.0;
      for (const ReplicateContext& x : c.contexts) {
        const double dx = std::log(x.diameter_mm / c.mean_diameter_mm);
        sxx += dx * dx;
      }
      c.diameter_trend =
          members.size() >= kTrendMembers &&
          sxx / static_cast<double>(members.size()) > kTrendLogDiameterSd * kTrendLogDiameterSd;
      cells.push_back(std::move(c));
    }
  }
  return cells;
}

// Where every member of the cell has a value: the mean ln F and the sum of squared deviations.
bool member_values(const Cell& c, std::size_t i, double& log_mean, double& ss) {
  double sum = 0.0, sum_log = 0.0;
  for (const auto& l : c.log_rec) {
    if (!l[i]) return false;
    sum += std::exp(*l[i]);
    sum_log += *l[i];
  }
  const double n = static_cast<double>(c.log_rec.size());
  log_mean = std::log(sum / n);
  ss = 0.0;
  for (const auto& l : c.log_rec) ss += (*l[i] - sum_log / n) * (*l[i] - sum_log / n);
  return true;
}

// The pooled within-cell scatter of ln F per grid point, then each cell's scored points.
void finish_cells(std::vector<Cell>& cells, const std::vector<NameGroup>& groups,
                  const NameOptions& o) {
  std::size_t points = 0;
  for (const Cell& c : cells) points = std::max(points, c.log_baseline.size());
  std::vector<double> ss(points, 0.0), df(points, 0.0);
  for (const Cell& c : cells) {
    if (c.log_rec.size() < 2) continue;
    for (std::size_t i = 0; i < c.log_baseline.size(); ++i) {
      double mean = 0.0, s = 0.0;
      if (!member_values(c, i, mean, s)) continue;
      ss[i] += s;
      df[i] += static_cast<double>(c.log_rec.size() - 1);
    }
  }
  for (Cell& c : cells) {
    const NameGroup& g = groups[c.group];
    std::size_t n_sim = 0;
    bool sim_scatter = true;
    for (std::size_t i = 0; i < c.log_baseline.size(); ++i) {
      const double strain = o.grid.strain(i);
      if (strain < o.window_lo - 1e-9 || strain > o.window_hi + 1e-9 || !c.log_baseline[i])
        continue;
      double log_mean = 0.0, s = 0.0;
      if (!member_values(c, i, log_mean, s)) continue;
      const PointStats& sim = *g.simulated[i];
      const bool has_sim = sim.n >= 2 && sim.cv;
      const double v_sim = has_sim ? *sim.cv * *sim.cv / static_cast<double>(sim.n) : 0.0;
      const double v_rec =
          df[i] > 0.0 ? ss[i] / df[i] / static_cast<double>(c.log_rec.size()) : 0.0;
      if (v_sim + v_rec <= 0.0) continue;
      c.points.push_back(i);
      c.rec_log_mean.push_back(log_mean);
      c.se.push_back(std::sqrt(v_sim + v_rec));
      c.sim_variance.push_back(has_sim ? *sim.cv * *sim.cv : 0.0);
      sim_scatter = sim_scatter && has_sim;
      n_sim = n_sim == 0 ? sim.n : std::min(n_sim, sim.n);
    }
    c.n_sim = n_sim;
    c.scatter = !c.points.empty() && sim_scatter && n_sim >= 2 && c.log_rec.size() >= 2;
  }
  cells.erase(
      std::remove_if(cells.begin(), cells.end(), [](const Cell& c) { return c.points.empty(); }),
      cells.end());
  // Each group's hold on its first surviving cell, each side's variance pooled over the set's.
  const PooledScatter hold_scatter = pooled_scatter(groups, &NameGroup::hold);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const std::optional<HoldEvidence>& h = groups[g].hold;
    if (!scored(h)) continue;
    double log_d = 0.0;
    std::size_t n = 0;
    Cell* first = nullptr;
    for (Cell& c : cells) {
      if (c.group != g) continue;
      if (!first) first = &c;
      for (const ReplicateContext& x : c.contexts) {
        log_d += std::log(x.diameter_mm);
        ++n;
      }
    }
    if (!first) continue;
    first->hold = &*h;
    first->hold_diameter_mm = std::exp(log_d / static_cast<double>(n));
    first->hold_scatter = hold_scatter;
  }
  // Each cyclic group's unloading, the same way.
  const PooledScatter cycle_scatter = pooled_scatter(groups, &NameGroup::cycle);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (!scored(groups[g].cycle)) continue;
    Cell* first = nullptr;
    std::vector<ReplicateContext> members;
    for (Cell& c : cells) {
      if (c.group != g) continue;
      if (!first) first = &c;
      members.insert(members.end(), c.contexts.begin(), c.contexts.end());
    }
    if (!first) continue;
    first->cycle = &*groups[g].cycle;
    first->cycle_contexts = std::move(members);
    first->cycle_scatter = cycle_scatter;
  }
}

// The diameter-trend test: the members' residuals u_r (ln F_rec - ln F_hat, averaged over the
// scored points) regressed on ln d_r; the slope's t (n - 2 degrees of freedom) as a normal z.
// A candidate that predicts how force goes with diameter leaves no trend; one that does not
// leaves the recordings' own F ~ d^p in its residuals. Each member's curve is mostly one factor
// (docs/diagnose.md), so a member is one observation of the regression.
double diameter_trend_z(const Cell& c, const std::vector<double>& u) {
  std::vector<double> log_d;
  for (std::size_t r = 0; r < u.size(); ++r) log_d.push_back(std::log(c.contexts[r].diameter_mm));
  const Slope b = weighted_slope(log_d, u, std::vector<double>(u.size(), 1.0));
  // An exact line: no trend unless the slope is more than roundoff.
  if (!(b.se > 0.0)) return std::abs(b.slope) < 1e-9 ? 0.0 : std::copysign(kMaxScatterZ, b.slope);
  return t_as_z(b.slope / b.se, b.df);
}

// The cell's observations under a candidate: the mean z^2 of its log residuals and, where they
// apply, the squared z of its scatter test and of its diameter-trend test. `stride` thins the
// points (the fit).
CellScore score_cell(const Cell& c, Mechanism m, const std::vector<double>& theta,
                     const NameOptions& o, const SetReference& ref, std::size_t stride) {
  std::vector<std::vector<std::optional<double>>> pred;
  pred.reserve(c.contexts.size());
  for (const ReplicateContext& ctx : c.contexts)
    pred.push_back(predict_log_force(m, theta, c.log_baseline, o.grid, ctx, ref));
  double sum_z2 = 0.0, residual_variance = 0.0, sim_variance = 0.0;
  std::size_t counted = 0, wanted = 0;
  const double n = static_cast<double>(c.contexts.size());
  std::vector<double> member_residual(c.contexts.size(), 0.0);
  for (std::size_t k = 0; k < c.points.size(); k += stride) {
    ++wanted;
    const std::size_t i = c.points[k];
    double sum = 0.0, sum_u = 0.0, sum_u2 = 0.0;
    bool all = true;
    for (std::size_t r = 0; r < pred.size() && all; ++r) {
      if (!pred[r][i]) {
        all = false;
        break;
      }
      sum += std::exp(*pred[r][i]);
      const double u = *c.log_rec[r][i] - *pred[r][i];
      sum_u += u;
      sum_u2 += u * u;
    }
    if (!all) continue;
    for (std::size_t r = 0; r < pred.size(); ++r)
      member_residual[r] += *c.log_rec[r][i] - *pred[r][i];
    const double z = (c.rec_log_mean[k] - std::log(sum / n)) / c.se[k];
    sum_z2 += z * z;
    ++counted;
    if (c.scatter) {
      residual_variance += (sum_u2 - sum_u * sum_u / n) / (n - 1.0);
      sim_variance += c.sim_variance[k];
    }
  }
  CellScore s;
  s.observations =
      1 + (c.scatter ? 1 : 0) + (c.diameter_trend ? 1 : 0) + (c.hold ? 1 : 0) + (c.cycle ? 1 : 0);
  // A cell the candidate cannot predict on most of its points scores as clearly wrong.
  if (counted == 0 || 2 * counted < wanted) {
    s.chi2 = kUnpredictableCell * static_cast<double>(s.observations);
    return s;
  }
  s.chi2 = sum_z2 / static_cast<double>(counted);
  if (c.scatter && sim_variance > 0.0) {
    const double ratio = std::max(0.0, residual_variance / sim_variance);
    const boost::math::fisher_f f(n - 1.0, static_cast<double>(c.n_sim - 1));
    const double p = std::clamp(boost::math::cdf(f, ratio), 1e-15, 1.0 - 1e-15);
    const double z = std::clamp(normal_quantile(p), -kMaxScatterZ, kMaxScatterZ);
    s.chi2 += z * z;
  }
  if (c.diameter_trend) {
    for (double& u : member_residual) u /= static_cast<double>(counted);
    const double z = diameter_trend_z(c, member_residual);
    s.chi2 += z * z;
  }
  if (c.hold) {
    // Welch's t of the two sides' mean ln ratio about the candidate's shift, each side's
    // variance pooled over the set's holds, as a normal z.
    const HoldEvidence& h = *c.hold;
    const ReplicateContext ctx{c.rate_mm_s, c.hold_diameter_mm, std::nullopt};
    const double shift = predict_hold_log_shift(m, theta, h.strain, h.duration_s, ctx, ref);
    const double z = welch_z(h.rec_mean - h.sim_mean - shift, c.hold_scatter, h.n_rec, h.n_sim);
    s.chi2 += z * z;
  }
  if (c.cycle) {
    // The cycle test: Welch's t of the sides' mean ln hysteresis about the candidate's shift,
    // as the hold test.
    const CycleEvidence& e = *c.cycle;
    const double shift = predict_cycle_log_shift(m, theta, e, c.rate_mm_s, c.cycle_contexts, ref);
    const double z = welch_z(e.rec_mean - e.sim_mean - shift, c.cycle_scatter, e.n_rec, e.n_sim);
    s.chi2 += z * z;
  }
  return s;
}

CellScore score_cells(const std::vector<const Cell*>& cells, Mechanism m,
                      const std::vector<double>& theta, const NameOptions& o,
                      const SetReference& ref, std::size_t stride) {
  CellScore total;
  for (const Cell* c : cells) {
    const CellScore s = score_cell(*c, m, theta, o, ref, stride);
    total.chi2 += s.chi2;
    total.observations += s.observations;
  }
  return total;
}

double from_unit(const ParameterSpec& p, double u) {
  u = std::clamp(u, 0.0, 1.0);
  if (p.log_scale) return std::exp(std::log(p.lo) + u * (std::log(p.hi) - std::log(p.lo)));
  return p.lo + u * (p.hi - p.lo);
}

double to_unit(const ParameterSpec& p, double x) {
  if (p.log_scale) return (std::log(x) - std::log(p.lo)) / (std::log(p.hi) - std::log(p.lo));
  return (x - p.lo) / (p.hi - p.lo);
}

struct FitProblem {
  const Candidate* candidate;
  const std::vector<const Cell*>* cells;
  const NameOptions* options;
  const SetReference* reference;
};

std::vector<double> physical(const Candidate& c, const double* u) {
  std::vector<double> theta(c.parameters.size());
  for (std::size_t k = 0; k < theta.size(); ++k) theta[k] = from_unit(c.parameters[k], u[k]);
  return theta;
}

double fit_objective(unsigned n, const double* u, double* gradient, void* data) {
  (void)n;
  (void)gradient;  // derivative-free (BOBYQA)
  const auto* p = static_cast<const FitProblem*>(data);
  return score_cells(*p->cells, p->candidate->mechanism, physical(*p->candidate, u), *p->options,
                     *p->reference, p->options->fit_stride)
      .chi2;
}

struct Fit {
  std::vector<double> theta;
  CellScore score;
};

// Weighted least squares within the prior box, from every start of the candidate's start grid;
// the best end point wins (ties: the first start), so the fit is deterministic.
Fit fit(const Candidate& c, const std::vector<const Cell*>& cells, const NameOptions& o,
        const SetReference& ref) {
  Fit best;
  if (c.parameters.empty()) {
    best.score = score_cells(cells, c.mechanism, {}, o, ref, o.fit_stride);
    return best;
  }
  const std::size_t k = c.parameters.size();
  std::vector<std::vector<double>> starts{{}};
  for (const ParameterSpec& p : c.parameters) {
    std::vector<std::vector<double>> next;
    for (const auto& s : starts) {
      for (const double x : p.starts) {
        auto t = s;
        t.push_back(to_unit(p, x));
        next.push_back(std::move(t));
      }
    }
    starts = std::move(next);
  }
  FitProblem problem{&c, &cells, &o, &ref};
  const std::vector<double> lo(k, 0.0), hi(k, 1.0), step(k, 0.1);
  double best_value = std::numeric_limits<double>::infinity();
  std::vector<double> best_u;
  for (std::vector<double> u : starts) {
    nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, static_cast<unsigned>(k));
    nlopt_set_lower_bounds(opt, lo.data());
    nlopt_set_upper_bounds(opt, hi.data());
    nlopt_set_min_objective(opt, fit_objective, &problem);
    nlopt_set_maxeval(opt, o.max_evaluations);
    nlopt_set_xtol_abs1(opt, 1e-4);
    nlopt_set_initial_step(opt, step.data());
    double value = std::numeric_limits<double>::infinity();
    const nlopt_result rc = nlopt_optimize(opt, u.data(), &value);
    nlopt_destroy(opt);
    if (rc < 0 && rc != NLOPT_ROUNDOFF_LIMITED) continue;
    // Re-evaluated rather than taken from the optimiser.
    value = fit_objective(static_cast<unsigned>(k), u.data(), nullptr, &problem);
    if (value < best_value) {
      best_value = value;
      best_u = u;
    }
  }
  if (best_u.empty()) best_u = starts.front();
  best.theta = physical(c, best_u.data());
  best.score = score_cells(cells, c.mechanism, best.theta, o, ref, o.fit_stride);
  return best;
}

using stats::same_rate;

// A candidate's held-out sum of z^2 over n observations: its score (the mean) and its
// parameter penalty k ln(n) / n.
void set_heldout(Evidence& e, double chi2, std::size_t observations) {
  const double n = static_cast<double>(observations);
  e.heldout_chi2 = chi2;
  e.heldout_observations = observations;
  e.heldout_score = chi2 / n;
  e.penalty = static_cast<double>(e.parameters.size()) * std::log(n) / n;
}

// The folds: which cells are held out in each.
std::vector<std::vector<bool>> folds(const std::vector<Cell>& cells, Holdout h) {
  std::vector<std::vector<bool>> out;
  if (h == Holdout::kNone) {
    out.emplace_back(cells.size(), true);
    return out;
  }
  if (h == Holdout::kRate) {
    std::vector<double> rates;
    for (const Cell& c : cells) {
      if (std::none_of(rates.begin(), rates.end(),
                       [&](double r) { return same_rate(r, c.rate_mm_s); }))
        rates.push_back(c.rate_mm_s);
    }
    std::sort(rates.begin(), rates.end());
    for (const double r : rates) {
      std::vector<bool> held(cells.size());
      for (std::size_t i = 0; i < cells.size(); ++i) held[i] = same_rate(cells[i].rate_mm_s, r);
      out.push_back(std::move(held));
    }
    return out;
  }
  std::vector<std::string> protocols;
  for (const Cell& c : cells) {
    if (std::find(protocols.begin(), protocols.end(), c.protocol) == protocols.end())
      protocols.push_back(c.protocol);
  }
  std::sort(protocols.begin(), protocols.end());
  for (const std::string& p : protocols) {
    std::vector<bool> held(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) held[i] = cells[i].protocol == p;
    out.push_back(std::move(held));
  }
  return out;
}

SetReference set_reference(const std::vector<NameGroup>& groups) {
  SetReference ref;
  double log_d = 0.0, age = 0.0;
  std::size_t nd = 0, na = 0;
  for (const NameGroup& g : groups) {
    for (const ReplicateCurve& r : g.replicates) {
      if (r.diameter_mm > 0.0) {
        log_d += std::log(r.diameter_mm);
        ++nd;
      }
      if (r.age_days) {
        age += *r.age_days;
        ++na;
      }
    }
  }
  ref.diameter_mm = nd > 0 ? std::exp(log_d / static_cast<double>(nd)) : 1.0;
  if (na > 0) ref.age_days = age / static_cast<double>(na);
  return ref;
}

// Why a candidate cannot be judged on this set (empty: it can).
std::string applicability(Mechanism m, const std::vector<NameGroup>& groups,
                          const std::vector<Cell>& cells) {
  if (m == Mechanism::kAging) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    std::size_t n = 0;
    for (const NameGroup& g : groups) {
      for (const ReplicateCurve& r : g.replicates) {
        if (!r.age_days) continue;
        lo = std::min(lo, *r.age_days);
        hi = std::max(hi, *r.age_days);
        ++n;
      }
    }
    if (n < 2 || hi - lo < 1.0) return "needs recordings of different storage ages (age_days)";
  }
  if (m == Mechanism::kSizeScatter) {
    if (std::none_of(cells.begin(), cells.end(), [](const Cell& c) { return c.scatter; }))
      return "needs the simulation's scatter (two or more realisations per rate) to compare the "
             "recordings' scatter with";
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (const Cell& c : cells) {
      for (const ReplicateContext& x : c.contexts) {
        lo = std::min(lo, x.diameter_mm);
        hi = std::max(hi, x.diameter_mm);
      }
    }
    if (!(hi > 1.01 * lo)) return "needs recordings of different diameters";
  }
  return "";
}

// The mean over a cell's replicates of the surrogate's force, where every replicate has a
// prediction; the recordings' mean where every replicate has a value; the baseline.
void cell_curves(const NameGroup& g, const std::vector<std::size_t>& members, Mechanism m,
                 const std::vector<double>& theta, const NameOptions& o, const SetReference& ref,
                 calibrate::Curve& predicted, calibrate::Curve& recorded,
                 calibrate::Curve& baseline) {
  const std::size_t n = g.simulated.size();
  std::vector<std::optional<double>> log_baseline(n);
  baseline.force_n.assign(n, std::nullopt);
  for (std::size_t i = 0; i < n; ++i) {
    if (g.simulated[i] && g.simulated[i]->mean_n > 0.0) {
      log_baseline[i] = std::log(g.simulated[i]->mean_n);
      baseline.force_n[i] = g.simulated[i]->mean_n;
    }
  }
  std::vector<double> sum_pred(n, 0.0), sum_rec(n, 0.0);
  std::vector<bool> has_pred(n, true), has_rec(n, true);
  for (const std::size_t k : members) {
    const ReplicateCurve& r = g.replicates[k];
    const ReplicateContext ctx{g.rate_mm_s, r.diameter_mm > 0.0 ? r.diameter_mm : ref.diameter_mm,
                               r.age_days};
    const auto pred = predict_log_force(m, theta, log_baseline, o.grid, ctx, ref);
    for (std::size_t i = 0; i < n; ++i) {
      if (pred[i]) {
        sum_pred[i] += std::exp(*pred[i]);
      } else {
        has_pred[i] = false;
      }
      if (i < r.force_n.size() && r.force_n[i]) {
        sum_rec[i] += *r.force_n[i];
      } else {
        has_rec[i] = false;
      }
    }
  }
  const double count = static_cast<double>(members.size());
  predicted.force_n.assign(n, std::nullopt);
  recorded.force_n.assign(n, std::nullopt);
  for (std::size_t i = 0; i < n && count > 0; ++i) {
    if (has_pred[i]) predicted.force_n[i] = sum_pred[i] / count;
    if (has_rec[i]) recorded.force_n[i] = sum_rec[i] / count;
  }
}

// One candidate's evidence: the per-fold fits scored on their held-out cells (kept in
// `fold_theta` for the before/after table) and the fit on every cell for its parameters.
Evidence evaluate(const Candidate& cand, const std::vector<NameGroup>& groups,
                  const std::vector<Cell>& cells, const std::vector<std::vector<bool>>& held,
                  const NameOptions& o, const SetReference& ref,
                  std::vector<std::vector<double>>& fold_theta) {
  Evidence e;
  e.mechanism = cand.mechanism;
  e.not_applicable = applicability(cand.mechanism, groups, cells);
  e.applicable = e.not_applicable.empty();
  if (!e.applicable) return e;
  CellScore heldout;
  double training = 0.0;
  for (const std::vector<bool>& fold : held) {
    std::vector<const Cell*> train, test;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (fold[i]) test.push_back(&cells[i]);
      if (!fold[i] || o.holdout == Holdout::kNone) train.push_back(&cells[i]);
    }
    const Fit f = fit(cand, train, o, ref);
    training += f.score.chi2 / static_cast<double>(std::max<std::size_t>(1, f.score.observations));
    const CellScore s = score_cells(test, cand.mechanism, f.theta, o, ref, 1);
    heldout.chi2 += s.chi2;
    heldout.observations += s.observations;
    fold_theta.push_back(f.theta);
  }
  std::vector<double> theta = fold_theta.front();  // in sample: the one fold is every cell
  if (o.holdout != Holdout::kNone) {
    std::vector<const Cell*> all;
    for (const Cell& c : cells) all.push_back(&c);
    theta = fit(cand, all, o, ref).theta;
  }
  for (std::size_t k = 0; k < cand.parameters.size(); ++k) {
    const ParameterSpec& p = cand.parameters[k];
    const double u = to_unit(p, theta[k]);
    e.parameters.push_back({p.name, p.unit, theta[k], p.lo, p.hi, u < 1e-3 || u > 1.0 - 1e-3});
  }
  e.training_score = training / static_cast<double>(held.size());
  set_heldout(e, heldout.chi2, heldout.observations);
  return e;
}

// The hold-time size test (name.h): the slope of the recordings' ln t50 on ln d over the
// relaxation groups, its standard error from every recording's scatter about the line (within
// the groups and between them), and its degrees of freedom.
struct HoldTimeTrend {
  Slope b;
  double d_lo_mm = 0.0, d_hi_mm = 0.0;
  std::size_t groups = 0, recordings = 0;
};

std::optional<HoldTimeTrend> hold_time_trend(const std::vector<NameGroup>& groups) {
  std::vector<double> x, y, n;
  double within = 0.0;
  std::size_t recordings = 0;
  for (const NameGroup& g : groups) {
    if (!g.hold || g.hold->n_rec_t50 < 2 || g.replicates.empty()) continue;
    double log_d = 0.0;
    for (const ReplicateCurve& r : g.replicates) {
      if (!(r.diameter_mm > 0.0)) return std::nullopt;
      log_d += std::log(r.diameter_mm);
    }
    x.push_back(log_d / static_cast<double>(g.replicates.size()));
    y.push_back(g.hold->rec_log_t50_mean);
    n.push_back(static_cast<double>(g.hold->n_rec_t50));
    within += g.hold->rec_log_t50_var * (n.back() - 1.0);
    recordings += g.hold->n_rec_t50;
  }
  if (x.size() < 2) return std::nullopt;
  HoldTimeTrend t;
  t.recordings = recordings;
  t.d_lo_mm = std::exp(*std::min_element(x.begin(), x.end()));
  t.d_hi_mm = std::exp(*std::max_element(x.begin(), x.end()));
  if (t.d_hi_mm < kOneSizeRatio * t.d_lo_mm) return std::nullopt;
  t.b = weighted_slope(x, y, n, within);
  if (t.b.df < 1.0 || !(t.b.se > 0.0)) return std::nullopt;
  t.groups = x.size();
  return t;
}

// Adds the hold-time size test to drainage's and viscoelastic bonds' held-out scores; a note.
std::optional<std::string> score_hold_times(NameResult& out, const std::vector<NameGroup>& groups) {
  const std::optional<HoldTimeTrend> t = hold_time_trend(groups);
  if (!t) return std::nullopt;
  std::ostringstream note;
  note << "hold-time size test: ln t50 of " << t->recordings << " recorded holds in " << t->groups
       << " relaxation groups (bead diameters " << t->d_lo_mm << "-" << t->d_hi_mm
       << " mm) grows as d^b, b = " << t->b.slope << " +- " << t->b.se
       << " (drainage predicts 2, viscoelastic bonds 0); z";
  for (Evidence& e : out.evidence) {
    if (!e.applicable ||
        (e.mechanism != Mechanism::kDrainage && e.mechanism != Mechanism::kViscoelastic))
      continue;
    const double predicted = e.mechanism == Mechanism::kDrainage ? 2.0 : 0.0;
    const double z = t_as_z((t->b.slope - predicted) / t->b.se, t->b.df);
    set_heldout(e, e.heldout_chi2 + z * z, e.heldout_observations + 1);
    note << " " << to_string(e.mechanism) << " " << z;
  }
  note << ", one observation each";
  return note.str();
}

// Every cell's mean diameter within kOneSizeRatio of the others'.
bool one_bead_size(const std::vector<Cell>& cells) {
  double d_lo = std::numeric_limits<double>::infinity(), d_hi = 0.0;
  for (const Cell& c : cells) {
    d_lo = std::min(d_lo, c.mean_diameter_mm);
    d_hi = std::max(d_hi, c.mean_diameter_mm);
  }
  return d_hi < kOneSizeRatio * d_lo;
}

// Evidence against "none", the Schwarz weights, the winner and its ties (the rule in name.h).
// `one_size`: every cell's mean diameter within kOneSizeRatio. Drainage and viscoelastic bonds
// then predict the same curves and holds up to the diameters' scatter about one size, so a gap
// between their scores says nothing about which it is (with a model far off, a few per cent of
// diameter scatter moves a chi2 of thousands by more than the tie): the other is tied with the
// winner whenever it clears the margin too. Across sizes only the size law tells them apart, and
// on a few beads of two sizes it is weak (the proof's drainage-c: a gap of 5.5 from a hold-time
// slope of 0.1 +- 1.1 and the loading of sizes 1.27 apart, the wrong one ahead): one is named
// alone only when it leads the other by the margin itself, the strong evidence asked of it
// against none.
void decide(NameResult& out, const NameOptions& o, bool one_size) {
  const double chi2_none = out.of(Mechanism::kNone).heldout_chi2;
  double top = 0.0;
  for (Evidence& e : out.evidence) {
    if (!e.applicable) continue;
    const double n = static_cast<double>(e.heldout_observations);
    e.delta = (chi2_none - e.heldout_chi2) - e.penalty * n;
    top = std::max(top, e.delta);
  }
  double total = 0.0;
  for (Evidence& e : out.evidence) {
    if (!e.applicable) continue;
    e.weight = std::exp(0.5 * (e.delta - top));
    total += e.weight;
  }
  const Evidence* best = nullptr;
  for (Evidence& e : out.evidence) {
    if (!e.applicable) continue;
    e.weight /= total;
    if (e.mechanism != Mechanism::kNone && (!best || e.delta > best->delta)) best = &e;
  }
  out.mechanism = Mechanism::kNone;
  out.confidence = out.of(Mechanism::kNone).weight;
  if (!best || best->delta < o.margin) return;
  out.mechanism = best->mechanism;
  out.confidence = best->weight;
  for (const Evidence& e : out.evidence) {
    if (!e.applicable || &e == best || e.mechanism == Mechanism::kNone) continue;
    const bool relaxation_pair =
        (one_size || best->delta - e.delta < o.margin) &&
        (best->mechanism == Mechanism::kDrainage || best->mechanism == Mechanism::kViscoelastic) &&
        (e.mechanism == Mechanism::kDrainage || e.mechanism == Mechanism::kViscoelastic);
    if (e.delta >= o.margin && (best->delta - e.delta < o.tie || relaxation_pair)) {
      out.tied.push_back(e.mechanism);
      out.confidence += e.weight;
    }
  }
}

// The before/after table: every held-out cell under its fold's fit of the winner.
// A held-out cell's curves over the scored window, for the report's overlays: the recordings'
// mean (as the RMSLE compares it) and range over the cell's members, the baseline's mean and
// standard deviation (its cv times the mean), and the shown candidate's prediction.
std::vector<OverlayPoint> overlay(const NameGroup& g, const std::vector<std::size_t>& members,
                                  const calibrate::Curve& predicted,
                                  const calibrate::Curve& recorded, const NameOptions& o) {
  std::vector<OverlayPoint> curve;
  for (std::size_t i = 0; i < g.simulated.size(); ++i) {
    const double strain = o.grid.strain(i);
    if (strain < o.window_lo - 1e-9 || strain > o.window_hi + 1e-9) continue;
    OverlayPoint p;
    p.strain = strain;
    p.recorded_n = recorded.force_n[i];
    for (const std::size_t k : members) {
      const ReplicateCurve& r = g.replicates[k];
      if (i >= r.force_n.size() || !r.force_n[i]) continue;
      const double f = *r.force_n[i];
      p.recorded_min_n = p.recorded_min_n ? std::min(*p.recorded_min_n, f) : f;
      p.recorded_max_n = p.recorded_max_n ? std::max(*p.recorded_max_n, f) : f;
    }
    if (g.simulated[i]) {
      p.before_n = g.simulated[i]->mean_n;
      if (g.simulated[i]->cv) p.before_sd_n = *g.simulated[i]->cv * g.simulated[i]->mean_n;
    }
    p.after_n = predicted.force_n[i];
    if (p.recorded_n || p.before_n || p.after_n) curve.push_back(p);
  }
  return curve;
}

std::vector<RmsleRow> before_after(const std::vector<NameGroup>& groups,
                                   const std::vector<Cell>& cells,
                                   const std::vector<std::vector<bool>>& held, Mechanism shown,
                                   const std::vector<std::vector<double>>& fold_theta,
                                   const NameOptions& o, const SetReference& ref) {
  std::vector<RmsleRow> rows;
  const recordings::StrainWindow window{o.rmsle_lo, o.rmsle_hi};
  for (std::size_t f = 0; f < held.size(); ++f) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (!held[f][i]) continue;
      const Cell& c = cells[i];
      const NameGroup& g = groups[c.group];
      calibrate::Curve predicted, recorded, baseline;
      cell_curves(g, c.members, shown, fold_theta[f], o, ref, predicted, recorded, baseline);
      stats::StrainGrid grid = o.grid;
      grid.points = g.simulated.size();
      const calibrate::Comparison before = calibrate::compare(baseline, recorded, grid, window);
      const calibrate::Comparison after = calibrate::compare(predicted, recorded, grid, window);
      double se2 = 0.0;
      std::size_t n = 0;
      for (std::size_t k = 0; k < c.points.size(); ++k) {
        const double strain = o.grid.strain(c.points[k]);
        if (strain < o.rmsle_lo - 1e-9 || strain > o.rmsle_hi + 1e-9) continue;
        se2 += c.se[k] * c.se[k];
        ++n;
      }
      std::optional<double> floor;
      if (n > 0) floor = std::sqrt(se2 / static_cast<double>(n));
      // The residual by halves of the window: a level, or a shape over strain.
      const double middle = o.rmsle_middle();
      double sum[2] = {0.0, 0.0};
      std::size_t count[2] = {0, 0};
      for (std::size_t i = 0; i < grid.points; ++i) {
        const double strain = grid.strain(i);
        if (strain < o.rmsle_lo - 1e-9 || strain > o.rmsle_hi + 1e-9) continue;
        const auto& p = predicted.force_n[i];
        const auto& r = recorded.force_n[i];
        if (!p || !r || *p <= 0.0 || *r <= 0.0) continue;
        const int half = strain < middle - 1e-9 ? 0 : 1;
        sum[half] += std::log(*r / *p);
        ++count[half];
      }
      const auto mean = [&](int half) -> std::optional<double> {
        if (count[half] == 0) return std::nullopt;
        return sum[half] / static_cast<double>(count[half]);
      };
      rows.push_back({c.protocol, c.rate_mm_s, c.batch, before.rmsle_log1p, before.rmsle_relative,
                      after.rmsle_log1p, after.rmsle_relative, floor, after.points,
                      c.mean_diameter_mm, mean(0), mean(1),
                      overlay(g, c.members, predicted, recorded, o), c.members.size()});
    }
  }
  std::sort(rows.begin(), rows.end(), [](const RmsleRow& a, const RmsleRow& b) {
    return std::tie(a.protocol, a.rate_mm_s, a.batch) < std::tie(b.protocol, b.rate_mm_s, b.batch);
  });
  return rows;
}

// What the set can and cannot tell apart.
std::vector<std::string> notes_on(const std::vector<Cell>& cells, const NameOptions& o) {
  std::vector<std::string> notes;
  if (one_bead_size(cells)) {
    notes.push_back(
        "one bead size (cell mean diameters within " +
        std::to_string(static_cast<int>(std::lround((kOneSizeRatio - 1.0) * 100))) +
        " %): drainage (t_d grows as d^2) and viscoelastic bonds (tau independent of d) predict "
        "the same curves and holds; bead batches of different diameters tell them "
        "apart");
  }
  if (std::none_of(cells.begin(), cells.end(), [](const Cell& c) { return c.scatter; })) {
    notes.push_back(
        "the simulation's scatter is unknown (one realisation per rate): no scatter test, and "
        "the residuals use the recordings' scatter only");
  }
  const std::size_t holds = static_cast<std::size_t>(
      std::count_if(cells.begin(), cells.end(), [](const Cell& c) { return c.hold != nullptr; }));
  if (holds > 0) {
    notes.push_back(std::to_string(holds) +
                    " hold(s) scored: ln F(t_c)/F(t0) against the model's, shifted by each "
                    "candidate's relaxation (drainage, viscoelastic); one observation per "
                    "relaxation group");
  }
  const std::size_t cycles = static_cast<std::size_t>(
      std::count_if(cells.begin(), cells.end(), [](const Cell& c) { return c.cycle != nullptr; }));
  if (cycles > 0) {
    notes.push_back(std::to_string(cycles) +
                    " cycle(s) scored: ln hysteresis against the model's, shifted by each "
                    "candidate's dissipation (drainage, viscoelastic: a standard linear solid's "
                    "arm; aging, size scatter: the force's scale); one observation per cyclic "
                    "group");
  }
  if (o.holdout == Holdout::kNone) {
    notes.push_back(
        "--holdout none: every score is in sample (the penalty is the only guard against "
        "over-fitting)");
  }
  return notes;
}

}  // namespace

NameResult name_mechanism(const std::vector<NameGroup>& groups, const NameOptions& o) {
  NameResult out;
  out.options = o;
  out.reference = set_reference(groups);
  std::vector<Cell> cells = make_cells(groups, out.reference);
  finish_cells(cells, groups, o);
  out.cells = cells.size();
  const std::vector<std::vector<bool>> held = folds(cells, o.holdout);
  if (cells.empty()) {
    out.reason = "no cell (protocol x rate x batch) has a scored point";
    return out;
  }
  if (o.holdout != Holdout::kNone && held.size() < 2) {
    out.reason = "leave-one-" + to_string(o.holdout) + "-out needs two or more " +
                 (o.holdout == Holdout::kRate ? "rates" : "protocols") +
                 " (this set has one); use --holdout " +
                 (o.holdout == Holdout::kRate ? "protocol or none" : "rate or none");
    return out;
  }
  out.possible = true;
  std::map<Mechanism, std::vector<std::vector<double>>> fold_theta;
  // Without holds the hold relaxation B has nothing to fit: the candidate goes without it.
  const bool holds = std::any_of(cells.begin(), cells.end(), [](const Cell& c) { return c.hold; });
  for (Candidate c : candidates()) {
    if (!holds) {
      c.parameters.erase(
          std::remove_if(c.parameters.begin(), c.parameters.end(),
                         [](const ParameterSpec& p) { return p.name == kHoldRelaxationParameter; }),
          c.parameters.end());
    }
    out.evidence.push_back(
        evaluate(c, groups, cells, held, o, out.reference, fold_theta[c.mechanism]));
  }
  out.observations = out.of(Mechanism::kNone).heldout_observations;
  const std::optional<std::string> hold_times = score_hold_times(out, groups);
  decide(out, o, one_bead_size(cells));
  out.rmsle =
      before_after(groups, cells, held, out.mechanism, fold_theta[out.mechanism], o, out.reference);
  out.notes = notes_on(cells, o);
  if (hold_times) out.notes.push_back(*hold_times);
  return out;
}

}  // namespace tetragel::diagnose
