#include "orchestrator/recordings/analysis/relaxation.h"

#include <algorithm>
#include <cmath>

#include "orchestrator/recordings/analysis/least_squares.h"
#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {
namespace {

// At most this many points enter a relaxation fit: a 130 s hold at 500 Hz has 65,000, and
// equally spaced thinning keeps the early fast decay as well resolved as the late tail needs.
constexpr std::size_t kMaxFitPoints = 4000;

void thin(std::span<const double> t, std::span<const double> y, std::vector<double>& tx,
          std::vector<double>& ty) {
  const std::size_t stride = std::max<std::size_t>(1, t.size() / kMaxFitPoints);
  for (std::size_t i = 0; i < t.size(); i += stride) {
    tx.push_back(t[i]);
    ty.push_back(y[i]);
  }
}

}  // namespace

std::optional<double> drop_time(std::span<const double> t, std::span<const double> f,
                                double fraction) {
  if (t.size() < 2 || t.size() != f.size()) return std::nullopt;
  const double f0 = f.front();
  const double drop = f0 - f.back();
  if (!(drop > 0.0)) return std::nullopt;
  const double level = f0 - fraction * drop;
  for (std::size_t i = 1; i < f.size(); ++i) {
    if (f[i] <= level) {
      const double w = (f[i - 1] - level) / (f[i - 1] - f[i]);
      return (t[i - 1] + w * (t[i] - t[i - 1])) - t.front();
    }
  }
  return std::nullopt;
}

std::optional<TwoTermExponential> fit_two_term_exponential(std::span<const double> time,
                                                           std::span<const double> ratio) {
  if (time.size() < 8) return std::nullopt;
  std::vector<double> t, y;
  thin(time, ratio, t, y);
  const double t0 = t.front();
  for (double& v : t) v -= t0;
  const double span = std::max(t.back(), 1e-9);
  const double c0 = y.back();
  std::optional<TwoTermExponential> best;
  // Two starts, since the split between fast and slow term is not unique from one guess.
  for (const double fast : {0.01, 0.05}) {
    const auto fit = levenberg_marquardt(
        [&](std::span<const double> p, std::vector<double>& r) {
          r.resize(t.size());
          const double tau1 = std::exp(p[2]), tau2 = std::exp(p[4]);
          for (std::size_t i = 0; i < t.size(); ++i) {
            r[i] = p[0] + p[1] * std::exp(-t[i] / tau1) + p[3] * std::exp(-t[i] / tau2) - y[i];
          }
        },
        {c0, 0.5 * (1.0 - c0), std::log(fast * span), 0.5 * (1.0 - c0), std::log(0.4 * span)});
    const auto& p = fit.parameters;
    TwoTermExponential out{
        p[0], p[1],           std::exp(p[2]),
        p[3], std::exp(p[4]), std::sqrt(fit.sum_of_squares / static_cast<double>(t.size()))};
    if (out.tau1_s > out.tau2_s) {
      std::swap(out.a1, out.a2);
      std::swap(out.tau1_s, out.tau2_s);
    }
    if (std::isfinite(out.rmse) && (!best || out.rmse < best->rmse)) best = out;
  }
  return best;
}

std::optional<StretchedExponential> fit_stretched_exponential(std::span<const double> time,
                                                              std::span<const double> ratio) {
  if (time.size() < 6) return std::nullopt;
  std::vector<double> t, y;
  thin(time, ratio, t, y);
  const double t0 = t.front();
  for (double& v : t) v -= t0;
  const double span = std::max(t.back(), 1e-9);
  // beta = 1 / (1 + exp(-q)) keeps 0 < beta < 1 without bounds in the solver.
  const auto beta_of = [](double q) { return 1.0 / (1.0 + std::exp(-q)); };
  const auto fit = levenberg_marquardt(
      [&](std::span<const double> p, std::vector<double>& r) {
        r.resize(t.size());
        const double tau = std::exp(p[1]), beta = beta_of(p[2]);
        for (std::size_t i = 0; i < t.size(); ++i) {
          r[i] = p[0] + (1.0 - p[0]) * std::exp(-std::pow(t[i] / tau, beta)) - y[i];
        }
      },
      {y.back(), std::log(0.2 * span), 0.85});
  const auto& p = fit.parameters;
  StretchedExponential out{p[0], std::exp(p[1]), beta_of(p[2]),
                           std::sqrt(fit.sum_of_squares / static_cast<double>(t.size()))};
  if (!std::isfinite(out.rmse)) return std::nullopt;
  return out;
}

std::optional<RelaxationMetrics> analyse_relaxation(std::span<const double> time,
                                                    std::span<const double> travel,
                                                    std::span<const double> force,
                                                    const RelaxationOptions& options) {
  if (time.size() < 10) return std::nullopt;
  // The raw travel, not a smoothed one: a running average reaches the plateau up to half a
  // window early, while the instrument's 1 um steps are well inside the tolerance.
  const std::span<const double> s = travel;
  const double top = *std::max_element(s.begin(), s.end());
  std::size_t start = 0;
  while (start < s.size() && s[start] < top - options.hold_tolerance_mm) ++start;
  // The hold ends where the probe leaves the plateau for good (some protocols unload after the
  // hold): the last sample within the tolerance. Not the first one below it: on a slow approach
  // the travel dwells on each 1 um step for many samples, and the instrument's noise flickers it
  // between two steps, so the first sample within the tolerance is often followed by one below.
  std::size_t end = s.size() - 1;
  while (end > start && s[end] < top - options.hold_tolerance_mm) --end;
  if (end <= start + 8) return std::nullopt;

  const std::vector<double> smooth =
      running_average(force.subspan(start, end - start + 1), options.window);
  const std::span<const double> t = time.subspan(start, end - start + 1);
  RelaxationMetrics m;
  m.hold_start_index = start;
  m.hold_start_time_s = time[start];
  m.hold_duration_s = time[end] - time[start];
  // F(t0): the running average of the hold samples alone (the window shrinks at the edge, so
  // no loading sample enters).
  m.peak_force_n = smooth.front();
  if (!(m.peak_force_n > 0.0)) return std::nullopt;
  std::vector<double> ratio(smooth.size());
  for (std::size_t i = 0; i < smooth.size(); ++i) ratio[i] = smooth[i] / m.peak_force_n;
  m.final_ratio = ratio.back();
  m.t50_s = drop_time(t, ratio, 0.5);
  m.t80_s = drop_time(t, ratio, 0.8);
  m.two_term = fit_two_term_exponential(t, ratio);
  m.stretched = fit_stretched_exponential(t, ratio);
  return m;
}

}  // namespace tetragel::recordings
