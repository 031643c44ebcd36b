#pragma once
// Levenberg-Marquardt for the few-parameter curve fits of the analysis (exponential law,
// relaxation laws). Parameters a fit must keep positive are passed through exp() by the
// caller, so the solver itself is unconstrained.
#include <functional>
#include <span>
#include <vector>

namespace tetragel::recordings {

// Fills `residuals` (model - data, one per point) for parameters `p`.
using ResidualFunction =
    std::function<void(std::span<const double> p, std::vector<double>& residuals)>;

struct LeastSquaresOptions {
  int max_iterations = 200;
  // Converged when a step changes the sum of squares by less than this fraction.
  double relative_tolerance = 1e-12;
};

struct LeastSquaresResult {
  std::vector<double> parameters;
  double sum_of_squares = 0.0;
  int iterations = 0;
  bool converged = false;
};

LeastSquaresResult levenberg_marquardt(const ResidualFunction& residuals, std::vector<double> start,
                                       const LeastSquaresOptions& options = {});

// Solves the dense system A x = b (n <= ~10) by Gaussian elimination with partial pivoting;
// false when A is singular to working precision.
bool solve_dense(std::vector<double> a, std::vector<double> b, std::vector<double>& x);

}  // namespace tetragel::recordings
