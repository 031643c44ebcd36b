// ANOVA of main effects and two-factor interactions on a 2^k design with failed runs.
//  * Complete design: Montgomery, Design and Analysis of Experiments (Example 6.2, the
//    unreplicated 2^4 pilot-plant filtration-rate experiment): the published effect estimates
//    and sums of squares; with main effects and two-factor interactions in the model the three-
//    and four-factor interactions form the residual (their published SS add to 127.8125, 5 df).
//  * Unbalanced design: a constructed 2^5 response with 6 of 32 runs missing, against values from
//    tests/unit/fixtures/anova_reference.py (numpy least squares, scipy F distribution; Type III
//    there by the Wald form b^2 / [(X'X)^-1]_jj, not by refitting as here).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "orchestrator/calibrate/anova.h"

namespace tetragel::calibrate {
namespace {

// "x0", "x1", ... (built with snprintf: GCC 12 reports a false -Wrestrict on "x" + to_string).
std::string indexed_name(char prefix, int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%c%d", prefix, i);
  return buf;
}

nlohmann::json fixture(const std::string& name) {
  std::ifstream in(std::string(TETRAGEL_SOURCE_DIR) + "/tests/unit/fixtures/anova_reference.json");
  EXPECT_TRUE(in.good());
  return nlohmann::json::parse(in).at(name);
}

std::vector<std::optional<double>> responses(const nlohmann::json& f) {
  std::vector<std::optional<double>> y;
  for (double v : f.at("response").get<std::vector<double>>()) y.emplace_back(v);
  for (std::size_t r : f.at("missing").get<std::vector<std::size_t>>()) y[r].reset();
  return y;
}

std::vector<Parameter> factors(const nlohmann::json& f) {
  std::vector<Parameter> p;
  for (const auto& n : f.at("names")) p.push_back({n.get<std::string>(), -1.0, 1.0});
  return p;
}

const AnovaTerm& term(const AnovaTable& t, const std::string& name) {
  for (const AnovaTerm& x : t.terms)
    if (x.name == name) return x;
  throw std::out_of_range(name);
}

void expect_rel(double actual, double expected, double rel, const std::string& what) {
  EXPECT_NEAR(actual, expected, rel * std::max(std::abs(expected), 1e-300)) << what;
}

TEST(Anova, CompleteDesignReproducesMontgomerysFiltrationRateEffects) {
  const nlohmann::json f = fixture("montgomery_filtration");
  const FactorialDesign d = full_factorial(factors(f));
  const auto y = responses(f);
  // Published effect estimates and sums of squares (Montgomery, Example 6.2).
  const std::vector<std::tuple<std::string, double, double>> published{
      {"A", 21.625, 1870.5625},   {"B", 3.125, 39.0625},   {"C", 9.875, 390.0625},
      {"D", 14.625, 855.5625},    {"A:B", 0.125, 0.0625},  {"A:C", -18.125, 1314.0625},
      {"A:D", 16.625, 1105.5625}, {"B:C", 2.375, 22.5625}, {"B:D", -0.375, 0.5625},
      {"C:D", -1.125, 5.0625}};
  for (SumOfSquares type : {SumOfSquares::kTypeIII, SumOfSquares::kTypeII}) {
    const AnovaTable t = anova_two_factor(d, y, type);
    EXPECT_EQ(t.missing, 0u);
    ASSERT_EQ(t.terms.size(), 10u);
    for (const auto& [name, effect, ss] : published) {
      EXPECT_NEAR(term(t, name).effect, effect, 1e-10) << name;
      EXPECT_NEAR(term(t, name).ss, ss, 1e-8) << name;
      EXPECT_NEAR(term(t, name).ss, 16.0 * effect * effect / 4.0, 1e-8) << name;
    }
    // ABC + ABD + ACD + BCD + ABCD = 14.0625 + 68.0625 + 10.5625 + 27.5625 + 7.5625.
    EXPECT_NEAR(t.ss_residual, 127.8125, 1e-8);
    EXPECT_EQ(t.df_residual, 5u);
    EXPECT_NEAR(t.ss_total, 5730.9375, 1e-8);
    EXPECT_NEAR(t.intercept, 70.0625, 1e-10);
    for (const auto& ref : f.at("terms")) {
      const AnovaTerm& x = term(t, ref.at("term").get<std::string>());
      expect_rel(x.f, ref.at("type3").at("f").get<double>(), 1e-9, x.name + " F");
      expect_rel(x.p, ref.at("type3").at("p").get<double>(), 1e-8, x.name + " p");
    }
    // A, C, D and the AC, AD interactions are significant; B is not, in no term.
    EXPECT_EQ(significant_parameters(t), (std::vector<std::string>{"A", "C", "D"}));
    EXPECT_LT(term(t, "A:C").p, 0.05);
    EXPECT_GT(term(t, "B").p, 0.05);
  }
}

TEST(Anova, UnbalancedDesignMatchesTheIndependentReference) {
  const nlohmann::json f = fixture("unbalanced_2p5");
  const FactorialDesign d = full_factorial(factors(f));
  const auto y = responses(f);
  for (const auto& [type, key] :
       {std::pair{SumOfSquares::kTypeIII, "type3"}, std::pair{SumOfSquares::kTypeII, "type2"}}) {
    const AnovaTable t = anova_two_factor(d, y, type);
    EXPECT_EQ(t.runs, 32u);
    EXPECT_EQ(t.missing, 6u);
    EXPECT_EQ(t.df_residual, f.at("df_residual").get<std::size_t>());
    expect_rel(t.ss_residual, f.at("ss_residual").get<double>(), 1e-9, "SS residual");
    expect_rel(t.ss_total, f.at("ss_total").get<double>(), 1e-12, "SS total");
    expect_rel(t.intercept, f.at("intercept").get<double>(), 1e-10, "intercept");
    ASSERT_EQ(t.terms.size(), f.at("terms").size());
    for (std::size_t i = 0; i < t.terms.size(); ++i) {
      const auto& ref = f.at("terms")[i];
      const AnovaTerm& x = t.terms[i];
      ASSERT_EQ(x.name, ref.at("term").get<std::string>());
      expect_rel(x.coefficient, ref.at("coefficient").get<double>(), 1e-9, x.name);
      expect_rel(x.effect, ref.at("effect").get<double>(), 1e-9, x.name);
      expect_rel(x.ss, ref.at(key).at("ss").get<double>(), 1e-7, x.name + " SS");
      expect_rel(x.f, ref.at(key).at("f").get<double>(), 1e-7, x.name + " F");
      expect_rel(x.p, ref.at(key).at("p").get<double>(), 1e-6, x.name + " p");
      EXPECT_EQ(x.df, 1u);
      EXPECT_DOUBLE_EQ(x.ms, x.ss);
    }
    // The constructed response has effects of h11, s_max, h11:s_max and h22.
    EXPECT_EQ(significant_parameters(t), (std::vector<std::string>{"h11", "h22", "smax"}));
  }
  // With runs missing the two types differ (the fixture shows it, so the test can tell them
  // apart): main effects only; interactions are the same under both.
  const AnovaTable t3 = anova_two_factor(d, y, SumOfSquares::kTypeIII);
  const AnovaTable t2 = anova_two_factor(d, y, SumOfSquares::kTypeII);
  EXPECT_GT(std::abs(term(t2, "smax").ss - term(t3, "smax").ss), 1.0);
  EXPECT_EQ(term(t2, "h11:smax").ss, term(t3, "h11:smax").ss);
}

TEST(Anova, SignificanceFollowsAlpha) {
  const nlohmann::json f = fixture("unbalanced_2p5");
  const AnovaTable t = anova_two_factor(full_factorial(factors(f)), responses(f));
  // h12:smax has p = 0.085: in at alpha 0.1 (bringing h12 in), out at 0.05.
  EXPECT_EQ(significant_parameters(t, 0.1),
            (std::vector<std::string>{"h11", "h22", "h12", "smax"}));
  EXPECT_TRUE(significant_parameters(t, 1e-12).empty());
}

TEST(Anova, NeedsResidualDegreesOfFreedom) {
  const std::vector<Parameter> p{{"a", 0, 1}, {"b", 0, 1}, {"c", 0, 1}};
  const FactorialDesign d = full_factorial(p);  // 8 runs, 7 model terms
  std::vector<std::optional<double>> y{1, 2, 3, 4, 5, 6, 7, 9};
  EXPECT_EQ(anova_two_factor(d, y).df_residual, 1u);
  y[3].reset();
  try {
    anova_two_factor(d, y);
    FAIL() << "expected domain_error";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("no residual degree of freedom"), std::string::npos);
  }
}

TEST(Anova, RejectsRunsThatDoNotSeparateTheTerms) {
  std::vector<Parameter> p;
  for (int i = 0; i < 6; ++i) p.push_back({indexed_name('x', i), 0, 1});
  const FactorialDesign d = full_factorial(p);  // 64 runs, 22 terms
  std::vector<std::optional<double>> y(d.runs());
  for (std::size_t r = 0; r < d.runs(); ++r)
    if (d.coded[r][0] < 0) y[r] = static_cast<double>(r % 7);  // x0 never at its high level
  try {
    anova_two_factor(d, y);
    FAIL() << "expected domain_error";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("do not separate"), std::string::npos);
  }
}

TEST(Anova, RejectsMismatchedAndNonFiniteInput) {
  const FactorialDesign d = full_factorial(std::vector<Parameter>{{"a", 0, 1}, {"b", 0, 1}});
  EXPECT_THROW(anova_two_factor(d, std::vector<std::optional<double>>{1, 2, 3}),
               std::invalid_argument);
  EXPECT_THROW(anova_two_factor(d, std::vector<std::optional<double>>{1, 2, 3, NAN}),
               std::invalid_argument);
}

TEST(Anova, CentrePointsAddResidualDegreesOfFreedom) {
  const nlohmann::json f = fixture("montgomery_filtration");
  FactorialDesign d = full_factorial(factors(f));
  auto y = responses(f);
  for (double v : {70.0, 72.0, 69.0}) {
    d.coded.push_back({0, 0, 0, 0});
    d.natural.push_back({0, 0, 0, 0});
    y.emplace_back(v);
  }
  const AnovaTable t = anova_two_factor(d, y);
  EXPECT_EQ(t.df_residual, 8u);
  // Centre points do not change the factorial effects of an orthogonal design.
  EXPECT_NEAR(term(t, "A").effect, 21.625, 1e-10);
  EXPECT_NEAR(term(t, "A").ss, 1870.5625, 1e-8);
}

TEST(Anova, TableRoundTripsThroughJsonAndPrints) {
  const nlohmann::json f = fixture("unbalanced_2p5");
  const AnovaTable t =
      anova_two_factor(full_factorial(factors(f)), responses(f), SumOfSquares::kTypeII);
  const nlohmann::json j = t;
  EXPECT_EQ(j.at("sum_of_squares"), "type II");
  const AnovaTable back = nlohmann::json::parse(j.dump()).get<AnovaTable>();
  EXPECT_EQ(back.type, t.type);
  EXPECT_EQ(back.factors, t.factors);
  EXPECT_EQ(back.missing, 6u);
  ASSERT_EQ(back.terms.size(), t.terms.size());
  for (std::size_t i = 0; i < t.terms.size(); ++i) {
    EXPECT_EQ(back.terms[i].name, t.terms[i].name);
    EXPECT_EQ(back.terms[i].factors, t.terms[i].factors);
    EXPECT_EQ(back.terms[i].ss, t.terms[i].ss);
    EXPECT_EQ(back.terms[i].p, t.terms[i].p);
  }
  EXPECT_EQ(back.ss_residual, t.ss_residual);
  EXPECT_EQ(back.df_residual, t.df_residual);
  const std::string text = format_table(t);
  EXPECT_NE(text.find("h11:smax"), std::string::npos);
  EXPECT_NE(text.find("26 of 32 runs"), std::string::npos);
}

}  // namespace
}  // namespace tetragel::calibrate
