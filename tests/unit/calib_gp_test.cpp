// Gaussian-process regression: the analytic gradient of the log marginal likelihood against
// central differences, reproduction of a known smooth function, the hyperparameter optimum
// (better than other settings, stationary, relevance and noise level recovered), determinism,
// the Cholesky extension used by the Kriging believer, and the JSON round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "orchestrator/calibrate/gp.h"

namespace tetragel::calibrate {
namespace {

// A smooth test function on [0, 2] x [-1, 1].
double smooth(double a, double b) {
  return std::sin(3.0 * a) + 0.5 * std::cos(2.0 * b) + 0.3 * a * b;
}

// n points of a 2-D R_2 (Kronecker) sequence scaled to the box: deterministic, well spread.
Eigen::MatrixXd spread(int n, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double shift) {
  const double g = 1.32471795724474602596;  // plastic number
  Eigen::MatrixXd x(n, 2);
  for (int i = 0; i < n; ++i) {
    const double u = std::fmod(shift + (i + 1) / g, 1.0),
                 v = std::fmod(shift + (i + 1) / (g * g), 1.0);
    x(i, 0) = lo(0) + u * (hi(0) - lo(0));
    x(i, 1) = lo(1) + v * (hi(1) - lo(1));
  }
  return x;
}

struct Data {
  Eigen::MatrixXd x;
  Eigen::VectorXd y;
  Eigen::Vector2d lo{0.0, -1.0}, hi{2.0, 1.0};
};

Data smooth_data(int n) {
  Data d;
  d.x = spread(n, d.lo, d.hi, 0.1);
  d.y.resize(n);
  for (int i = 0; i < n; ++i) d.y(i) = smooth(d.x(i, 0), d.x(i, 1));
  return d;
}

TEST(GaussianProcess, LogMarginalLikelihoodGradientMatchesCentralDifferences) {
  const Data d = smooth_data(25);
  const GpHyperparameters h{{0.4, 0.7}, 1.3, 0.02};
  const GaussianProcess gp = GaussianProcess::with_hyperparameters(d.x, d.y, d.lo, d.hi, h);
  std::vector<double> grad;
  gp.log_marginal_likelihood(h, &grad);
  ASSERT_EQ(grad.size(), 4u);
  const double step = 1e-5;
  for (std::size_t k = 0; k < 4; ++k) {
    auto shifted = [&](double s) {
      GpHyperparameters g = h;
      if (k < 2) g.length_scales[k] *= std::exp(s);
      if (k == 2) g.signal_variance *= std::exp(s);
      if (k == 3) g.noise_variance *= std::exp(s);
      return gp.log_marginal_likelihood(g, nullptr);
    };
    const double numeric = (shifted(step) - shifted(-step)) / (2.0 * step);
    EXPECT_NEAR(grad[k], numeric, 1e-6 * (1.0 + std::abs(numeric))) << "parameter " << k;
  }
}

TEST(GaussianProcess, ReproducesASmoothFunction) {
  const Data d = smooth_data(40);
  const GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 7);
  // On 400 other points: RMS error below 1 % of the function's range (about 3.2), the worst
  // point within 5 %; at the data, an interpolant with a nugget near zero.
  const Eigen::MatrixXd test = spread(400, d.lo, d.hi, 0.537);
  double sq = 0.0, worst = 0.0, covered = 0.0;
  for (int i = 0; i < test.rows(); ++i) {
    const GpPrediction p = gp.predict(test.row(i).transpose());
    const double e = p.mean - smooth(test(i, 0), test(i, 1));
    sq += e * e;
    worst = std::max(worst, std::abs(e));
    if (std::abs(e) <= 3.0 * std::sqrt(p.variance)) covered += 1.0;
  }
  EXPECT_LT(std::sqrt(sq / 400.0), 0.032);
  EXPECT_LT(worst, 0.16);
  // The predictive spread is honest: nearly all errors within three standard deviations.
  EXPECT_GT(covered / 400.0, 0.95);
  for (int i = 0; i < d.x.rows(); ++i) {
    const GpPrediction p = gp.predict(d.x.row(i).transpose());
    EXPECT_NEAR(p.mean, d.y(i), 1e-2);
    EXPECT_LT(p.variance, 1e-3);
  }
}

TEST(GaussianProcess, MarginalLikelihoodOptimumIsAStationaryMaximum) {
  const Data d = smooth_data(30);
  const GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 3);
  const GpHyperparameters& h = gp.hyperparameters();
  EXPECT_NEAR(gp.log_marginal_likelihood(), gp.log_marginal_likelihood(h, nullptr), 1e-9);
  // Better than the default start and than perturbations of every hyperparameter.
  EXPECT_GT(gp.log_marginal_likelihood(),
            gp.log_marginal_likelihood({{0.3, 0.3}, 1.0, 1e-4}, nullptr));
  for (std::size_t k = 0; k < 3; ++k)
    for (double f : {0.7, 1.4}) {
      GpHyperparameters g = h;
      if (k < 2) g.length_scales[k] *= f;
      if (k == 2) g.signal_variance *= f;
      EXPECT_LT(gp.log_marginal_likelihood(g, nullptr), gp.log_marginal_likelihood())
          << k << " " << f;
    }
  // Interior parameters have a vanishing gradient (the nugget may sit at its lower bound).
  std::vector<double> grad;
  gp.log_marginal_likelihood(h, &grad);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_LT(std::abs(grad[k]), 1e-3) << k;
}

TEST(GaussianProcess, LengthScalesShowRelevanceAndTheNuggetFindsTheNoise) {
  // y depends on the first input only, with noise of standard deviation 0.1.
  Data d = smooth_data(60);
  const double sigma = 0.1;
  std::uint64_t s = 12345;
  for (int i = 0; i < d.y.size(); ++i) {
    // Box-Muller from a fixed LCG: reproducible Gaussian noise.
    auto u = [&] {
      s = s * 6364136223846793005ULL + 1442695040888963407ULL;
      return ((s >> 11) + 0.5) * 0x1.0p-53;
    };
    const double n = std::sqrt(-2.0 * std::log(u())) * std::cos(2.0 * std::numbers::pi * u());
    d.y(i) = std::sin(3.0 * d.x(i, 0)) + sigma * n;
  }
  const GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 11);
  const GpHyperparameters& h = gp.hyperparameters();
  EXPECT_GT(h.length_scales[1], 5.0 * h.length_scales[0]);
  const double noise_sd = std::sqrt(h.noise_variance) * gp.output_scale();
  EXPECT_GT(noise_sd, 0.5 * sigma);
  EXPECT_LT(noise_sd, 2.0 * sigma);
}

TEST(GaussianProcess, FitIsDeterministicForASeed) {
  const Data d = smooth_data(20);
  const GaussianProcess a = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 99);
  const GaussianProcess b = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 99);
  EXPECT_EQ(a.hyperparameters().length_scales, b.hyperparameters().length_scales);
  EXPECT_EQ(a.hyperparameters().signal_variance, b.hyperparameters().signal_variance);
  EXPECT_EQ(a.hyperparameters().noise_variance, b.hyperparameters().noise_variance);
}

TEST(GaussianProcess, AddedObservationEqualsAFullRefactorisation) {
  const Data d = smooth_data(20);
  GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 5);
  const Eigen::Vector2d x_new{1.234, 0.321};
  const double y_believed = gp.predict(x_new).mean;
  const double var_before = gp.predict(x_new).variance;
  gp.add_observation(x_new, y_believed);
  EXPECT_EQ(gp.size(), 21u);
  // Believing the mean leaves the mean and collapses the variance there.
  EXPECT_NEAR(gp.predict(x_new).mean, y_believed, 1e-9);
  EXPECT_LT(gp.predict(x_new).variance, 0.01 * var_before + 1e-8);
  // from_json refactorises from scratch with the same scaling and hyperparameters.
  const GaussianProcess full = GaussianProcess::from_json(gp.to_json());
  EXPECT_NEAR(full.log_marginal_likelihood(), gp.log_marginal_likelihood(), 1e-8);
  for (const Eigen::Vector2d& q : {Eigen::Vector2d{0.3, 0.9}, Eigen::Vector2d{1.2, 0.3}}) {
    EXPECT_NEAR(full.predict(q).mean, gp.predict(q).mean, 1e-9);
    EXPECT_NEAR(full.predict(q).variance, gp.predict(q).variance, 1e-9);
  }
}

TEST(GaussianProcess, JsonRoundTripPredictsIdentically) {
  const Data d = smooth_data(15);
  const GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 1);
  const GaussianProcess back =
      GaussianProcess::from_json(nlohmann::json::parse(gp.to_json().dump()));
  EXPECT_EQ(back.hyperparameters().length_scales, gp.hyperparameters().length_scales);
  const Eigen::Vector2d q{0.77, -0.4};
  EXPECT_DOUBLE_EQ(back.predict(q).mean, gp.predict(q).mean);
  EXPECT_DOUBLE_EQ(back.predict(q).variance, gp.predict(q).variance);
  nlohmann::json bad = gp.to_json();
  bad["kernel"] = "rbf";
  EXPECT_THROW(GaussianProcess::from_json(bad), std::invalid_argument);
}

TEST(GaussianProcess, RejectsInvalidData) {
  const Data d = smooth_data(5);
  EXPECT_THROW(GaussianProcess::fit(d.x, d.y.head(4), d.lo, d.hi, 1), std::invalid_argument);
  EXPECT_THROW(GaussianProcess::fit(d.x, d.y, d.hi, d.lo, 1), std::invalid_argument);
  Eigen::VectorXd y = d.y;
  y(2) = NAN;
  EXPECT_THROW(GaussianProcess::fit(d.x, y, d.lo, d.hi, 1), std::invalid_argument);
  const GaussianProcess gp = GaussianProcess::fit(d.x, d.y, d.lo, d.hi, 1);
  EXPECT_THROW(gp.predict(Eigen::Vector3d{0, 0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::calibrate
