// Two-level full factorial designs: standard (Yates) order, exact bounds, balance and
// orthogonality of the coded columns, the coded <-> natural map, and fixing parameters at
// mid-range after screening (paper Table 2, §3.3).
#include <gtest/gtest.h>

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
}

}  // namespace
}  // namespace tetragel::calibrate
