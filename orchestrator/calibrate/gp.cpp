// First, before any Eigen header: silences a GCC false positive (eigen.h).
#include "orchestrator/calibrate/eigen.h"
// clang-format off
#include "orchestrator/calibrate/gp.h"
// clang-format on

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "orchestrator/calibrate/random.h"

namespace tetragel::calibrate {

namespace {

const double kSqrt5 = std::sqrt(5.0);

void check_finite(const Eigen::MatrixXd& m, const char* what) {
  if (!m.allFinite()) throw std::invalid_argument(std::string("gp: non-finite ") + what);
}

// Matérn 5/2 of the scaled distance r, without the signal variance.
double matern52(double r) { return (1.0 + kSqrt5 * r + 5.0 / 3.0 * r * r) * std::exp(-kSqrt5 * r); }

double scaled_distance(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                       const std::vector<double>& l) {
  double r2 = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double t = (a(i) - b(i)) / l[static_cast<std::size_t>(i)];
    r2 += t * t;
  }
  return std::sqrt(r2);
}

// Cholesky of K with the smallest jitter (0, then 1e-10 s2, x10 ... 1e-4 s2) that succeeds.
Eigen::LLT<Eigen::MatrixXd> factor_with_jitter(Eigen::MatrixXd& k, double s2, double* jitter) {
  double j = 0.0;
  for (;;) {
    Eigen::LLT<Eigen::MatrixXd> llt(k);
    if (llt.info() == Eigen::Success) {
      *jitter = j;
      return llt;
    }
    const double next = j == 0.0 ? 1e-10 * s2 : 10.0 * j;
    if (next > 1e-4 * s2) throw std::runtime_error("gp: covariance matrix not positive definite");
    k.diagonal().array() += next - j;
    j = next;
  }
}

}  // namespace

double GaussianProcess::kernel(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  return hyper_.signal_variance * matern52(scaled_distance(a, b, hyper_.length_scales));
}

void GaussianProcess::factorise() {
  const Eigen::Index n = u_.rows();
  Eigen::MatrixXd k(n, n);
  for (Eigen::Index a = 0; a < n; ++a) {
    for (Eigen::Index b = 0; b < a; ++b) k(a, b) = k(b, a) = kernel(u_.row(a), u_.row(b));
    k(a, a) = hyper_.signal_variance + hyper_.noise_variance;
  }
  Eigen::LLT<Eigen::MatrixXd> llt = factor_with_jitter(k, hyper_.signal_variance, &jitter_);
  chol_ = llt.matrixL();
  alpha_ = llt.solve(z_);
  lml_ = -0.5 * z_.dot(alpha_) - chol_.diagonal().array().log().sum() -
         0.5 * static_cast<double>(n) * std::log(2.0 * std::numbers::pi);
}

double GaussianProcess::log_marginal_likelihood(const GpHyperparameters& h,
                                                std::vector<double>* grad) const {
  const Eigen::Index n = u_.rows(), d = u_.cols();
  Eigen::MatrixXd k(n, n);
  for (Eigen::Index a = 0; a < n; ++a) {
    for (Eigen::Index b = 0; b < a; ++b)
      k(a, b) = k(b, a) =
          h.signal_variance * matern52(scaled_distance(u_.row(a), u_.row(b), h.length_scales));
    k(a, a) = h.signal_variance + h.noise_variance;
  }
  double jitter = 0.0;
  const Eigen::LLT<Eigen::MatrixXd> llt = factor_with_jitter(k, h.signal_variance, &jitter);
  const Eigen::VectorXd alpha = llt.solve(z_);
  const Eigen::MatrixXd l = llt.matrixL();
  const double lml = -0.5 * z_.dot(alpha) - l.diagonal().array().log().sum() -
                     0.5 * static_cast<double>(n) * std::log(2.0 * std::numbers::pi);
  if (grad) {
    // d lml / d theta = tr(W dK/dtheta) / 2, W = alpha alpha' - K^-1.
    const Eigen::MatrixXd w =
        alpha * alpha.transpose() - llt.solve(Eigen::MatrixXd::Identity(n, n));
    grad->assign(static_cast<std::size_t>(d + 2), 0.0);
    double g_signal = 0.0;
    for (Eigen::Index a = 0; a < n; ++a) {
      for (Eigen::Index b = 0; b < a; ++b) {
        const double r = scaled_distance(u_.row(a), u_.row(b), h.length_scales);
        const double e = std::exp(-kSqrt5 * r);
        const double kab = h.signal_variance * (1.0 + kSqrt5 * r + 5.0 / 3.0 * r * r) * e;
        // Off-diagonal pairs count twice in the trace.
        g_signal += 2.0 * w(a, b) * kab;
        // d k / d log l_i = s2 (5/3) (1 + sqrt5 r) exp(-sqrt5 r) (du_i / l_i)^2.
        const double common =
            2.0 * w(a, b) * h.signal_variance * 5.0 / 3.0 * (1.0 + kSqrt5 * r) * e;
        for (Eigen::Index i = 0; i < d; ++i) {
          const double t = (u_(a, i) - u_(b, i)) / h.length_scales[static_cast<std::size_t>(i)];
          (*grad)[static_cast<std::size_t>(i)] += 0.5 * common * t * t;
        }
      }
      g_signal += w(a, a) * h.signal_variance;
    }
    (*grad)[static_cast<std::size_t>(d)] = 0.5 * g_signal;
    (*grad)[static_cast<std::size_t>(d + 1)] = 0.5 * w.trace() * h.noise_variance;
  }
  return lml;
}

namespace {

struct Problem {
  const GaussianProcess* gp;
  std::size_t d;
  std::size_t evaluations = 0;
  bool failed = false;
};

GpHyperparameters from_log(const double* theta, std::size_t d) {
  GpHyperparameters h;
  h.length_scales.resize(d);
  for (std::size_t i = 0; i < d; ++i) h.length_scales[i] = std::exp(theta[i]);
  h.signal_variance = std::exp(theta[d]);
  h.noise_variance = std::exp(theta[d + 1]);
  return h;
}

double negative_objective(unsigned n, const double* theta, double* grad, void* data) {
  auto* p = static_cast<Problem*>(data);
  ++p->evaluations;
  try {
    std::vector<double> g;
    const double lml = p->gp->log_marginal_likelihood(from_log(theta, p->d), grad ? &g : nullptr);
    if (grad)
      for (unsigned i = 0; i < n; ++i) grad[i] = g[i];
    return lml;
  } catch (const std::exception&) {
    // No exception may cross NLopt's C frames; stop this start and let the others decide.
    p->failed = true;
    return -std::numeric_limits<double>::max();
  }
}

}  // namespace

GaussianProcess GaussianProcess::with_hyperparameters(const Eigen::MatrixXd& x,
                                                      const Eigen::VectorXd& y,
                                                      const Eigen::VectorXd& lower,
                                                      const Eigen::VectorXd& upper,
                                                      const GpHyperparameters& hyper) {
  const Eigen::Index n = x.rows(), d = x.cols();
  if (n < 1 || d < 1) throw std::invalid_argument("gp: needs at least one observation and input");
  if (y.size() != n) throw std::invalid_argument("gp: x and y have different numbers of rows");
  if (lower.size() != d || upper.size() != d)
    throw std::invalid_argument("gp: box dimension differs from the inputs'");
  check_finite(x, "input");
  check_finite(y, "output");
  check_finite(lower, "lower bound");
  check_finite(upper, "upper bound");
  if (!((upper - lower).array() > 0.0).all())
    throw std::invalid_argument("gp: box needs lower < upper");
  if (hyper.length_scales.size() != static_cast<std::size_t>(d))
    throw std::invalid_argument("gp: one length scale per input needed");
  for (double l : hyper.length_scales)
    if (!(l > 0.0) || !std::isfinite(l)) throw std::invalid_argument("gp: length scale <= 0");
  if (!(hyper.signal_variance > 0.0) || !(hyper.noise_variance > 0.0))
    throw std::invalid_argument("gp: signal and noise variances must be > 0");

  GaussianProcess gp;
  gp.lower_ = lower;
  gp.upper_ = upper;
  gp.x_ = x;
  gp.y_ = y;
  gp.u_ = (x.rowwise() - lower.transpose()).array().rowwise() / (upper - lower).transpose().array();
  gp.y_mean_ = y.mean();
  gp.y_scale_ = 1.0;
  if (n >= 2) {
    const double sd =
        std::sqrt((y.array() - gp.y_mean_).square().sum() / static_cast<double>(n - 1));
    if (sd > 0.0) gp.y_scale_ = sd;
  }
  gp.z_ = (y.array() - gp.y_mean_) / gp.y_scale_;
  gp.hyper_ = hyper;
  gp.factorise();
  return gp;
}

GaussianProcess GaussianProcess::fit(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                     const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                     std::uint64_t seed, const GpFitOptions& o) {
  const auto d = static_cast<std::size_t>(x.cols());
  if (!(o.min_length_scale > 0.0 && o.min_length_scale < o.max_length_scale &&
        o.min_signal_variance > 0.0 && o.min_signal_variance < o.max_signal_variance &&
        o.min_noise_variance > 0.0 && o.min_noise_variance < o.max_noise_variance))
    throw std::invalid_argument("gp: hyperparameter bounds need 0 < min < max");
  auto clamp_h = [&](GpHyperparameters h) {
    for (double& l : h.length_scales) l = std::clamp(l, o.min_length_scale, o.max_length_scale);
    h.signal_variance = std::clamp(h.signal_variance, o.min_signal_variance, o.max_signal_variance);
    h.noise_variance = std::clamp(h.noise_variance, o.min_noise_variance, o.max_noise_variance);
    return h;
  };
  GpHyperparameters start{std::vector<double>(d, 0.3), 1.0, 1e-4};
  GaussianProcess gp = with_hyperparameters(x, y, lower, upper, clamp_h(start));

  std::vector<double> lo(d + 2), hi(d + 2);
  for (std::size_t i = 0; i < d; ++i) {
    lo[i] = std::log(o.min_length_scale);
    hi[i] = std::log(o.max_length_scale);
  }
  lo[d] = std::log(o.min_signal_variance);
  hi[d] = std::log(o.max_signal_variance);
  lo[d + 1] = std::log(o.min_noise_variance);
  hi[d + 1] = std::log(o.max_noise_variance);

  std::vector<GpHyperparameters> starts{clamp_h(start)};
  if (o.warm_start) {
    if (o.warm_start->length_scales.size() != d)
      throw std::invalid_argument("gp: warm start has the wrong number of length scales");
    starts.push_back(clamp_h(*o.warm_start));
  }
  detail::SplitMix64 rng(seed);
  for (int s = 0; s < o.random_starts; ++s) {
    std::vector<double> theta(d + 2);
    for (std::size_t i = 0; i < d + 2; ++i) theta[i] = rng.uniform(lo[i], hi[i]);
    starts.push_back(from_log(theta.data(), d));
  }

  GpHyperparameters best = gp.hyper_;
  double best_lml = -std::numeric_limits<double>::infinity();
  for (const GpHyperparameters& h : starts) {
    std::vector<double> theta(d + 2);
    for (std::size_t i = 0; i < d; ++i) theta[i] = std::log(h.length_scales[i]);
    theta[d] = std::log(h.signal_variance);
    theta[d + 1] = std::log(h.noise_variance);
    for (std::size_t i = 0; i < d + 2; ++i) theta[i] = std::clamp(theta[i], lo[i], hi[i]);

    Problem problem{&gp, d};
    nlopt_opt opt = nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(d + 2));
    nlopt_set_lower_bounds(opt, lo.data());
    nlopt_set_upper_bounds(opt, hi.data());
    nlopt_set_max_objective(opt, negative_objective, &problem);
    nlopt_set_maxeval(opt, o.max_evaluations);
    nlopt_set_ftol_rel(opt, 1e-9);
    nlopt_set_xtol_rel(opt, 1e-6);
    double value = -std::numeric_limits<double>::infinity();
    const nlopt_result rc = nlopt_optimize(opt, theta.data(), &value);
    nlopt_destroy(opt);
    // A start that ended in a failed factorisation or an NLopt error is not trusted; the value
    // is re-evaluated rather than taken from the optimiser.
    if (problem.failed || (rc < 0 && rc != NLOPT_ROUNDOFF_LIMITED)) continue;
    const GpHyperparameters candidate = from_log(theta.data(), d);
    double lml = -std::numeric_limits<double>::infinity();
    try {
      lml = gp.log_marginal_likelihood(candidate, nullptr);
    } catch (const std::exception&) {
      continue;
    }
    if (lml > best_lml) {
      best_lml = lml;
      best = candidate;
    }
  }
  if (!std::isfinite(best_lml)) throw std::runtime_error("gp: hyperparameter optimisation failed");
  gp.hyper_ = best;
  gp.factorise();
  return gp;
}

GpPrediction GaussianProcess::predict(const Eigen::VectorXd& x) const {
  if (x.size() != u_.cols()) throw std::invalid_argument("gp: point has the wrong dimension");
  const Eigen::VectorXd u = (x - lower_).array() / (upper_ - lower_).array();
  const Eigen::Index n = u_.rows();
  Eigen::VectorXd ks(n);
  for (Eigen::Index a = 0; a < n; ++a) ks(a) = kernel(u_.row(a), u);
  const double mean = ks.dot(alpha_);
  const Eigen::VectorXd v = chol_.triangularView<Eigen::Lower>().solve(ks);
  const double var = std::max(hyper_.signal_variance - v.squaredNorm(), 0.0);
  return {y_mean_ + y_scale_ * mean, y_scale_ * y_scale_ * var};
}

void GaussianProcess::add_observation(const Eigen::VectorXd& x, double y) {
  if (x.size() != u_.cols()) throw std::invalid_argument("gp: point has the wrong dimension");
  if (!x.allFinite() || !std::isfinite(y))
    throw std::invalid_argument("gp: non-finite observation");
  const Eigen::VectorXd u = (x - lower_).array() / (upper_ - lower_).array();
  const Eigen::Index n = u_.rows();
  Eigen::VectorXd ks(n);
  for (Eigen::Index a = 0; a < n; ++a) ks(a) = kernel(u_.row(a), u);
  const Eigen::VectorXd l = chol_.triangularView<Eigen::Lower>().solve(ks);
  // The new diagonal entry of L; the nugget keeps it positive (floor only against round-off).
  const double d2 =
      std::max(hyper_.signal_variance + hyper_.noise_variance + jitter_ - l.squaredNorm(),
               1e-12 * hyper_.signal_variance);
  Eigen::MatrixXd chol = Eigen::MatrixXd::Zero(n + 1, n + 1);
  chol.topLeftCorner(n, n) = chol_;
  chol.block(n, 0, 1, n) = l.transpose();
  chol(n, n) = std::sqrt(d2);
  chol_ = std::move(chol);

  auto append_row = [](Eigen::MatrixXd& m, const Eigen::VectorXd& row) {
    m.conservativeResize(m.rows() + 1, Eigen::NoChange);
    m.row(m.rows() - 1) = row.transpose();
  };
  append_row(x_, x);
  append_row(u_, u);
  y_.conservativeResize(n + 1);
  y_(n) = y;
  z_.conservativeResize(n + 1);
  z_(n) = (y - y_mean_) / y_scale_;
  const Eigen::VectorXd w = chol_.triangularView<Eigen::Lower>().solve(z_);
  alpha_ = chol_.transpose().triangularView<Eigen::Upper>().solve(w);
  lml_ = -0.5 * z_.dot(alpha_) - chol_.diagonal().array().log().sum() -
         0.5 * static_cast<double>(n + 1) * std::log(2.0 * std::numbers::pi);
}

nlohmann::json GaussianProcess::to_json() const {
  auto vec = [](const Eigen::VectorXd& v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  nlohmann::json xs = nlohmann::json::array();
  for (Eigen::Index r = 0; r < x_.rows(); ++r) xs.push_back(vec(x_.row(r).transpose()));
  return {{"kernel", "matern52_ard"},
          {"lower", vec(lower_)},
          {"upper", vec(upper_)},
          {"x", xs},
          {"y", vec(y_)},
          {"output_mean", y_mean_},
          {"output_scale", y_scale_},
          {"length_scales", hyper_.length_scales},
          {"signal_variance", hyper_.signal_variance},
          {"noise_variance", hyper_.noise_variance},
          {"log_marginal_likelihood", lml_}};
}

GaussianProcess GaussianProcess::from_json(const nlohmann::json& j) {
  if (j.at("kernel").get<std::string>() != "matern52_ard")
    throw std::invalid_argument("gp: unknown kernel '" + j.at("kernel").get<std::string>() + "'");
  auto vec = [](const nlohmann::json& a) {
    const auto v = a.get<std::vector<double>>();
    return Eigen::VectorXd(
        Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())));
  };
  const Eigen::VectorXd lower = vec(j.at("lower")), upper = vec(j.at("upper")), y = vec(j.at("y"));
  const auto& xs = j.at("x");
  Eigen::MatrixXd x(static_cast<Eigen::Index>(xs.size()), lower.size());
  for (std::size_t r = 0; r < xs.size(); ++r) {
    const Eigen::VectorXd row = vec(xs[r]);
    if (row.size() != lower.size()) throw std::invalid_argument("gp: stored point of wrong size");
    x.row(static_cast<Eigen::Index>(r)) = row.transpose();
  }
  GpHyperparameters h;
  j.at("length_scales").get_to(h.length_scales);
  j.at("signal_variance").get_to(h.signal_variance);
  j.at("noise_variance").get_to(h.noise_variance);
  GaussianProcess gp = with_hyperparameters(x, y, lower, upper, h);
  // Keep the stored output scaling: after Kriging-believer additions it is not the data's own.
  gp.y_mean_ = j.at("output_mean").get<double>();
  gp.y_scale_ = j.at("output_scale").get<double>();
  if (!(gp.y_scale_ > 0.0)) throw std::invalid_argument("gp: output_scale must be > 0");
  gp.z_ = (y.array() - gp.y_mean_) / gp.y_scale_;
  gp.factorise();
  return gp;
}

}  // namespace tetragel::calibrate
