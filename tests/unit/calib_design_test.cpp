// Two-level full factorial designs: standard (Yates) order, exact bounds, balance and
// orthogonality of the coded columns, the coded <-> natural map, and fixing parameters at
// mid-range after screening (paper Table 2, §3.3).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "orchestrator/calibrate/design.h"

namespace tetragel::calibrate {
namespace {

// "x0", "x1", ... (built with snprintf: GCC 12 reports a false -Wrestrict on "x" + to_string).
std::string indexed_name(char prefix, int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%c%d", prefix, i);
  return buf;
}

std::vector<Parameter> table2() {
  return {{"h11", 10.0, 1000.0},  {"h22", 0.1, 15.0},     {"h12", 0.0, 5.0},
          {"s_eq11", 1.93, 2.00}, {"s_eq22", 1.93, 2.00}, {"s_eq12", 1.93, 2.00},
          {"s_max", 2.00, 2.15}};
}

TEST(FullFactorial, IsInStandardOrderWithTheFirstFactorFastest) {
  const std::vector<Parameter> p{{"A", 0.0, 1.0}, {"B", 10.0, 20.0}, {"C", -2.0, 2.0}};
  const FactorialDesign d = full_factorial(p);
  ASSERT_EQ(d.runs(), 8u);
  // (1), a, b, ab, c, ac, bc, abc
  const std::vector<std::vector<double>> expected{{-1, -1, -1}, {1, -1, -1}, {-1, 1, -1},
                                                  {1, 1, -1},   {-1, -1, 1}, {1, -1, 1},
                                                  {-1, 1, 1},   {1, 1, 1}};
  EXPECT_EQ(d.coded, expected);
  EXPECT_EQ(d.natural[0], (Point{0.0, 10.0, -2.0}));
  EXPECT_EQ(d.natural[5], (Point{1.0, 10.0, 2.0}));
  EXPECT_EQ(d.natural[7], (Point{1.0, 20.0, 2.0}));
}

TEST(FullFactorial, Table2GivesA128RunBalancedOrthogonalDesignAtTheExactBounds) {
  const auto p = table2();
  const FactorialDesign d = full_factorial(p);
  ASSERT_EQ(d.runs(), 128u);
  std::set<std::vector<double>> distinct(d.coded.begin(), d.coded.end());
  EXPECT_EQ(distinct.size(), 128u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    double sum = 0.0;
    for (std::size_t j = 0; j < p.size(); ++j) {
      double dot = 0.0;
      for (const auto& run : d.coded) dot += run[i] * run[j];
      EXPECT_EQ(dot, i == j ? 128.0 : 0.0) << i << "," << j;
    }
    for (std::size_t r = 0; r < d.runs(); ++r) {
      sum += d.coded[r][i];
      // Bounds exactly, not mid + half * c with its rounding.
      EXPECT_EQ(d.natural[r][i], d.coded[r][i] > 0 ? p[i].max : p[i].min);
    }
    EXPECT_EQ(sum, 0.0);
  }
}

TEST(FullFactorial, RejectsInvalidParameters) {
  EXPECT_THROW(full_factorial(std::vector<Parameter>{}), std::invalid_argument);
  EXPECT_THROW(full_factorial(std::vector<Parameter>{{"a", 1.0, 1.0}}), std::invalid_argument);
  EXPECT_THROW(full_factorial(std::vector<Parameter>{{"a", 0.0, 1.0}, {"a", 0.0, 2.0}}),
               std::invalid_argument);
  EXPECT_THROW(full_factorial(std::vector<Parameter>{{"", 0.0, 1.0}}), std::invalid_argument);
  std::vector<Parameter> many;
  for (int i = 0; i < 21; ++i) many.push_back({indexed_name('p', i), 0.0, 1.0});
  EXPECT_THROW(full_factorial(many), std::invalid_argument);
}

TEST(Coding, MapsTheBoundsToPlusMinusOneAndRoundTrips) {
  const Parameter h11{"h11", 10.0, 1000.0};
  EXPECT_DOUBLE_EQ(to_natural(-1.0, h11), 10.0);
  EXPECT_DOUBLE_EQ(to_natural(1.0, h11), 1000.0);
  EXPECT_DOUBLE_EQ(to_natural(0.0, h11), 505.0);
  EXPECT_DOUBLE_EQ(to_coded(233.0, h11), (233.0 - 505.0) / 495.0);
  const auto p = table2();
  const Point x{233.0, 5.12, 1.98, 1.98, 1.97, 1.97, 2.10};  // Table 3a
  const Point back = to_natural(to_coded(x, p), p);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(back[i], x[i], 1e-12 * std::abs(x[i]));
  EXPECT_THROW(to_coded(Point{1.0}, p), std::invalid_argument);
}

TEST(Subspace, FixesTheNonSignificantParametersAtMidRange) {
  const auto p = table2();
  const std::vector<std::string> keep{"s_max", "h11", "h22", "h12", "s_eq11"};
  const Subspace s = fix_at_mid_range(p, keep);
  EXPECT_EQ(s.active, (std::vector<std::size_t>{0, 1, 2, 3, 6}));  // original order
  ASSERT_EQ(s.active_parameters().size(), 5u);
  EXPECT_EQ(s.active_parameters()[4].name, "s_max");
  const Point full = s.embed(Point{233.0, 5.12, 1.98, 1.98, 2.10});
  // The paper: s_eq,22 = s_eq,12 = 1.965, the middle of [1.93, 2.00].
  EXPECT_DOUBLE_EQ(full[4], 1.965);
  EXPECT_DOUBLE_EQ(full[5], 1.965);
  EXPECT_EQ(full[0], 233.0);
  EXPECT_EQ(full[6], 2.10);
  EXPECT_EQ(s.project(full), (Point{233.0, 5.12, 1.98, 1.98, 2.10}));
  EXPECT_THROW(s.embed(Point{1.0}), std::invalid_argument);
  EXPECT_THROW(fix_at_mid_range(p, std::vector<std::string>{"h33"}), std::invalid_argument);
}

TEST(Parameter, JsonRoundTrip) {
  const Parameter p{"s_max", 2.0, 2.15};
  const Parameter q = nlohmann::json(p).get<Parameter>();
  EXPECT_EQ(q.name, p.name);
  EXPECT_EQ(q.min, p.min);
  EXPECT_EQ(q.max, p.max);
  EXPECT_FALSE(q.log_scale);
  const Parameter k{"drainage.permeability_m2", 1e-17, 1e-14, true};
  EXPECT_EQ(nlohmann::json(k).at("scale"), "log");
  EXPECT_TRUE(nlohmann::json(k).get<Parameter>().log_scale);
}

// A permeability over three decades, searched in log10 beside a linear parameter.
std::vector<Parameter> log_and_linear() {
  return {{"k", 1e-17, 1e-14, true}, {"h11", 100.0, 300.0}};
}

TEST(SearchSpace, IsLog10OfALogScaledParameterAndLeavesTheOthers) {
  const std::vector<Parameter> s = search_space(log_and_linear());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0].min, -17.0);
  EXPECT_DOUBLE_EQ(s[0].max, -14.0);
  EXPECT_FALSE(s[0].log_scale);  // the search space itself is linear
  EXPECT_EQ(s[1].min, 100.0);
  EXPECT_EQ(s[1].max, 300.0);
  const auto p = log_and_linear();
  const Point x{3.3e-16, 233.0};
  const Point back = from_search(to_search(x, p), p);
  EXPECT_NEAR(back[0], x[0], 1e-12 * x[0]);
  EXPECT_EQ(back[1], x[1]);
  EXPECT_NEAR(to_search(1e-16, p[0]), -16.0, 1e-12);
}

TEST(SearchSpace, TheFactorialRunsAtTheExactBoundsAndTheMidRangeIsTheGeometricMean) {
  const auto p = log_and_linear();
  const FactorialDesign d = full_factorial(search_space(p));
  ASSERT_EQ(d.runs(), 4u);
  // Not 10^log10(1e-17), which need not round back to 1e-17.
  EXPECT_EQ(from_search(d.natural[0], p), (Point{1e-17, 100.0}));
  EXPECT_EQ(from_search(d.natural[3], p), (Point{1e-14, 300.0}));
  const Subspace sub = fix_at_mid_range(search_space(p), std::vector<std::string>{"h11"});
  EXPECT_NEAR(from_search(sub.full_values[0], p[0]), std::sqrt(1e-17 * 1e-14), 1e-28);
}

TEST(SearchSpace, ALatinHypercubeInItSpreadsOverTheDecades) {
  // Three strata of one decade each: one point per decade, at each decade's log-centre. On the
  // linear scale all three would lie above 1.6e-15.
  const auto p = log_and_linear();
  std::set<long> decades;
  for (const Point& u : latin_hypercube(search_space(p), 3, 1)) {
    const double k = from_search(u, p)[0];
    EXPECT_NEAR(std::log10(k) - std::floor(std::log10(k)), 0.5, 1e-9) << k;
    decades.insert(static_cast<long>(std::floor(std::log10(k))));
  }
  EXPECT_EQ(decades, (std::set<long>{-17, -16, -15}));
}

TEST(SearchSpace, ALogScaledParameterNeedsAPositiveLowerBound) {
  EXPECT_THROW(search_space(std::vector<Parameter>{{"k", 0.0, 1e-14, true}}),
               std::invalid_argument);
  EXPECT_THROW(validate(std::vector<Parameter>{{"k", -1.0, 1.0, true}}), std::invalid_argument);
  EXPECT_NO_THROW(validate(std::vector<Parameter>{{"k", -1.0, 1.0, false}}));
}

}  // namespace
}  // namespace tetragel::calibrate
