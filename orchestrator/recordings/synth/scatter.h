#pragma once
// Replicate-to-replicate scatter of bead stiffness for synthetic sets. Replicate i multiplies
// the truth by a strain-dependent log-normal factor,
//   F_i(eps) = F(eps) exp(alpha_i + beta_i eps - v(eps)/2),
// (alpha, beta) jointly normal with zero mean, so ln F_i has variance
//   v(eps) = s_a^2 + 2 rho s_a s_b eps + s_b^2 eps^2
// and the replicate mean stays at F (the -v/2 term). The force CV at strain eps is then
// sqrt(exp(v) - 1). One stated CV gives s_b = 0 (the same CV at every strain); three CVs at
// three strains fix s_a, s_b and rho — the paper's experiment: CV 0.141, 0.0703, 0.0634 at
// eps = 0.2, 0.4, 0.5, which falls with strain and needs rho close to -1.
#include <nlohmann/json.hpp>
#include <random>
#include <utility>
#include <vector>

namespace tetragel::recordings {

struct StiffnessScatter {
  double sigma_alpha = 0.0;
  double sigma_beta = 0.0;
  double correlation = 0.0;

  double log_variance(double strain) const;
  double cv(double strain) const;
  nlohmann::json to_json() const;
};

struct StiffnessDraw {
  double alpha = 0.0;
  double beta = 0.0;
  // The factor exp(alpha + beta eps - v(eps)/2).
  double factor(const StiffnessScatter& scatter, double strain) const;
};

StiffnessDraw draw_stiffness(const StiffnessScatter& scatter, std::mt19937_64& rng);

// The beads of one rate: a diameter and a stiffness draw each. With `match_moments` the
// standard-normal draws behind them (three per bead) are centred and whitened across the n
// beads before use, so the sample mean and sd of the diameters, the sample covariance of
// (alpha, beta) and their sample correlation with the diameters (zero) are exactly the stated
// ones: the set then reproduces the stated mean curve and CV at every strain rather than one
// random realisation of them. Needs n >= 4 (three dimensions plus the mean); fewer beads are
// drawn independently.
struct BeadDraw {
  double diameter_mm = 0.0;
  StiffnessDraw stiffness;
};
std::vector<BeadDraw> draw_beads(double diameter_mean_mm, double diameter_sd_mm,
                                 const StiffnessScatter& scatter, std::size_t n, bool match_moments,
                                 std::mt19937_64& rng);

// Solves the scatter for 1, 2 or 3 (strain, CV) targets; `other_log_variance` is the part of
// var(ln F) that other sources already contribute at every strain (bead-size scatter: force
// ~ d^2 gives 4 var(ln d)). Two targets are met with rho = -1 or +1 (the sign that fits).
// Throws std::invalid_argument when the targets cannot be met (a CV below what the other
// sources give, or three CVs that need |rho| > 1).
StiffnessScatter scatter_from_cv(const std::vector<std::pair<double, double>>& targets,
                                 double other_log_variance);

}  // namespace tetragel::recordings
