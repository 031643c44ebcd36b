#include "orchestrator/recordings/analysis/strain_grid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "orchestrator/recordings/analysis/least_squares.h"

namespace tetragel::recordings {

std::size_t StrainGrid::size() const {
  if (!(step > 0.0) || stop < start) return 0;
  return static_cast<std::size_t>(std::floor((stop - start) / step + 1e-9)) + 1;
}

std::optional<std::size_t> StrainGrid::index_of(double strain) const {
  const double position = (strain - start) / step;
  if (position < -0.5 || !std::isfinite(position)) return std::nullopt;
  const auto i = static_cast<std::size_t>(std::lround(position));
  if (i >= size()) return std::nullopt;
  return i;
}

bool StrainWindow::contains(double strain) const {
  // Grid points are sums of steps; a tolerance keeps 0.10 and 0.50 inside their own window.
  constexpr double kSlack = 1e-9;
  return strain >= lo - kSlack && strain <= hi + kSlack;
}

std::vector<std::optional<double>> resample_to_grid(std::span<const double> strain,
                                                    std::span<const double> force,
                                                    const StrainGrid& grid) {
  std::vector<std::optional<double>> out(grid.size());
  const std::size_t n = std::min(strain.size(), force.size());
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return strain[a] < strain[b]; });
  std::vector<double> sorted(n);
  for (std::size_t i = 0; i < n; ++i) sorted[i] = strain[order[i]];

  for (std::size_t g = 0; g < out.size(); ++g) {
    const double at = grid.at(g);
    const auto first = std::lower_bound(sorted.begin(), sorted.end(), at - grid.step);
    const auto last = std::upper_bound(sorted.begin(), sorted.end(), at + grid.step);
    if (first == last || *first > at || *(last - 1) < at) continue;
    double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
    const auto count = static_cast<double>(last - first);
    for (auto it = first; it != last; ++it) {
      const std::size_t i = order[static_cast<std::size_t>(it - sorted.begin())];
      const double x = strain[i] - at;
      sx += x;
      sy += force[i];
      sxx += x * x;
      sxy += x * force[i];
    }
    const double variance = sxx - sx * sx / count;
    if (variance <= 1e-18) {
      out[g] = sy / count;
      continue;
    }
    const double slope = (sxy - sx * sy / count) / variance;
    out[g] = sy / count - slope * sx / count;
  }
  return out;
}

std::vector<Stats> replicate_statistics(
    const std::vector<std::vector<std::optional<double>>>& curves) {
  std::size_t points = 0;
  for (const auto& c : curves) points = std::max(points, c.size());
  std::vector<Stats> out(points);
  std::vector<double> values;
  for (std::size_t g = 0; g < points; ++g) {
    values.clear();
    for (const auto& c : curves) {
      if (g < c.size() && c[g]) values.push_back(*c[g]);
    }
    out[g] = describe(values);
  }
  return out;
}

std::optional<ExponentialFit> fit_exponential(std::span<const double> strain,
                                              std::span<const double> force,
                                              const StrainWindow& window) {
  std::vector<double> x, y;
  for (std::size_t i = 0; i < strain.size() && i < force.size(); ++i) {
    if (window.contains(strain[i]) && force[i] > 0.0) {
      x.push_back(strain[i]);
      y.push_back(force[i]);
    }
  }
  if (x.size() < 3) return std::nullopt;
  // Start: ln F = ln a + b eps by ordinary least squares.
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
  const auto n = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double ly = std::log(y[i]);
    sx += x[i];
    sy += ly;
    sxx += x[i] * x[i];
    sxy += x[i] * ly;
  }
  const double variance = sxx - sx * sx / n;
  if (variance <= 0.0) return std::nullopt;
  const double b0 = (sxy - sx * sy / n) / variance;
  const double log_a0 = (sy - b0 * sx) / n;
  // ln a as the parameter keeps a positive and the problem well scaled.
  const auto fit = levenberg_marquardt(
      [&](std::span<const double> p, std::vector<double>& r) {
        r.resize(x.size());
        const double a = std::exp(p[0]);
        for (std::size_t i = 0; i < x.size(); ++i) r[i] = a * std::exp(p[1] * x[i]) - y[i];
      },
      {log_a0, b0});
  double mean = 0.0;
  for (double v : y) mean += v;
  mean /= n;
  double total = 0.0;
  for (double v : y) total += (v - mean) * (v - mean);
  ExponentialFit out;
  out.a_n = std::exp(fit.parameters[0]);
  out.b = fit.parameters[1];
  out.r_squared = total > 0.0 ? 1.0 - fit.sum_of_squares / total : 1.0;
  out.points = x.size();
  return out;
}

std::optional<ExponentialFit> fit_exponential(const StrainGrid& grid,
                                              const std::vector<std::optional<double>>& force,
                                              const StrainWindow& window) {
  std::vector<double> x, y;
  for (std::size_t g = 0; g < force.size(); ++g) {
    if (force[g]) {
      x.push_back(grid.at(g));
      y.push_back(*force[g]);
    }
  }
  return fit_exponential(x, y, window);
}

std::optional<double> rmsle(std::span<const double> a, std::span<const double> b, RmsleForm form) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n == 0) return std::nullopt;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double d = 0.0;
    if (form == RmsleForm::kLog1p) {
      if (a[i] <= -1.0 || b[i] <= -1.0) return std::nullopt;
      d = std::log1p(a[i]) - std::log1p(b[i]);
    } else {
      if (a[i] <= 0.0 || b[i] <= 0.0) return std::nullopt;
      d = std::log(a[i]) - std::log(b[i]);
    }
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

std::optional<double> rmsle(const StrainGrid& grid, const std::vector<std::optional<double>>& a,
                            const std::vector<std::optional<double>>& b, RmsleForm form,
                            const StrainWindow& window) {
  std::vector<double> x, y;
  for (std::size_t g = 0; g < a.size() && g < b.size(); ++g) {
    if (a[g] && b[g] && window.contains(grid.at(g))) {
      x.push_back(*a[g]);
      y.push_back(*b[g]);
    }
  }
  return rmsle(x, y, form);
}

}  // namespace tetragel::recordings
