#include "orchestrator/recordings/analysis/signal.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tetragel::recordings {

std::vector<double> running_average(std::span<const double> values, std::size_t window) {
  if (window == 0) throw std::invalid_argument("running_average: window must be at least 1");
  const std::size_t n = values.size();
  std::vector<double> prefix(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + values[i];
  const std::size_t before = window / 2;
  const std::size_t after = window - 1 - before;
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= before ? i - before : 0;
    const std::size_t hi = std::min(n, i + after + 1);
    out[i] = (prefix[hi] - prefix[lo]) / static_cast<double>(hi - lo);
  }
  return out;
}

double median(std::vector<double> values) {
  if (values.empty()) throw std::invalid_argument("median of no values");
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  if (values.size() % 2 == 1) return *mid;
  const double upper = *mid;
  const double lower = *std::max_element(values.begin(), mid);
  return 0.5 * (lower + upper);
}

Stats describe(std::span<const double> values) {
  Stats stats;
  stats.n = values.size();
  if (values.empty()) return stats;
  double sum = 0.0;
  for (double v : values) sum += v;
  stats.mean = sum / static_cast<double>(values.size());
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  stats.min = *lo;
  stats.max = *hi;
  if (values.size() >= 2) {
    double squares = 0.0;
    for (double v : values) squares += (v - stats.mean) * (v - stats.mean);
    stats.s = std::sqrt(squares / static_cast<double>(values.size() - 1));
    if (stats.mean != 0.0) stats.cv = *stats.s / std::abs(stats.mean);
  }
  return stats;
}

std::optional<double> interpolate(std::span<const double> x, std::span<const double> y, double at) {
  if (x.empty() || at < x.front() || at > x.back()) return std::nullopt;
  const auto upper = std::lower_bound(x.begin(), x.end(), at);
  const auto j = static_cast<std::size_t>(upper - x.begin());
  if (x[j] == at || j == 0) return y[j];
  const double t = (at - x[j - 1]) / (x[j] - x[j - 1]);
  return y[j - 1] + t * (y[j] - y[j - 1]);
}

double trapezoid(std::span<const double> x, std::span<const double> y) {
  double sum = 0.0;
  for (std::size_t i = 1; i < x.size() && i < y.size(); ++i) {
    sum += 0.5 * (y[i] + y[i - 1]) * (x[i] - x[i - 1]);
  }
  return sum;
}

}  // namespace tetragel::recordings
