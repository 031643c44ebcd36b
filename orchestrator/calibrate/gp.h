#pragma once
// Gaussian-process regression: the surrogate of the batch Bayesian optimisation (stage 3 of a
// calibration, paper §2.2.2).
//
// Inputs are scaled to the unit box u = (x - lower) / (upper - lower); outputs are standardised
// z = (y - mean) / sd. In those units the prior covariance is Matérn 5/2 with automatic relevance
// determination (one length scale per input), plus a nugget:
//   k(u, u') = s2 (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r),  r^2 = sum_i ((u_i - u'_i) / l_i)^2,
//   K = k(U, U) + n2 I.
// The hyperparameters (l_i, s2, n2) maximise the log marginal likelihood
//   log p(z | U) = -z' K^-1 z / 2 - log det K / 2 - n log(2 pi) / 2
// by L-BFGS (NLopt) on their logarithms within bounds, with the analytic gradient, from a default
// start and a few seeded random starts; the result is deterministic for a seed.
#include <Eigen/Dense>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

namespace tetragel::calibrate {

// Hyperparameters in the scaled units (unit box, standardised output).
struct GpHyperparameters {
  std::vector<double> length_scales;
  double signal_variance = 1.0;
  double noise_variance = 1e-6;
};

struct GpFitOptions {
  double min_length_scale = 1e-2, max_length_scale = 1e1;
  double min_signal_variance = 1e-2, max_signal_variance = 1e2;
  // A deterministic simulation still gets a small nugget: it keeps K well conditioned.
  double min_noise_variance = 1e-6, max_noise_variance = 1.0;
  int random_starts = 3;      // in addition to the default start (and the warm start)
  int max_evaluations = 150;  // per start
  std::optional<GpHyperparameters> warm_start;  // e.g. the previous iteration's optimum
};

struct GpPrediction {
  double mean = 0.0;
  double variance = 0.0;  // of the latent function (no nugget), in the output's units squared
};

class GaussianProcess {
 public:
  // x: n x d inputs in natural units, y: n outputs; lower/upper: the box (d each, lower < upper).
  // Throws std::invalid_argument on bad shapes or non-finite values, and needs n >= 1.
  static GaussianProcess fit(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                             const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                             std::uint64_t seed, const GpFitOptions& options = {});
  // The same data model with given hyperparameters (no optimisation).
  static GaussianProcess with_hyperparameters(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                              const Eigen::VectorXd& lower,
                                              const Eigen::VectorXd& upper,
                                              const GpHyperparameters& hyper);

  GpPrediction predict(const Eigen::VectorXd& x) const;

  // Conditions on one more observation with unchanged hyperparameters and output scaling, by
  // extending the Cholesky factor (O(n^2)); used for the Kriging-believer batch.
  void add_observation(const Eigen::VectorXd& x, double y);

  double log_marginal_likelihood() const { return lml_; }  // of the standardised data
  const GpHyperparameters& hyperparameters() const { return hyper_; }
  std::size_t size() const { return static_cast<std::size_t>(u_.rows()); }
  std::size_t dimension() const { return static_cast<std::size_t>(u_.cols()); }
  double output_mean() const { return y_mean_; }
  double output_scale() const { return y_scale_; }

  // The fitted model's data: box, observations (natural units), output scaling and
  // hyperparameters; from_json refactorises, so the restored model predicts identically.
  nlohmann::json to_json() const;
  static GaussianProcess from_json(const nlohmann::json& j);

  // Log marginal likelihood and its gradient with respect to the log hyperparameters
  // (log l_1..log l_d, log s2, log n2), for the standardised data; exposed for the tests.
  double log_marginal_likelihood(const GpHyperparameters& hyper, std::vector<double>* grad) const;

 private:
  GaussianProcess() = default;
  void factorise();
  double kernel(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;

  Eigen::VectorXd lower_, upper_;
  Eigen::MatrixXd x_;  // natural units, for to_json
  Eigen::VectorXd y_;  // natural units
  Eigen::MatrixXd u_;  // unit box
  Eigen::VectorXd z_;  // standardised
  double y_mean_ = 0.0, y_scale_ = 1.0;
  GpHyperparameters hyper_;
  Eigen::MatrixXd chol_;   // lower factor L of K
  Eigen::VectorXd alpha_;  // K^-1 z
  double jitter_ = 0.0;    // added to the diagonal only if K was numerically not positive definite
  double lml_ = 0.0;
};

}  // namespace tetragel::calibrate
