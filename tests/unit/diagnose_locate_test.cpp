// Locate (orchestrator/diagnose/locate.h) on constructed curves whose difference is known: a
// uniform factor, a factor that grows as the rate falls, a difference inside the scatter (must
// be "none"), a difference at small strain only; and the report built from them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/report.h"

namespace tetragel::diagnose {
namespace {

constexpr std::size_t kPoints = 121;  // 0.000-0.600 by 0.005
const std::vector<double> kRates{0.1, 0.15, 0.3, 0.5, 1.0, 3.0};

double strain(std::size_t i) { return 0.005 * static_cast<double>(i); }

// Recordings F = 0.02 exp(6.5 eps) with CV `cv` over n replicates; the simulation the same
// times exp(log_ratio(rate, strain)), n_sim realisations with the same CV.
GroupInput group(double rate, const std::function<double(double, double)>& log_ratio,
                 double cv = 0.05, std::size_t n_sim = 10, std::size_t n_rec = 10) {
  GroupInput g{std::string("p"),
               std::string("monotonic"),
               std::string("loading"),
               rate,
               {},
               {},
               std::nullopt,
               std::nullopt};
  for (std::size_t i = 0; i < kPoints; ++i) {
    const double f = 0.02 * std::exp(6.5 * strain(i));
    g.recorded.push_back(PointStats{n_rec, f, cv});
    g.simulated.push_back(PointStats{n_sim, f * std::exp(log_ratio(rate, strain(i))),
                                     n_sim >= 2 ? std::optional<double>(cv) : std::nullopt});
  }
  return g;
}

std::vector<GroupInput> every_rate(const std::function<double(double, double)>& log_ratio,
                                   double cv = 0.05) {
  std::vector<GroupInput> out;
  for (const double r : kRates) out.push_back(group(r, log_ratio, cv));
  return out;
}

TEST(DiagnoseLocate, PointStatisticsFollowTheDefinition) {
  const LocateResult r = locate({group(1.0, [](double, double) { return std::log(1.2); })});
  ASSERT_EQ(r.groups.size(), 1u);
  const GroupResult& g = r.groups[0];
  // 0.020-0.600: 117 points, 11 blocks of 10.
  ASSERT_EQ(g.points.size(), 117u);
  EXPECT_EQ(r.blocks, 11u);
  const double se = std::sqrt(2 * 0.05 * 0.05 / 10);
  EXPECT_NEAR(g.points[0].strain, 0.02, 1e-12);
  EXPECT_NEAR(g.points[0].log_ratio, std::log(1.2), 1e-12);
  EXPECT_NEAR(g.points[0].se, se, 1e-12);
  EXPECT_NEAR(g.points[0].z, std::log(1.2) / se, 1e-9);
  EXPECT_NEAR(g.points[0].df, 18.0, 1e-9);  // Welch with equal variances and n: 2 (n - 1)
  // Student's t, 18 df, at 1 - 0.05 / 22: 3.2399 (bisection on the upper tail, Simpson's rule
  // on the t density, 2e5 intervals, in plain Python).
  ASSERT_TRUE(g.z_crit);
  EXPECT_NEAR(*g.z_crit, 3.2399, 1e-3);
}

TEST(DiagnoseLocate, UniformFactorIsLocatedAtEveryRateAndStrain) {
  const LocateResult r = locate(every_rate([](double, double) { return std::log(1.2); }));
  ASSERT_EQ(r.families.size(), 1u);
  EXPECT_EQ(r.families[0].pattern, Pattern::kUniformFactor);
  EXPECT_FALSE(r.families[0].slope_significant);
  EXPECT_TRUE(r.families[0].pooled_significant);
  for (const GroupResult& g : r.groups) {
    ASSERT_EQ(g.windows.size(), 1u) << g.rate_mm_s;
    EXPECT_NEAR(g.windows[0].lo, 0.02, 1e-9);
    EXPECT_NEAR(g.windows[0].hi, 0.60, 1e-9);
    EXPECT_NEAR(std::exp(g.windows[0].mean_log_ratio), 1.2, 1e-9);
    EXPECT_EQ(g.extent, StrainExtent::kThroughout);
  }
  EXPECT_TRUE(r.significant());
  // One per rate and one across rates.
  EXPECT_EQ(r.located.size(), kRates.size() + 1);
  const std::vector<std::string> words = findings_in_words(r);
  ASSERT_EQ(words.size(), 1u);
  // F_rec / F_sim - 1 = 1/1.2 - 1 = -16.7 %.
  EXPECT_NE(words[0].find("between 0.1 and 3 mm/s the recordings are 16.7 % softer than the "
                          "model at every strain"),
            std::string::npos)
      << words[0];
}

TEST(DiagnoseLocate, FactorGrowingAsRateFallsIsATrend) {
  // F_sim / F_rec = (3 / rate)^0.1: 1 at 3 mm/s, 1.40 at 0.1 mm/s.
  const LocateResult r =
      locate(every_rate([](double rate, double) { return 0.1 * std::log(3.0 / rate); }));
  ASSERT_EQ(r.families.size(), 1u);
  const FamilyResult& f = r.families[0];
  EXPECT_EQ(f.pattern, Pattern::kGrowsAsRateFalls);
  ASSERT_TRUE(f.slope);
  EXPECT_NEAR(*f.slope, -0.1, 1e-9);
  EXPECT_TRUE(f.slope_significant);
  EXPECT_TRUE(r.groups.back().windows.empty());  // 3 mm/s: no difference
  EXPECT_FALSE(r.groups.front().windows.empty());
  EXPECT_NE(findings_in_words(r)[0].find("more so as the rate falls"), std::string::npos);

  // The mirror: the recordings stiffer, more so as the rate rises.
  const LocateResult m =
      locate(every_rate([](double rate, double) { return -0.1 * std::log(rate / 0.1); }));
  EXPECT_EQ(m.families[0].pattern, Pattern::kGrowsAsRateRises);
}

TEST(DiagnoseLocate, DifferenceInsideTheScatterIsNone) {
  const double se = std::sqrt(2 * 0.05 * 0.05 / 10);
  // Up to 1.5 se at single points, +-0.8 se per rate with alternating signs.
  const LocateResult r = locate(every_rate([se](double rate, double eps) {
    const double sign = (rate == 0.1 || rate == 0.3 || rate == 1.0) ? 1.0 : -1.0;
    return sign * 0.8 * se + 0.7 * se * std::sin(40.0 * eps);
  }));
  EXPECT_FALSE(r.significant());
  EXPECT_EQ(r.families[0].pattern, Pattern::kNone);
  const nlohmann::json j = report_json(r, {"sim", "rec", {}});
  EXPECT_EQ(j.at("mechanism"), "none");
  EXPECT_FALSE(j.at("named").get<bool>());
  EXPECT_TRUE(j.at("located").empty());
}

TEST(DiagnoseLocate, ALongRunOfModestZIsNeededNotOnePoint) {
  // A single 8-se spike at one grid point: beyond z_crit there but shorter than min_run.
  const double se = std::sqrt(2 * 0.05 * 0.05 / 10);
  const LocateResult r = locate({group(
      1.0, [se](double, double eps) { return std::abs(eps - 0.3) < 0.012 ? 8.0 * se : 0.0; })});
  EXPECT_GT(r.groups[0].max_abs_z, *r.groups[0].z_crit);
  EXPECT_TRUE(r.groups[0].windows.empty());
  EXPECT_FALSE(r.significant());
}

TEST(DiagnoseLocate, SmallStrainOnly) {
  // ln(F_sim / F_rec) = 0.5 (1 - eps / 0.15) below 0.15 strain, 0 above; CV 3 %.
  const LocateResult r = locate(every_rate(
      [](double, double eps) { return eps < 0.15 ? 0.5 * (1.0 - eps / 0.15) : 0.0; }, 0.03));
  ASSERT_EQ(r.families.size(), 1u);
  EXPECT_EQ(r.families[0].pattern, Pattern::kSmallStrainOnly);
  for (const GroupResult& g : r.groups) {
    EXPECT_EQ(g.extent, StrainExtent::kSmallStrain);
    ASSERT_FALSE(g.windows.empty());
    EXPECT_NEAR(g.windows[0].lo, 0.02, 1e-9);
    EXPECT_LT(g.windows.back().hi, 0.15);
  }
}

TEST(DiagnoseLocate, OneRealisationUsesTheRecordingsScatterAndSaysSo) {
  const LocateResult r = locate({group(
      1.0, [](double, double) { return std::log(1.3); }, 0.05, 1)});
  const GroupResult& g = r.groups[0];
  EXPECT_TRUE(g.recordings_scatter_only);
  ASSERT_FALSE(g.notes.empty());
  EXPECT_NE(g.notes[0].find("one realisation"), std::string::npos);
  EXPECT_NEAR(g.points[0].se, 0.05 / std::sqrt(10.0), 1e-12);
  EXPECT_NEAR(g.points[0].df, 9.0, 1e-9);
  EXPECT_EQ(r.families[0].pattern, Pattern::kUniformFactor);  // one rate, every strain
}

TEST(DiagnoseLocate, NoScatterOnEitherSideIsNotCompared) {
  const LocateResult r = locate({group(
      1.0, [](double, double) { return 0.5; }, 0.05, 1, 1)});
  EXPECT_TRUE(r.groups[0].points.empty());
  EXPECT_FALSE(r.significant());
  EXPECT_FALSE(r.groups[0].notes.empty());
}

TEST(DiagnoseReport, JsonFieldsAndAtomicFiles) {
  const LocateResult r = locate(every_rate([](double, double) { return std::log(0.8); }));
  const nlohmann::json j = report_json(r, {"sim", "rec", {}});
  EXPECT_TRUE(j.at("mechanism").is_null());
  EXPECT_FALSE(j.at("named").get<bool>());
  ASSERT_FALSE(j.at("located").empty());
  const nlohmann::json& l = j.at("located").at(0);
  for (const char* key :
       {"rate", "protocol", "phase", "window", "pattern", "mean_ratio", "max_abs_z"}) {
    EXPECT_TRUE(l.contains(key)) << key;
  }
  EXPECT_EQ(l.at("pattern"), "uniform factor");
  EXPECT_NEAR(l.at("mean_ratio").get<double>(), 0.8, 1e-9);
  EXPECT_NE(findings_in_words(r)[0].find("25 % stiffer"), std::string::npos)
      << findings_in_words(r)[0];

  const auto dir =
      std::filesystem::temp_directory_path() /
      ("diagnose_report_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
       "_" + std::to_string(reinterpret_cast<std::uintptr_t>(&r)));
  std::filesystem::remove_all(dir);
  write_report(dir, r, {"sim", "rec", {}});
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_TRUE(e.path().filename() == "report.json" || e.path().filename() == "report.md")
        << e.path();
  }
  EXPECT_EQ(files, 2u);
  std::ifstream in(dir / "report.json");
  EXPECT_EQ(nlohmann::json::parse(in), j);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tetragel::diagnose
