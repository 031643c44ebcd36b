#include "orchestrator/recordings/analysis/least_squares.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tetragel::recordings {
namespace {

double sum_of_squares(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return s;
}

}  // namespace

bool solve_dense(std::vector<double> a, std::vector<double> b, std::vector<double>& x) {
  const std::size_t n = b.size();
  double scale = 0.0;
  for (double v : a) scale = std::max(scale, std::abs(v));
  if (scale == 0.0) return false;
  for (std::size_t col = 0; col < n; ++col) {
    std::size_t pivot = col;
    for (std::size_t row = col + 1; row < n; ++row) {
      if (std::abs(a[row * n + col]) > std::abs(a[pivot * n + col])) pivot = row;
    }
    if (std::abs(a[pivot * n + col]) <= 1e-14 * scale) return false;
    if (pivot != col) {
      for (std::size_t k = 0; k < n; ++k) std::swap(a[col * n + k], a[pivot * n + k]);
      std::swap(b[col], b[pivot]);
    }
    for (std::size_t row = col + 1; row < n; ++row) {
      const double f = a[row * n + col] / a[col * n + col];
      for (std::size_t k = col; k < n; ++k) a[row * n + k] -= f * a[col * n + k];
      b[row] -= f * b[col];
    }
  }
  x.assign(n, 0.0);
  for (std::size_t i = n; i-- > 0;) {
    double sum = b[i];
    for (std::size_t k = i + 1; k < n; ++k) sum -= a[i * n + k] * x[k];
    x[i] = sum / a[i * n + i];
  }
  return true;
}

LeastSquaresResult levenberg_marquardt(const ResidualFunction& residuals, std::vector<double> start,
                                       const LeastSquaresOptions& options) {
  const std::size_t n = start.size();
  LeastSquaresResult result;
  result.parameters = std::move(start);
  std::vector<double> r;
  residuals(result.parameters, r);
  double cost = sum_of_squares(r);
  const std::size_t m = r.size();
  if (!std::isfinite(cost) || m < n) {
    result.sum_of_squares = cost;
    return result;
  }
  double lambda = 1e-3;
  std::vector<double> jacobian(m * n), shifted, r_shifted, trial(n), r_trial, step;
  for (result.iterations = 0; result.iterations < options.max_iterations; ++result.iterations) {
    // Forward differences with a step relative to each parameter's size.
    for (std::size_t j = 0; j < n; ++j) {
      shifted = result.parameters;
      const double h = 1e-7 * std::max(1.0, std::abs(shifted[j]));
      shifted[j] += h;
      residuals(shifted, r_shifted);
      for (std::size_t i = 0; i < m; ++i) jacobian[i * n + j] = (r_shifted[i] - r[i]) / h;
    }
    std::vector<double> jtj(n * n, 0.0), jtr(n, 0.0);
    for (std::size_t i = 0; i < m; ++i) {
      for (std::size_t j = 0; j < n; ++j) {
        jtr[j] += jacobian[i * n + j] * r[i];
        for (std::size_t k = 0; k < n; ++k)
          jtj[j * n + k] += jacobian[i * n + j] * jacobian[i * n + k];
      }
    }
    bool improved = false;
    while (lambda < 1e12) {
      std::vector<double> damped = jtj;
      for (std::size_t j = 0; j < n; ++j)
        damped[j * n + j] += lambda * std::max(jtj[j * n + j], 1e-30);
      std::vector<double> rhs(n);
      for (std::size_t j = 0; j < n; ++j) rhs[j] = -jtr[j];
      if (!solve_dense(damped, rhs, step)) {
        lambda *= 10.0;
        continue;
      }
      for (std::size_t j = 0; j < n; ++j) trial[j] = result.parameters[j] + step[j];
      residuals(trial, r_trial);
      const double trial_cost = sum_of_squares(r_trial);
      if (std::isfinite(trial_cost) && trial_cost <= cost) {
        const double change = cost - trial_cost;
        result.parameters = trial;
        r.swap(r_trial);
        const double previous = cost;
        cost = trial_cost;
        lambda = std::max(lambda / 10.0, 1e-12);
        improved = true;
        if (change <= options.relative_tolerance * std::max(previous, 1e-300)) {
          result.converged = true;
        }
        break;
      }
      lambda *= 10.0;
    }
    if (!improved) {
      // No downhill step at any damping: a (local) minimum to working precision.
      result.converged = true;
      break;
    }
    if (result.converged) break;
  }
  result.sum_of_squares = cost;
  return result;
}

}  // namespace tetragel::recordings
