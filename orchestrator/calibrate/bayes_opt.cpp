// First, before any Eigen header: silences a GCC false positive (eigen.h).
#include "orchestrator/calibrate/eigen.h"
// clang-format off
#include "orchestrator/calibrate/bayes_opt.h"
// clang-format on

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include "orchestrator/calibrate/random.h"

namespace tetragel::calibrate {

void to_json(nlohmann::json& j, const Evaluation& e) {
  j = nlohmann::json{{"x", e.x}, {"objective", nullptr}};
  if (e.objective) j["objective"] = *e.objective;
}

void from_json(const nlohmann::json& j, Evaluation& e) {
  j.at("x").get_to(e.x);
  const auto& o = j.at("objective");
  e.objective = o.is_null() ? std::nullopt : std::optional<double>(o.get<double>());
}

double expected_improvement(double mean, double variance, double f_best, double xi) {
  const double gain = f_best - mean - xi;
  const double sigma = std::sqrt(std::max(variance, 0.0));
  if (!(sigma > 1e-12 * (std::abs(mean) + 1.0))) return std::max(gain, 0.0);
  const double z = gain / sigma;
  const double cdf = 0.5 * std::erfc(-z / std::numbers::sqrt2);
  const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
  return std::max(gain * cdf + sigma * pdf, 0.0);
}

namespace {

using Unit = Eigen::VectorXd;  // a point in the unit box

// The R_d (Kronecker) low-discrepancy sequence of Roberts: x_n = frac(shift + n alpha), alpha_i
// = phi_d^-(i+1), phi_d the positive root of x^(d+1) = x + 1.
std::vector<double> kronecker_alpha(std::size_t d) {
  double phi = 2.0;
  for (int it = 0; it < 50; ++it) {
    const double f = std::pow(phi, static_cast<double>(d + 1)) - phi - 1.0;
    const double df = static_cast<double>(d + 1) * std::pow(phi, static_cast<double>(d)) - 1.0;
    phi -= f / df;
  }
  std::vector<double> a(d);
  for (std::size_t i = 0; i < d; ++i)
    a[i] = std::fmod(std::pow(1.0 / phi, static_cast<double>(i + 1)), 1.0);
  return a;
}

std::vector<Unit> candidate_set(std::size_t count, std::size_t d, detail::SplitMix64& rng) {
  const std::vector<double> alpha = kronecker_alpha(d);
  std::vector<double> shift(d);
  for (double& s : shift) s = rng.uniform();
  std::vector<Unit> out(count, Unit(static_cast<Eigen::Index>(d)));
  for (std::size_t n = 0; n < count; ++n)
    for (std::size_t i = 0; i < d; ++i) {
      const double v = shift[i] + static_cast<double>(n + 1) * alpha[i];
      out[n](static_cast<Eigen::Index>(i)) = v - std::floor(v);
    }
  return out;
}

double min_distance_to(const Unit& u, const std::vector<Unit>& others) {
  double best = std::numeric_limits<double>::infinity();
  for (const Unit& o : others) best = std::min(best, (u - o).norm());
  return best;
}

struct Box {
  Eigen::VectorXd lower, upper;
  Eigen::VectorXd natural(const Unit& u) const {
    return lower.array() + u.array() * (upper - lower).array();
  }
  Unit unit(const Eigen::VectorXd& x) const {
    return (x - lower).array() / (upper - lower).array();
  }
};

Point to_point(const Eigen::VectorXd& v) { return Point(v.data(), v.data() + v.size()); }

// Maximin: the candidate farthest from every point in `taken` (the first one if none is taken).
Unit farthest(const std::vector<Unit>& candidates, const std::vector<Unit>& taken) {
  std::size_t best = 0;
  double best_d = -1.0;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const double dist = taken.empty() ? 0.0 : min_distance_to(candidates[c], taken);
    if (dist > best_d) {
      best_d = dist;
      best = c;
    }
  }
  return candidates[best];
}

struct EiProblem {
  const GaussianProcess* gp;
  const Box* box;
  double f_best, xi;
};

double ei_objective(unsigned n, const double* u, double* grad, void* data) {
  (void)grad;  // derivative-free (BOBYQA)
  const auto* p = static_cast<const EiProblem*>(data);
  const Unit uu = Eigen::Map<const Eigen::VectorXd>(u, n);
  const GpPrediction pr = p->gp->predict(p->box->natural(uu));
  return expected_improvement(pr.mean, pr.variance, p->f_best, p->xi);
}

}  // namespace

Proposal propose(std::span<const Evaluation> history, std::span<const Parameter> bounds,
                 const BatchOptions& o, std::uint64_t seed) {
  validate(bounds);
  if (o.batch_size == 0) throw std::invalid_argument("propose: batch_size must be > 0");
  if (!(o.min_distance >= 0.0)) throw std::invalid_argument("propose: min_distance must be >= 0");
  const std::size_t d = bounds.size();
  Box box{Eigen::VectorXd(static_cast<Eigen::Index>(d)),
          Eigen::VectorXd(static_cast<Eigen::Index>(d))};
  for (std::size_t i = 0; i < d; ++i) {
    box.lower(static_cast<Eigen::Index>(i)) = bounds[i].min;
    box.upper(static_cast<Eigen::Index>(i)) = bounds[i].max;
  }

  std::vector<Unit> evaluated;  // every point tried, failed or not
  std::vector<std::size_t> ok;  // history indices with an objective
  for (std::size_t h = 0; h < history.size(); ++h) {
    const Evaluation& e = history[h];
    if (e.x.size() != d)
      throw std::invalid_argument("propose: evaluation " + std::to_string(h) + " has " +
                                  std::to_string(e.x.size()) + " values for " + std::to_string(d) +
                                  " parameters");
    const Eigen::VectorXd x =
        Eigen::Map<const Eigen::VectorXd>(e.x.data(), static_cast<Eigen::Index>(d));
    if (!x.allFinite()) throw std::invalid_argument("propose: non-finite evaluated point");
    if (e.objective && !std::isfinite(*e.objective))
      throw std::invalid_argument("propose: non-finite objective (mark failures as missing)");
    evaluated.push_back(box.unit(x));
    if (e.objective) ok.push_back(h);
  }

  const std::size_t n_candidates = o.candidates ? o.candidates : 200 + 100 * d;
  detail::SplitMix64 rng(seed ^ 0x5ca1ab1e0ddba11ULL);
  Proposal out;
  std::vector<Unit> taken = evaluated;

  if (ok.size() < 2) {
    for (std::size_t q = 0; q < o.batch_size; ++q) {
      const Unit u = farthest(candidate_set(n_candidates, d, rng), taken);
      taken.push_back(u);
      out.points.push_back(to_point(box.natural(u)));
      out.expected_improvement.push_back(0.0);
    }
    return out;
  }

  double worst = -std::numeric_limits<double>::infinity();
  double f_best = std::numeric_limits<double>::infinity();
  for (std::size_t h : ok) {
    worst = std::max(worst, *history[h].objective);
    f_best = std::min(f_best, *history[h].objective);
  }
  std::vector<std::size_t> train = ok;
  if (o.failures == FailurePolicy::kImputeWorst)
    for (std::size_t h = 0; h < history.size(); ++h)
      if (!history[h].objective) train.push_back(h);
  Eigen::MatrixXd x(static_cast<Eigen::Index>(train.size()), static_cast<Eigen::Index>(d));
  Eigen::VectorXd y(static_cast<Eigen::Index>(train.size()));
  for (std::size_t r = 0; r < train.size(); ++r) {
    const Evaluation& e = history[train[r]];
    for (std::size_t i = 0; i < d; ++i)
      x(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(i)) = e.x[i];
    y(static_cast<Eigen::Index>(r)) = e.objective ? *e.objective : worst;
  }
  GaussianProcess believer = GaussianProcess::fit(x, y, box.lower, box.upper, seed, o.gp);
  out.model = believer;

  // The best successful points seed local searches too (exploitation near the incumbent).
  std::vector<std::size_t> by_value = ok;
  std::sort(by_value.begin(), by_value.end(), [&](std::size_t a, std::size_t b) {
    return *history[a].objective < *history[b].objective;
  });
  by_value.resize(std::min<std::size_t>(by_value.size(), 3));

  for (std::size_t q = 0; q < o.batch_size; ++q) {
    const double xi = o.xi * believer.output_scale();
    EiProblem problem{&believer, &box, f_best, xi};
    std::vector<Unit> candidates = candidate_set(n_candidates, d, rng);
    for (std::size_t h : by_value) {
      Unit u = evaluated[h];
      for (Eigen::Index i = 0; i < u.size(); ++i)
        u(i) = std::clamp(u(i) + 0.02 * (rng.uniform() - 0.5), 0.0, 1.0);
      candidates.push_back(u);
    }
    std::vector<double> ei(candidates.size());
    for (std::size_t c = 0; c < candidates.size(); ++c)
      ei[c] = ei_objective(static_cast<unsigned>(d), candidates[c].data(), nullptr, &problem);
    std::vector<std::size_t> order(candidates.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return ei[a] > ei[b]; });

    // Local refinement of the best distinct candidates.
    std::vector<std::pair<double, Unit>> pool;
    std::vector<Unit> starts;
    for (std::size_t c : order) {
      if (starts.size() >= o.local_starts || !(ei[c] > 0.0)) break;
      if (min_distance_to(candidates[c], starts) < 0.05) continue;
      starts.push_back(candidates[c]);
    }
    const std::vector<double> lo(d, 0.0), hi(d, 1.0);
    for (const Unit& s : starts) {
      std::vector<double> u(s.data(), s.data() + s.size());
      nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, static_cast<unsigned>(d));
      nlopt_set_lower_bounds(opt, lo.data());
      nlopt_set_upper_bounds(opt, hi.data());
      nlopt_set_max_objective(opt, ei_objective, &problem);
      nlopt_set_maxeval(opt, o.local_evaluations);
      nlopt_set_xtol_abs1(opt, 1e-6);
      std::vector<double> step(d, 0.02);
      nlopt_set_initial_step(opt, step.data());
      double value = 0.0;
      const nlopt_result rc = nlopt_optimize(opt, u.data(), &value);
      nlopt_destroy(opt);
      if (rc < 0 && rc != NLOPT_ROUNDOFF_LIMITED) continue;
      Unit r = Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(d));
      r = r.cwiseMax(0.0).cwiseMin(1.0);
      pool.emplace_back(ei_objective(static_cast<unsigned>(d), r.data(), nullptr, &problem), r);
    }
    for (std::size_t c : order) pool.emplace_back(ei[c], candidates[c]);
    std::stable_sort(pool.begin(), pool.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });

    std::optional<Unit> pick;
    double pick_ei = 0.0;
    // EI below this is noise in the predictive distribution, not a reason to go somewhere.
    const double flat = 1e-9 * believer.output_scale();
    for (const auto& [value, u] : pool) {
      if (!(value > flat)) break;
      if (min_distance_to(u, taken) < o.min_distance) continue;
      pick = u;
      pick_ei = value;
      break;
    }
    if (!pick) pick = farthest(candidates, taken);
    const Eigen::VectorXd xn = box.natural(*pick);
    const double believed = believer.predict(xn).mean;
    believer.add_observation(xn, believed);
    f_best = std::min(f_best, believed);
    taken.push_back(*pick);
    out.points.push_back(to_point(xn));
    out.expected_improvement.push_back(pick_ei);
  }
  return out;
}

double relative_improvement(double f_now, double f_before, double zeta) {
  return (f_now - f_before) / (std::abs(f_before) + zeta);
}

ConvergenceCheck check_convergence(std::span<const std::optional<double>> iteration_best,
                                   const StoppingOptions& o, std::optional<double> prior_best) {
  if (o.window == 0) throw std::invalid_argument("convergence: window must be >= 1");
  if (!(o.tolerance > 0.0) || !(o.zeta >= 0.0))
    throw std::invalid_argument("convergence: tolerance must be > 0 and zeta >= 0");
  if (o.max_iterations == 0)
    throw std::invalid_argument("convergence: max_iterations must be >= 1");
  if (prior_best && !std::isfinite(*prior_best))
    throw std::invalid_argument("convergence: non-finite prior best");
  ConvergenceCheck c;
  c.iterations = iteration_best.size();
  std::optional<double> running = prior_best;
  for (const std::optional<double>& v : iteration_best) {
    if (v) {
      if (!std::isfinite(*v)) throw std::invalid_argument("convergence: non-finite objective");
      running = running ? std::min(*running, *v) : *v;
    }
    c.best_so_far.push_back(running);
  }
  auto f_best = [&](std::size_t t) { return t == 0 ? prior_best : c.best_so_far[t - 1]; };
  const std::size_t t = c.iterations;
  if (t >= o.window) {
    const std::optional<double> now = f_best(t), before = f_best(t - o.window);
    if (now && before) c.delta = relative_improvement(*now, *before, o.zeta);
  }
  if (t >= o.min_iterations && c.delta && std::abs(*c.delta) < o.tolerance)
    c.reason = StopReason::kConverged;
  else if (t >= o.max_iterations)
    c.reason = StopReason::kMaxIterations;
  return c;
}

}  // namespace tetragel::calibrate
