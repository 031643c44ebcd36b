#pragma once
// ANOVA of main effects and two-factor interactions for a two-level design in which some runs
// failed (stage 2 of a calibration, paper §2.2.2).
//
// The response is regressed by least squares on the coded factors:
//   y = b0 + sum_i b_i x_i + sum_{i<j} b_ij x_i x_j + e,   x = +-1 (0 at a centre point),
// over the runs that have a response. Each term has one degree of freedom; its F = MS / MS_res
// and p = P(F(1, df_res) > F).
//
// Sums of squares: Type III by default (each term's reduction in the residual sum of squares when
// it is added last, given every other term). Because the coding is +-1 (sum to zero), the
// hypothesis a Type III row tests, b = 0, is the one of the balanced design: the effect averaged
// with equal weight over the other factors' levels. It does not depend on which runs happened to
// fail; Type II's main-effect hypotheses are weighted by the surviving cell counts and so do. Type
// II (a main effect given every term that does not contain it) is available for comparison. On a
// complete 2^k design both equal the classical SS = N effect^2 / 4, effect = 2 b.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "orchestrator/calibrate/design.h"

namespace tetragel::calibrate {

enum class SumOfSquares { kTypeII, kTypeIII };

struct AnovaTerm {
  std::string name;                  // "h11" or "h11:s_max"
  std::vector<std::size_t> factors;  // one index (main effect) or two (interaction)
  double coefficient = 0.0;          // b, per coded unit
  double effect = 0.0;               // 2 b: mean response at +1 minus at -1
  double ss = 0.0;
  std::size_t df = 1;
  double ms = 0.0;
  double f = 0.0;
  double p = 0.0;
};

struct AnovaTable {
  SumOfSquares type = SumOfSquares::kTypeIII;
  std::vector<std::string> factors;
  std::size_t runs = 0;     // runs in the design
  std::size_t missing = 0;  // runs without a response (failed)
  double intercept = 0.0;
  std::vector<AnovaTerm> terms;  // main effects in factor order, then (i, j) with i < j
  double ss_residual = 0.0;
  std::size_t df_residual = 0;
  double ms_residual = 0.0;
  double ss_total = 0.0;  // corrected, over the runs with a response
  double r_squared = 0.0;
};
void to_json(nlohmann::json& j, const AnovaTable& t);
void from_json(const nlohmann::json& j, AnovaTable& t);

// coded: run x factor (levels in [-1, 1]); response: one entry per run, nullopt for a failed
// run. Throws std::invalid_argument on mismatched sizes or non-finite values, and
// std::domain_error when the runs with a response leave no residual degree of freedom or do not
// separate the terms (the model matrix is rank deficient).
AnovaTable anova_two_factor(std::span<const std::vector<double>> coded,
                            std::span<const std::string> factor_names,
                            std::span<const std::optional<double>> response,
                            SumOfSquares type = SumOfSquares::kTypeIII);
AnovaTable anova_two_factor(const FactorialDesign& design,
                            std::span<const std::optional<double>> response,
                            SumOfSquares type = SumOfSquares::kTypeIII);

// Names of the factors with p <= alpha in a main effect or in any interaction, in factor order.
std::vector<std::string> significant_parameters(const AnovaTable& table, double alpha = 0.05);

// A fixed-width text rendering of the table (term, effect, SS, df, MS, F, p).
std::string format_table(const AnovaTable& table);

}  // namespace tetragel::calibrate
