#include "orchestrator/recordings/analysis/cyclic.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "orchestrator/recordings/analysis/least_squares.h"
#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {
namespace {

// The mean of f / peak over the samples [from, to] of each strain bin.
std::vector<std::optional<double>> binned_ratio(std::span<const double> s,
                                                const std::vector<double>& f, std::size_t from,
                                                std::size_t to, double contact, double diameter,
                                                double peak) {
  std::vector<double> sum(kCycleBins, 0.0);
  std::vector<std::size_t> count(kCycleBins, 0);
  for (std::size_t i = from; i <= to && i < s.size(); ++i) {
    const double strain = (s[i] - contact) / diameter;
    if (!(strain >= 0.0)) continue;
    const auto k = static_cast<std::size_t>(strain / kCycleBinStrain);
    if (k >= kCycleBins) continue;
    sum[k] += std::max(0.0, f[i]) / peak;
    ++count[k];
  }
  std::vector<std::optional<double>> out(kCycleBins);
  for (std::size_t k = 0; k < kCycleBins; ++k) {
    if (count[k] > 0) out[k] = sum[k] / static_cast<double>(count[k]);
  }
  return out;
}

}  // namespace

std::optional<CyclicMetrics> analyse_cycle(std::span<const double> travel,
                                           std::span<const double> force, double contact,
                                           double diameter, const CyclicOptions& options) {
  if (travel.size() != force.size() || travel.size() < 4 || !(diameter > 0.0)) {
    return std::nullopt;
  }
  // Raw travel for the turning point (a running average flattens the peak of the V) and the
  // integrals (its 1 um steps integrate to nothing); smoothed force.
  const std::span<const double> s = travel;
  const std::vector<double> f = running_average(force, options.window);
  const auto turn = static_cast<std::size_t>(std::max_element(s.begin(), s.end()) - s.begin());
  if (turn + 2 >= s.size() || s[turn] <= contact) return std::nullopt;

  std::size_t first = 0;
  while (first < turn && s[first] < contact) ++first;
  CyclicMetrics m;
  m.turn_index = turn;
  m.max_strain = (s[turn] - contact) / diameter;
  // Force only counts in contact: pre-contact noise integrates to nothing useful.
  std::vector<double> clipped(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) clipped[i] = std::max(0.0, f[i]);
  const auto loading_s = std::span<const double>(s).subspan(first, turn - first + 1);
  const auto loading_f = std::span<const double>(clipped).subspan(first, turn - first + 1);
  m.loading_work_mj = trapezoid(loading_s, loading_f);

  std::size_t last = s.size() - 1;
  for (std::size_t i = turn + 1; i < f.size(); ++i) {
    if (f[i] <= options.zero_force_n) {
      last = i;
      const double w = (f[i - 1] - options.zero_force_n) / (f[i - 1] - f[i]);
      const double at = s[i - 1] + w * (s[i] - s[i - 1]);
      m.threshold_residual_strain = std::max(0.0, (at - contact) / diameter);
      break;
    }
  }
  if (m.threshold_residual_strain) {
    // The threshold is crossed above the true zero: an unloading foot F ~ (s - s_r)^m reaches
    // 1 mN a few percent of strain before s_r. Fit that foot (the samples below a quarter of
    // the peak force) and take s_r.
    const double peak = f[turn];
    std::size_t from = turn;
    while (from < last && f[from] > options.tail_fraction * peak) ++from;
    std::vector<double> x, y;
    for (std::size_t i = from; i <= last; ++i) {
      x.push_back(s[i]);
      y.push_back(force[i]);
    }
    const double at_threshold = contact + *m.threshold_residual_strain * diameter;
    if (x.size() >= 8 && x.front() > at_threshold) {
      const double span = x.front() - at_threshold;
      const double scale = y.front();
      // Parameters: ln k, s_r relative to the threshold point in units of the tail's span,
      // ln m; the residuals are scaled by the tail's top force.
      const auto fit = levenberg_marquardt(
          [&](std::span<const double> p, std::vector<double>& r) {
            r.resize(x.size());
            const double k = std::exp(p[0]), sr = at_threshold + p[1] * span, e = std::exp(p[2]);
            for (std::size_t i = 0; i < x.size(); ++i) {
              const double h = x[i] - sr;
              r[i] = ((h > 0.0 ? k * std::pow(h / span, e) : 0.0) - y[i]) / scale;
            }
          },
          {std::log(scale), -0.2, std::log(1.5)});
      const double sr = at_threshold + fit.parameters[1] * span;
      if (fit.converged && std::isfinite(sr) && sr <= at_threshold && sr > contact - span) {
        m.residual_strain = std::max(0.0, (sr - contact) / diameter);
      }
    }
    if (!m.residual_strain) m.residual_strain = m.threshold_residual_strain;
  }
  const auto unloading_s = std::span<const double>(s).subspan(turn, last - turn + 1);
  const auto unloading_f = std::span<const double>(clipped).subspan(turn, last - turn + 1);
  m.unloading_work_mj = -trapezoid(unloading_s, unloading_f);
  m.hysteresis_mj = m.loading_work_mj - m.unloading_work_mj;
  m.loss_ratio = m.loading_work_mj > 0.0 ? m.hysteresis_mj / m.loading_work_mj : 0.0;
  // The loading's peak (smoothed): a coarse bead's force can drop before the probe turns.
  const double peak = *std::max_element(f.begin() + static_cast<std::ptrdiff_t>(first),
                                        f.begin() + static_cast<std::ptrdiff_t>(turn) + 1);
  if (peak > 0.0) {
    m.loading_ratio = binned_ratio(s, f, first, turn, contact, diameter, peak);
    m.unloading_ratio = binned_ratio(s, f, turn, last, contact, diameter, peak);
  }
  return m;
}

}  // namespace tetragel::recordings
