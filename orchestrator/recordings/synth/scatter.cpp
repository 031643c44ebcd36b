#include "orchestrator/recordings/synth/scatter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tetragel::recordings {

double StiffnessScatter::log_variance(double eps) const {
  return sigma_alpha * sigma_alpha + 2.0 * correlation * sigma_alpha * sigma_beta * eps +
         sigma_beta * sigma_beta * eps * eps;
}

double StiffnessScatter::cv(double eps) const {
  return std::sqrt(std::expm1(std::max(0.0, log_variance(eps))));
}

nlohmann::json StiffnessScatter::to_json() const {
  return {{"model", "F_i = F exp(alpha + beta eps - v(eps)/2), (alpha, beta) ~ N(0, Sigma)"},
          {"sigma_alpha", sigma_alpha},
          {"sigma_beta", sigma_beta},
          {"correlation", correlation}};
}

double StiffnessDraw::factor(const StiffnessScatter& scatter, double eps) const {
  return std::exp(alpha + beta * eps - 0.5 * scatter.log_variance(eps));
}

StiffnessDraw draw_stiffness(const StiffnessScatter& s, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  const double z1 = normal(rng);
  const double z2 = normal(rng);
  const double rho = s.correlation;
  return {s.sigma_alpha * z1,
          s.sigma_beta * (rho * z1 + std::sqrt(std::max(0.0, 1.0 - rho * rho)) * z2)};
}

std::vector<BeadDraw> draw_beads(double d_mean, double d_sd, const StiffnessScatter& s,
                                 std::size_t n, bool match_moments, std::mt19937_64& rng) {
  constexpr std::size_t kDims = 3;  // diameter, alpha, beta
  std::normal_distribution<double> normal;
  std::vector<std::array<double, kDims>> z(n);
  for (auto& row : z) {
    for (double& v : row) v = normal(rng);
  }
  if (match_moments && n > kDims) {
    std::array<double, kDims> mean{};
    for (const auto& row : z) {
      for (std::size_t j = 0; j < kDims; ++j) mean[j] += row[j] / static_cast<double>(n);
    }
    std::array<std::array<double, kDims>, kDims> cov{};
    for (auto& row : z) {
      for (std::size_t j = 0; j < kDims; ++j) row[j] -= mean[j];
      for (std::size_t j = 0; j < kDims; ++j) {
        for (std::size_t k = 0; k < kDims; ++k) {
          cov[j][k] += row[j] * row[k] / static_cast<double>(n - 1);
        }
      }
    }
    // Cholesky factor L of the sample covariance; w = L^-1 z has identity sample covariance.
    std::array<std::array<double, kDims>, kDims> l{};
    for (std::size_t j = 0; j < kDims; ++j) {
      for (std::size_t k = 0; k <= j; ++k) {
        double sum = cov[j][k];
        for (std::size_t m = 0; m < k; ++m) sum -= l[j][m] * l[k][m];
        l[j][k] = j == k ? std::sqrt(std::max(sum, 1e-300)) : sum / l[k][k];
      }
    }
    for (auto& row : z) {
      for (std::size_t j = 0; j < kDims; ++j) {
        double sum = row[j];
        for (std::size_t m = 0; m < j; ++m) sum -= l[j][m] * row[m];
        row[j] = sum / l[j][j];
      }
    }
  }
  const double rho = s.correlation;
  std::vector<BeadDraw> out;
  for (const auto& row : z) {
    out.push_back(
        {d_mean + d_sd * row[0],
         {s.sigma_alpha * row[1],
          s.sigma_beta * (rho * row[1] + std::sqrt(std::max(0.0, 1.0 - rho * rho)) * row[2])}});
  }
  return out;
}

StiffnessScatter scatter_from_cv(const std::vector<std::pair<double, double>>& targets,
                                 double other) {
  if (targets.empty() || targets.size() > 3) {
    throw std::invalid_argument("give one, two or three (strain, CV) targets");
  }
  std::vector<double> e, v;
  for (const auto& [strain, cv] : targets) {
    if (!(cv >= 0.0)) throw std::invalid_argument("a CV must be non-negative");
    const double needed = std::log1p(cv * cv) - other;
    if (needed < 0.0) {
      throw std::invalid_argument("CV " + std::to_string(cv) + " at strain " +
                                  std::to_string(strain) +
                                  " is below what the diameter scatter alone gives");
    }
    e.push_back(strain);
    v.push_back(needed);
  }
  StiffnessScatter s;
  if (targets.size() == 1) {
    s.sigma_alpha = std::sqrt(v[0]);
    return s;
  }
  if (targets.size() == 2) {
    // sd(eps) = |s_a + c eps| linear between the two targets, c = rho s_b.
    const double s1 = std::sqrt(v[0]), s2 = std::sqrt(v[1]);
    if (e[1] == e[0]) throw std::invalid_argument("the two target strains must differ");
    const double slope = (s2 - s1) / (e[1] - e[0]);
    const double intercept = s1 - slope * e[0];
    if (intercept < 0.0)
      throw std::invalid_argument("the two CV targets need a negative intercept");
    s.sigma_alpha = intercept;
    s.sigma_beta = std::abs(slope);
    s.correlation = slope < 0.0 ? -1.0 : 1.0;
    return s;
  }
  // v(eps) = A + B eps + C eps^2 through three points (Lagrange), then A = s_a^2,
  // B = 2 rho s_a s_b, C = s_b^2.
  double A = 0.0, B = 0.0, C = 0.0;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const double denominator = (e[i] - e[j]) * (e[i] - e[k]);
    if (denominator == 0.0) throw std::invalid_argument("the three target strains must differ");
    const double w = v[i] / denominator;
    C += w;
    B -= w * (e[j] + e[k]);
    A += w * e[j] * e[k];
  }
  if (A < 0.0 || C < 0.0) {
    throw std::invalid_argument("the CV targets need a negative variance term");
  }
  s.sigma_alpha = std::sqrt(A);
  s.sigma_beta = std::sqrt(C);
  s.correlation =
      (s.sigma_alpha > 0.0 && s.sigma_beta > 0.0) ? B / (2.0 * s.sigma_alpha * s.sigma_beta) : 0.0;
  if (std::abs(s.correlation) > 1.0 + 1e-12) {
    throw std::invalid_argument("the CV targets need a correlation of " +
                                std::to_string(s.correlation) + " (|rho| <= 1)");
  }
  s.correlation = std::clamp(s.correlation, -1.0, 1.0);
  return s;
}

}  // namespace tetragel::recordings
