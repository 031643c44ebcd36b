// Ensemble statistics: sample summaries against hand computations, interpolation on strain
// grids, the Hertz modulus against the closed form it inverts, and the Table-4 scalars of a
// result.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "orchestrator/stats/statistics.h"

namespace tetragel::stats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Summarize, MatchesHandComputedSampleStatistics) {
  // 1, 2, 3, 4: mean 2.5, squared deviations 2.25 + 0.25 + 0.25 + 2.25 = 5, s = sqrt(5 / 3).
  const std::vector<double> v{3.0, 1.0, 4.0, 2.0};
  const Summary s = summarize(v);
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(*s.mean, 2.5);
  EXPECT_DOUBLE_EQ(*s.s, std::sqrt(5.0 / 3.0));
  EXPECT_DOUBLE_EQ(*s.cv, std::sqrt(5.0 / 3.0) / 2.5);
  EXPECT_EQ(*s.min, 1.0);
  EXPECT_EQ(*s.max, 4.0);
}

TEST(Summarize, LeavesOutStrainsNotReached) {
  const std::vector<double> v{2.0, kNaN, 4.0, std::numeric_limits<double>::infinity()};
  const Summary s = summarize(v);
  EXPECT_EQ(s.n, 2u);
  EXPECT_DOUBLE_EQ(*s.mean, 3.0);
  EXPECT_DOUBLE_EQ(*s.s, std::sqrt(2.0));  // deviations 1 and 1, over n - 1 = 1
}

TEST(Summarize, NeedsTwoValuesForSpreadAndANonZeroMeanForCv) {
  const std::vector<double> one{5.0};
  const Summary a = summarize(one);
  EXPECT_EQ(a.n, 1u);
  EXPECT_EQ(*a.mean, 5.0);
  EXPECT_FALSE(a.s.has_value());
  EXPECT_FALSE(a.cv.has_value());

  const Summary none = summarize(std::vector<double>{kNaN});
  EXPECT_EQ(none.n, 0u);
  EXPECT_FALSE(none.mean.has_value());
  EXPECT_FALSE(none.min.has_value());

  const std::vector<double> centred{-1.0, 1.0};
  const Summary c = summarize(centred);
  EXPECT_DOUBLE_EQ(*c.s, std::sqrt(2.0));
  EXPECT_FALSE(c.cv.has_value());
}

TEST(Summarize, KeepsItsPrecisionFarFromZero) {
  // 1e9 + 1, 2, 3: s = 1 exactly. E[x^2] - E[x]^2 would lose all of it (1e18 has no digits
  // left for 1); the two-pass sum keeps it to rounding of the mean (~1e-7 relative at worst).
  const std::vector<double> v{1e9 + 1.0, 1e9 + 2.0, 1e9 + 3.0};
  EXPECT_NEAR(*summarize(v).s, 1.0, 1e-6);
}

TEST(StrainGrid, DefaultIsZeroToPointSixInStepsOfFiveThousandths) {
  const StrainGrid grid;
  EXPECT_EQ(grid.points, 121u);
  EXPECT_EQ(grid.strain(0), 0.0);
  EXPECT_EQ(grid.strain(60), 60 * 0.005);
  EXPECT_NEAR(grid.strain(120), 0.6, 1e-15);
  EXPECT_EQ(StrainGrid::spanning(0.0, 0.6, 0.005).points, 121u);
  // 0.3 / 0.1 is 2.9999999999999996 in doubles: the stop must still be included.
  EXPECT_EQ(StrainGrid::spanning(0.0, 0.3, 0.1).points, 4u);
  EXPECT_THROW(StrainGrid::spanning(0.0, 0.6, 0.0), std::invalid_argument);
}

TEST(Interpolate, IsExactForALineAndNaNOutside) {
  const std::vector<double> x{0.0, 0.1, 0.2, 0.4};
  std::vector<double> y;
  for (double v : x) y.push_back(3.0 * v + 1.0);
  for (double at : {0.0, 0.05, 0.1, 0.15, 0.3, 0.4}) {
    EXPECT_NEAR(interpolate(x, y, at), 3.0 * at + 1.0, 1e-15) << at;
  }
  EXPECT_TRUE(std::isnan(interpolate(x, y, -0.01)));
  EXPECT_TRUE(std::isnan(interpolate(x, y, 0.41)));
  EXPECT_TRUE(std::isnan(interpolate({}, {}, 0.0)));
}

TEST(Interpolate, TakesANodeAFewUlpsAwayAsTheNode) {
  // The solver accumulates its grid (e += 0.005), so its 0.3 is 0.30000000000000004 and a
  // realisation that stopped there must still have a value at the exact 0.3.
  double e = 0.0;
  std::vector<double> x, y;
  for (int i = 0; i <= 60; ++i, e += 0.005) {
    x.push_back(e);
    y.push_back(i);
  }
  EXPECT_NE(x.back(), 0.3);
  EXPECT_EQ(interpolate(x, y, 0.3), 60.0);
  EXPECT_EQ(interpolate(x, y, 60 * 0.005), 60.0);
}

TEST(Interpolate, IsNaNNextToAMissingValue) {
  const std::vector<double> x{0.0, 0.1, 0.2};
  const std::vector<double> y{1.0, kNaN, 3.0};
  EXPECT_TRUE(std::isnan(interpolate(x, y, 0.05)));
  EXPECT_TRUE(std::isnan(interpolate(x, y, 0.1)));
  EXPECT_EQ(interpolate(x, y, 0.2), 3.0);
}

TEST(Resample, PutsACurveOnTheGridWithNaNBeyondItsEnd) {
  const std::vector<double> x{0.0, 0.5};
  const std::vector<double> y{0.0, 1.0};
  const auto r = resample(x, y, StrainGrid{});
  ASSERT_EQ(r.size(), 121u);
  EXPECT_NEAR(r[50], 0.5, 1e-15);
  EXPECT_NEAR(r[100], 1.0, 1e-15);
  EXPECT_TRUE(std::isnan(r[101]));
}

TEST(HertzModulus, RecoversTheModulusOfAnExactHertzCurve) {
  // F = (Y*/3) sqrt(d) (strain d)^{3/2}, the law the fit inverts; beyond the 7.5 % window the
  // curve turns stiffer, which must not leak into the fit.
  const double y_star = 3.2e5, d = 1.25e-3;
  std::vector<double> strain, force;
  for (int i = 0; i <= 100; ++i) {
    const double e = 0.005 * i;
    strain.push_back(e);
    const double hertz = y_star / 3.0 * std::sqrt(d) * std::pow(e * d, 1.5);
    force.push_back(e <= 0.075 + 1e-12 ? hertz : 10.0 * hertz);
  }
  const auto fitted = hertz_reduced_modulus(strain, force, d);
  ASSERT_TRUE(fitted.has_value());
  EXPECT_NEAR(*fitted / y_star, 1.0, 1e-12);  // exact data: only rounding
  EXPECT_FALSE(
      hertz_reduced_modulus(std::vector<double>{0.0, 0.005}, std::vector<double>{0.0, 1e-4}, d)
          .has_value());
}

TEST(Table4Scalars, TakesPackingAndDerivedValuesByName) {
  ResultFile r;
  r.kind = "bead";
  r.config = nlohmann::json::parse(R"({"output": {"snapshot_strains": [0.1, 0.3]}})");
  r.packing_stats = {{"n_tetrapods", 32}, {"n_water", 537}, {"alginate_mass_fraction", 0.0658}};
  r.preparation = {{"bead_diameter", 1.43e-3}};
  r.derived = nlohmann::json::parse(R"({
    "force_at_0.2": 0.0138, "force_at_0.4": 0.0658, "force_at_0.5": null,
    "tar30": 0.71, "poisson_apparent_7_5": 0.56, "initial_height": 1.25e-3,
    "max_strain_reached": 0.45, "ended_early": "wall passed the bead",
    "contact_force_shares": [
      {"strain": 0.10001, "tetrapod_tetrapod": 0.02, "tetrapod_water": 0.08, "water_water": 0.90},
      {"strain": 0.30079, "tetrapod_tetrapod": 0.04, "tetrapod_water": 0.21, "water_water": 0.75}]
  })");
  std::map<std::string, double> got;
  for (const auto& [name, value] : table4_scalars(r)) got[name] = value;
  EXPECT_EQ(got.at("n_tetrapods"), 32.0);
  EXPECT_EQ(got.at("n_water"), 537.0);
  EXPECT_EQ(got.at("alginate_mass_fraction"), 0.0658);
  EXPECT_EQ(got.at("force_at_0.2"), 0.0138);
  EXPECT_EQ(got.at("force_at_0.4"), 0.0658);
  EXPECT_EQ(got.count("force_at_0.5"), 0u);  // not reached: left out, not zero
  EXPECT_EQ(got.at("tar30"), 0.71);
  EXPECT_EQ(got.at("poisson_apparent_7_5"), 0.56);
  EXPECT_EQ(got.at("initial_height_m"), 1.25e-3);
  EXPECT_EQ(got.at("bead_diameter_m"), 1.43e-3);
  EXPECT_EQ(got.at("ended_early"), 1.0);
  // Snapshots are named by the strain asked for, so that realisations line up.
  EXPECT_EQ(got.at("contact_share_tt_at_0.1"), 0.02);
  EXPECT_EQ(got.at("contact_share_ww_at_0.3"), 0.75);
  EXPECT_EQ(got.count("reduced_modulus_apparent_pa"), 0u);  // no curve in this result
}

}  // namespace
}  // namespace tetragel::stats
