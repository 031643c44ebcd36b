// The shared test helpers (tests/support/) against hand-computed values: a comparison that is
// wrong would make every test that uses it meaningless.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "tests/support/compare.h"
#include "tests/support/numeric.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

TEST(SupportCompare, RelativeError) {
  EXPECT_NEAR(relative_error(1.1, 1.0), 0.1, 1e-15);
  EXPECT_NEAR(relative_error(-2.2, -2.0), 0.1, 1e-15);
  EXPECT_DOUBLE_EQ(relative_error(3.0, -3.0), 2.0);
  // Against zero the error is absolute.
  EXPECT_DOUBLE_EQ(relative_error(1e-20, 0.0), 1e-20);
  EXPECT_DOUBLE_EQ(relative_error(0.0, 0.0), 0.0);
}

TEST(SupportCompare, RelativelyNearPassesInsideAndFailsOutside) {
  EXPECT_TRUE(RelativelyNear(1.0 + 1e-10, 1.0, 2e-10));
  EXPECT_FALSE(RelativelyNear(1.0 + 1e-9, 1.0, 2e-10));
  EXPECT_FALSE(RelativelyNear(-1.0, 1.0, 1.0));  // error 2
  EXPECT_TRUE(RelativelyNear(-1.0, 1.0, 2.0));   // boundary is inclusive
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(RelativelyNear(nan, 1.0, 1e300));
  EXPECT_FALSE(RelativelyNear(1.0, nan, 1e300));
  const auto failure = RelativelyNear(2.0, 1.0, 0.5);
  EXPECT_NE(std::string(failure.message()).find("relative error 1"), std::string::npos)
      << failure.message();
}

TEST(SupportCompare, MaxDistanceAndNorm) {
  const std::vector<Vec3> a{{0, 0, 0}, {1, 1, 1}};
  const std::vector<Vec3> b{{3, 4, 0}, {1, 1, 2}};
  EXPECT_DOUBLE_EQ(max_distance(a, b), 5.0);
  EXPECT_DOUBLE_EQ(max_distance(a, a), 0.0);
  EXPECT_DOUBLE_EQ(max_norm(b), 5.0);
  EXPECT_THROW(max_distance(a, {{0, 0, 0}}), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(max_distance(a, {{0, 0, 0}, {nan, 0, 0}})));
  EXPECT_TRUE(std::isnan(max_distance({{nan, 0, 0}, {1, 1, 1}}, a)));
}

TEST(SupportNumeric, CentralDerivative) {
  // Exact (to round-off) for polynomials up to degree 4.
  auto quartic = [](double x) { return 3 * x * x * x * x - x * x + 2; };
  EXPECT_TRUE(
      RelativelyNear(central_derivative(quartic, 1.5, 0.1), 12 * 1.5 * 1.5 * 1.5 - 3, 1e-13));
  // sin at h = 1e-2: truncation error h^4/30 ~ 3e-10.
  EXPECT_NEAR(central_derivative([](double x) { return std::sin(x); }, 0.7, 1e-2), std::cos(0.7),
              1e-9);
}

TEST(SupportNumeric, FindRoot) {
  const double r = find_root([](double x) { return x * x - 2.0; }, 0.0, 2.0);
  EXPECT_NEAR(r, std::numbers::sqrt2, 4e-16);
  // Decreasing function, bracket given high-to-low sign.
  EXPECT_NEAR(find_root([](double x) { return std::cos(x); }, 0.0, 3.0), 0.5 * std::numbers::pi,
              4e-16);
  EXPECT_DOUBLE_EQ(find_root([](double x) { return x - 1.0; }, 1.0, 5.0), 1.0);
  EXPECT_THROW(find_root([](double x) { return x * x + 1.0; }, -1.0, 1.0), std::invalid_argument);
}

TEST(SupportNumeric, LinearFit) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<double> y{1, -1, -3, -5};
  const LinearFit f = linear_fit(x, y);
  EXPECT_DOUBLE_EQ(f.slope, -2.0);
  EXPECT_DOUBLE_EQ(f.intercept, 1.0);
  // Noise symmetric about the line leaves the slope; the best line through (0,0),(1,1),(2,0) is
  // y = 1/3 (hand least squares).
  const LinearFit g = linear_fit({0, 1, 2}, {0, 1, 0});
  EXPECT_NEAR(g.slope, 0.0, 1e-15);
  EXPECT_NEAR(g.intercept, 1.0 / 3.0, 1e-15);
  EXPECT_THROW(linear_fit({1, 1}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(linear_fit({1}, {0}), std::invalid_argument);
}

TEST(SupportScene, BuildsWhatItSays) {
  Json s = scene(Json::array({species("a", 1e8, 0.3, 1000.0)}), {{"tangential", "none"}}, 1e-7, 5);
  s["pairs"].push_back(pair("a", "a", {.restitution = 0.5, .friction = 0.2}));
  s["spheres"].push_back(sphere("a", 1e-3, {0, 0, 0}, {1, 2, 3}, {4, 5, 6}));
  s["spheres"].push_back(sphere("a", 2e-3, {1, 0, 0}));
  const System sys = build_system(s);
  ASSERT_EQ(sys.spheres.size(), 2u);
  EXPECT_DOUBLE_EQ(sys.dt, 1e-7);
  const std::size_t first = free_row(sys, 0), second = free_row(sys, 1);
  ASSERT_NE(first, second);
  EXPECT_DOUBLE_EQ(sys.spheres.radius[second], 2e-3);
  EXPECT_DOUBLE_EQ(sys.spheres.position[second].x, 1.0);
  EXPECT_TRUE(
      RelativelyNear(sys.spheres.mass[first], 1000.0 * 4.0 / 3.0 * std::numbers::pi * 1e-9, 1e-15));
  EXPECT_DOUBLE_EQ(sys.spheres.velocity[first].y, 2.0);
  EXPECT_DOUBLE_EQ(sys.spheres.angular_velocity[first].z, 6.0);
  EXPECT_DOUBLE_EQ(sys.pair[0].tangential.friction, 0.2);
  EXPECT_EQ(sys.models.tangential, contact::TangentialKind::kNone);
}

}  // namespace
}  // namespace tetragel::test
