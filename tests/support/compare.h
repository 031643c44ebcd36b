#pragma once
// Value comparisons shared by the solver tests. Tested in
// tests/verification/support_helpers_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel::test {

// |actual - expected| / |expected|. At expected == 0 a relative error means nothing, so this
// returns |actual| (an absolute check); callers comparing with zero say so in their tolerance.
inline double relative_error(double actual, double expected) {
  const double diff = std::fabs(actual - expected);
  return expected == 0.0 ? diff : diff / std::fabs(expected);
}

// For EXPECT_TRUE / ASSERT_TRUE: passes when relative_error(actual, expected) <= tolerance, and
// says both values and the error when not. NaN never passes.
inline ::testing::AssertionResult RelativelyNear(double actual, double expected, double tolerance) {
  const double err = relative_error(actual, expected);
  if (err <= tolerance) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os.precision(17);
  os << "actual " << actual << ", expected " << expected << ": relative error " << err
     << " > tolerance " << tolerance;
  return ::testing::AssertionFailure() << os.str();
}

// Largest Euclidean distance between corresponding vectors; the arrays must have equal length.
inline double max_distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("max_distance: arrays differ in length");
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = norm(a[i] - b[i]);
    if (std::isnan(d)) return d;  // a NaN state never compares equal
    worst = std::max(worst, d);
  }
  return worst;
}

// Largest |v| over an array (the scale against which max_distance is judged).
inline double max_norm(const std::vector<Vec3>& a) {
  double worst = 0.0;
  for (const Vec3& v : a) worst = std::max(worst, norm(v));
  return worst;
}

}  // namespace tetragel::test
