// The rate-table truth of the instrument simulator (solver_truth.h): a rate sweep's realisations
// serve each test rate with the curves run at that rate, and a rate the sweep does not have is an
// input error naming the rates it has.
#include <gtest/gtest.h>

#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/synth/solver_truth.h"

namespace tetragel::recordings {
namespace {

SolverCurve line(double rate_mm_s, double slope_n, double height_mm) {
  SolverCurve c;
  c.file = "rate" + std::to_string(rate_mm_s) + ".h5";
  c.rate_mm_s = rate_mm_s;
  c.protocol = "monotonic";
  c.initial_height_mm = height_mm;
  for (int i = 0; i <= 50; ++i) {
    c.strain.push_back(0.01 * i);
    c.force_n.push_back(slope_n * 0.01 * i);
  }
  return c;
}

std::unique_ptr<Truth> sweep() {
  std::vector<std::unique_ptr<Truth>> truths;
  truths.push_back(make_solver_truth({line(50.0, 1.0, 1.2)}, RealisationUse::kCycle, RateLaw{},
                                     {{"kind", "test"}}));
  truths.push_back(make_solver_truth({line(200.0, 3.0, 1.3)}, RealisationUse::kCycle, RateLaw{},
                                     {{"kind", "test"}}));
  return make_rate_table_truth(std::move(truths));
}

TEST(RateTableTruth, EachRateIsServedByTheCurvesRunAtIt) {
  const auto truth = sweep();
  // At its own bead size (compression = strain x height) each rate gives its own curve.
  EXPECT_NEAR(truth->bead(1.2, 50.0).force_n(0.3 * 1.2), 0.3, 1e-12);
  EXPECT_NEAR(truth->bead(1.3, 200.0).force_n(0.3 * 1.3), 0.9, 1e-12);
  EXPECT_NEAR(truth->replicate_bead(1, 1.3, 200.0).force_n(0.3 * 1.3), 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(*truth->replicate_diameter_mm(1, 50.0), 1.2);
  EXPECT_DOUBLE_EQ(*truth->replicate_diameter_mm(1, 200.0), 1.3);
  EXPECT_EQ(truth->describe().at("rates").size(), 2u);
}

TEST(RateTableTruth, ARateTheSweepDoesNotHaveIsAnInputError) {
  const auto truth = sweep();
  try {
    (void)truth->bead(1.2, 100.0);
    FAIL() << "100 mm/s is not in the sweep";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("100"), std::string::npos) << what;
    EXPECT_NE(what.find("50"), std::string::npos) << what;
    EXPECT_NE(what.find("200"), std::string::npos) << what;
  }
  EXPECT_THROW(make_rate_table_truth({}), InvalidInput);
}

}  // namespace
}  // namespace tetragel::recordings
