// Campaign loading and expansion: the example campaigns, defaults, job identities that depend
// on what a realisation computes and on nothing else, and errors that name pointer and rule.
#include "orchestrator/campaign/campaign.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "solver/json/canonical.h"
#include "solver/json/sha256.h"
#include "solver/version.h"

namespace tetragel::campaign {
namespace {

// tetragel::json (the validator, canonical form) is `json::` here.
using Json = nlohmann::json;

const std::string kCampaignDir = std::string(TETRAGEL_SOURCE_DIR) + "/campaigns/";

Campaign from_text(const std::string& text, const std::filesystem::path& base = ".") {
  return load_campaign(json::parse_document(text, "c.json"), base);
}

std::vector<std::string> ids_of(const std::vector<JobSpec>& jobs) {
  std::vector<std::string> ids;
  for (const JobSpec& job : jobs) ids.push_back(job.job_id);
  return ids;
}

CampaignError error_of(const std::string& text) {
  try {
    from_text(text);
  } catch (const CampaignError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text;
  return CampaignError("(accepted)", {});
}

const char* kEnsemble = R"({
  "name": "e", "kind": "ensemble",
  "run": {"preset": "coarse", "lambda": 2,
          "overrides": {"cohesion": {"h11": 233, "h22": 5.12}, "youngs_modulus": 1e8},
          "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
  "seeds": {"count": 4}})";

TEST(ExampleCampaigns, QuickstartIsTwoCoarseTable3aRealisationsAt30MmPerSecond) {
  const Campaign c = load_campaign_file(kCampaignDir + "quickstart.json");
  EXPECT_EQ(c.name, "quickstart");
  EXPECT_EQ(c.kind, Kind::kEnsemble);
  EXPECT_EQ(c.seeds, (std::vector<std::uint64_t>{1, 2}));
  const auto jobs = expand(c);
  ASSERT_EQ(jobs.size(), 2u);
  for (const JobSpec& job : jobs) {
    EXPECT_EQ(job.run_config.at("preset"), "coarse");
    EXPECT_EQ(job.run_config.at("lambda"), 2);
    EXPECT_EQ(job.run_config.at("overrides").at("cohesion").at("h11"), 233);
    EXPECT_EQ(job.rate_mm_s, 30.0);
    EXPECT_EQ(job.protocol, "monotonic");
    EXPECT_EQ(job.campaign, "quickstart");
  }
}

TEST(ExampleCampaigns, PaperEnsembleUsesTable3aAndTwentySeeds) {
  const Campaign c = load_campaign_file(kCampaignDir + "paper-ensemble.json");
  const auto jobs = expand(c);
  ASSERT_EQ(jobs.size(), 20u);
  EXPECT_EQ(c.seeds.front(), 1u);
  EXPECT_EQ(c.seeds.back(), 20u);
  const Json& run = jobs.front().run_config;
  EXPECT_EQ(run.at("preset"), "paper");
  EXPECT_EQ(run.at("lambda"), 1);
  // Table 3a of the paper (SPEC 2.2).
  EXPECT_EQ(run.at("overrides").at("cohesion"),
            Json::parse(R"({"h11": 233, "h22": 5.12, "h12": 1.98, "s_eq11": 1.98,
                            "s_eq22": 1.97, "s_eq12": 1.97, "s_max": 2.10})"));
  EXPECT_EQ(run.at("protocol").at("rate_mm_s"), 3.0);
}

TEST(ExampleCampaigns, PaperRateSweepIsTwentySeedsAtEachOfTheSixPaperRates) {
  const Campaign c = load_campaign_file(kCampaignDir + "paper-rate-sweep.json");
  EXPECT_EQ(c.kind, Kind::kRateSweep);
  // SPEC section 1/3: 0.10-3.00 mm/s.
  EXPECT_EQ(c.rates_mm_s, (std::vector<double>{0.10, 0.15, 0.30, 0.50, 1.00, 3.00}));
  const auto jobs = expand(c);
  ASSERT_EQ(jobs.size(), 120u);
  EXPECT_EQ(jobs[0].rate_mm_s, 0.10);
  EXPECT_EQ(jobs[19].rate_mm_s, 0.10);
  EXPECT_EQ(jobs[20].rate_mm_s, 0.15);
  EXPECT_EQ(jobs[119].rate_mm_s, 3.00);
  EXPECT_EQ(jobs[20].run_config.at("protocol").at("rate_mm_s"), 0.15);
  // One parameter set across all rates and seeds.
  std::set<std::string> parameter_sets;
  for (const JobSpec& job : jobs) parameter_sets.insert(job.param_set_id);
  EXPECT_EQ(parameter_sets.size(), 1u);
  // The paper's ensemble is the 3 mm/s slice of the sweep: same realisations, same ids.
  const auto ensemble = expand(load_campaign_file(kCampaignDir + "paper-ensemble.json"));
  const auto sweep_ids = ids_of(jobs);
  EXPECT_EQ(ids_of(ensemble), std::vector<std::string>(sweep_ids.begin() + 100, sweep_ids.end()));
}

// The six-rate diagnosis's thorough mode (scripts/diagnose-six-rate.sh, MODE=thorough): each
// protocol's model at the six recorded rates at their real speeds, on the fast mode's bead and
// with its seeds among the ten, so that the thorough runs test what the fast mode assumes.
TEST(ExampleCampaigns, SixRateThoroughRunsTheFastModesBeadAtEveryRecordedRateAtItsRealSpeed) {
  for (const std::string protocol : {"monotonic", "cyclic", "relaxation"}) {
    const Campaign fast =
        load_campaign_file(kCampaignDir + "diagnosis/six-rate-model-" + protocol + ".json");
    const Campaign c =
        load_campaign_file(kCampaignDir + "diagnosis/six-rate-thorough-" + protocol + ".json");
    EXPECT_EQ(c.rates_mm_s, (std::vector<double>{0.10, 0.15, 0.30, 0.50, 1.00, 3.00}));
    const auto jobs = expand(c);
    ASSERT_EQ(jobs.size(), 60u) << protocol;
    // The fast mode's bead: everything but the speed (and the hold's length) alike.
    const auto without_speed = [](Json run) {
      run.at("protocol").erase("rate_mm_s");
      run.at("protocol").erase("hold_time_s");
      return run;
    };
    const Json fast_run = without_speed(expand(fast).front().run_config);
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const JobSpec& job = jobs[i];
      EXPECT_EQ(job.seed, 1 + i % 10) << protocol << " " << i;  // the same 10 beads at every rate
      EXPECT_EQ(job.protocol, protocol);
      EXPECT_FALSE(job.run_config.contains("time_scale")) << protocol;  // the real speed
      EXPECT_EQ(job.run_config.at("protocol").at("rate_mm_s"), job.rate_mm_s);
      EXPECT_EQ(without_speed(job.run_config), fast_run) << protocol;
    }
    EXPECT_EQ(c.failure_policy.unstable_step_halvings, 2) << protocol;
    // The hold: 1 s at the real speed (the recordings' 130 s are compared over its first second).
    if (protocol == "relaxation") {
      EXPECT_EQ(jobs.front().run_config.at("protocol").at("hold_time_s"), 1.0);
    }
  }
}

TEST(ExampleCampaigns, EveryFileInCampaignsValidates) {
  int files = 0;
  // campaigns/ and its subfolders (the proof's), less runs/ (RUN.json files) and data/
  // (recording sets).
  for (const auto& entry : std::filesystem::recursive_directory_iterator(kCampaignDir)) {
    const std::string relative =
        std::filesystem::relative(entry.path(), kCampaignDir).generic_string();
    if (entry.path().extension() != ".json" || relative.rfind("runs/", 0) == 0 ||
        relative.rfind("data/", 0) == 0)
      continue;
    ++files;
    EXPECT_NO_THROW({
      Campaign c = load_campaign_file(entry.path());
      // A validation takes its default rates from its recording set (in the database).
      resolve_validation_rates(c, {0.1, 0.15, 0.3, 0.5, 1.0, 3.0});
      expand(c);
    }) << entry.path();
  }
  EXPECT_GE(files, 20);
}

TEST(Kinds, CalibrationGetsTable2BoundsAndAddsJobsPerPoint) {
  const Campaign c = from_text(R"({"name": "c", "kind": "calibration", "seeds": {"count": 2},
      "run": {"preset": "coarse", "lambda": 2,
              "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"target": {"exponential": {"a_n": 0.023, "b": 6.551}}}})");
  EXPECT_EQ(c.kind, Kind::kCalibration);
  EXPECT_TRUE(expand(c).empty());  // its driver adds the jobs point by point
  const Json& p = c.kind_settings.at("parameters");
  EXPECT_EQ(p.size(), 7u);
  EXPECT_EQ(p.at("h11"), Json::parse("[10, 1000]"));
  EXPECT_EQ(p.at("s_max"), Json::parse("[2.00, 2.15]"));
  EXPECT_EQ(c.kind_settings.at("batch_size"), 15);
  EXPECT_EQ(c.kind_settings.at("screening"), "full_factorial");
  const auto jobs = expand_point(c, Json{{"h11", 500}, {"s_max", 2.1}});
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].run_config.at("overrides").at("cohesion").at("h11"), 500);
  EXPECT_EQ(jobs[0].param_set_id, jobs[1].param_set_id);
  EXPECT_NE(jobs[0].param_set_id, expand_point(c, Json{{"h11", 501}})[0].param_set_id);
}

TEST(Kinds, CalibrationOfAMechanismSetsItsMemberAndKeepsTheOthers) {
  const Campaign c = from_text(R"({"name": "m", "kind": "calibration", "seeds": {"count": 2},
      "simulated_rate_mm_s": 50,
      "run": {"preset": "small", "lambda": 2,
              "protocol": {"kind": "monotonic", "rate_mm_s": 0.3},
              "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 1,
                                         "pairs": ["water-water"]}}},
      "calibration": {"parameters": {"maxwell.stiffness_ratio": [0.5, 8], "h11": [100, 300]},
                      "target": {"recordings": "set", "rate_mm_s": 0.3,
                                 "diameter_mm": [1.1, 1.4]}}})");
  const auto jobs = expand_point(c, Json{{"maxwell.stiffness_ratio", 4.5}, {"h11", 200}});
  ASSERT_EQ(jobs.size(), 2u);
  const Json& maxwell = jobs[0].run_config.at("mechanisms").at("maxwell");
  EXPECT_EQ(maxwell.at("stiffness_ratio"), 4.5);
  EXPECT_EQ(maxwell.at("relaxation_time_s"), 1);  // not calibrated: as the run gives it
  EXPECT_EQ(maxwell.at("pairs"), Json::parse(R"(["water-water"])"));
  EXPECT_EQ(jobs[0].run_config.at("overrides").at("cohesion").at("h11"), 200);
  EXPECT_FALSE(jobs[0].run_config.at("overrides").at("cohesion").contains("maxwell"));
  // Rate-time similarity applies to a calibration's one rate too.
  EXPECT_NEAR(jobs[0].run_config.at("time_scale").get<double>(), 50 / 0.3, 1e-9);
  // Two values of the mechanism's member are two parameter sets.
  EXPECT_NE(jobs[0].param_set_id,
            expand_point(c, Json{{"maxwell.stiffness_ratio", 4.6}, {"h11", 200}})[0].param_set_id);
}

TEST(Kinds, CalibrationOfAMechanismTheRunDoesNotSwitchOnIsRefused) {
  CampaignError e = error_of(R"({"name": "m", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"parameters": {"maxwell.stiffness_ratio": [0.5, 8]},
                      "target": {"exponential": {"a_n": 0.023, "b": 6.551}}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/parameters/maxwell.stiffness_ratio");
  EXPECT_NE(std::string(e.what()).find("needs run.mechanisms.maxwell"), std::string::npos);
  // A bound the solver's schema refuses (the ratio's maximum is 100) names the run member.
  e = error_of(R"({"name": "m", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3},
              "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 1}}},
      "calibration": {"parameters": {"maxwell.stiffness_ratio": [0.5, 800]},
                      "target": {"exponential": {"a_n": 0.023, "b": 6.551}}}})");
  ASSERT_GE(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/run/mechanisms/maxwell/stiffness_ratio");
  // An unknown member is the schema's business.
  e = error_of(R"({"name": "m", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3},
              "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 1}}},
      "calibration": {"parameters": {"maxwell.pairs": [0, 1]},
                      "target": {"exponential": {"a_n": 0.023, "b": 6.551}}}})");
  ASSERT_GE(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/parameters/maxwell.pairs");
  EXPECT_EQ(e.errors()[0].rule, "additionalProperties");
  // diameter_mm selects recordings: ordered, and not beside an exponential target.
  e = error_of(R"({"name": "m", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"parameters": {"h11": [100, 300]},
                      "target": {"recordings": "x", "rate_mm_s": 3, "diameter_mm": [1.4, 1.1]}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/target/diameter_mm");
  e = error_of(R"({"name": "m", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"parameters": {"h11": [100, 300]},
                      "target": {"exponential": {"a_n": 0.023, "b": 6.551},
                                 "diameter_mm": [1.1, 1.4]}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/target/diameter_mm");
}

TEST(Kinds, ALogScaleNamesCalibratedParametersWithPositiveBounds) {
  const std::string head = R"({"name": "d", "kind": "calibration",
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 3},
              "mechanisms": {"drainage": {"permeability_m2": 1e-15}}},
      "calibration": {"target": {"exponential": {"a_n": 0.023, "b": 6.551}},)";
  const Campaign c = from_text(
      head + R"("parameters": {"drainage.permeability_m2": [1e-17, 1e-14], "h11": [100, 300]},
                "log_scale": ["drainage.permeability_m2"]}})");
  EXPECT_EQ(c.kind_settings.at("log_scale"), Json::parse(R"(["drainage.permeability_m2"])"));
  // Absent, nothing is written in: earlier calibrations keep their definition (and its hash).
  const Campaign linear =
      from_text(head + R"("parameters": {"drainage.permeability_m2": [1e-16, 1e-15]}}})");
  EXPECT_FALSE(linear.kind_settings.contains("log_scale"));
  CampaignError e = error_of(head + R"("parameters": {"h11": [100, 300]},
                "log_scale": ["drainage.permeability_m2"]}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/log_scale/0");
  EXPECT_NE(std::string(e.what()).find("not a calibrated parameter"), std::string::npos);
  e = error_of(head + R"("parameters": {"h12": [0, 5]}, "log_scale": ["h12"]}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/log_scale/0");
  EXPECT_NE(std::string(e.what()).find("positive lower bound"), std::string::npos);
  e = error_of(head + R"("parameters": {"h11": [100, 300]}, "log_scale": ["h11", "h11"]}})");
  ASSERT_GE(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].rule, "uniqueItems");
}

TEST(Kinds, ACalibrationTargetAtSeveralRatesRunsEveryPointAtEach) {
  const std::string head = R"({"name": "d", "kind": "calibration", "seeds": {"count": 2},
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 0.3},
              "mechanisms": {"drainage": {"permeability_m2": 1e-15}}},
      "calibration": {"parameters": {"drainage.permeability_m2": [1e-17, 1e-14]},
                      "target": )";
  const Campaign c = from_text(head + R"({"recordings": "set", "rates_mm_s": [0.3, 0.1]}}})");
  EXPECT_EQ(c.rates_mm_s, (std::vector<double>{0.1, 0.3}));  // increasing
  const std::vector<JobSpec> jobs =
      expand_point(c, Json::parse(R"({"drainage.permeability_m2": 1e-16})"));
  ASSERT_EQ(jobs.size(), 4u);  // 2 rates x 2 seeds, one parameter set
  EXPECT_EQ(jobs[0].rate_mm_s, 0.1);
  EXPECT_EQ(jobs[3].rate_mm_s, 0.3);
  EXPECT_EQ(jobs[0].param_set_id, jobs[3].param_set_id);
  EXPECT_EQ(jobs[0].run_config.at("protocol").at("rate_mm_s"), 0.1);
  EXPECT_EQ(jobs[0].run_config.at("mechanisms").at("drainage").at("permeability_m2"), 1e-16);
  // One rate: the run's (as before).
  EXPECT_EQ(from_text(head + R"({"recordings": "set", "rate_mm_s": 0.3}}})").rates_mm_s,
            (std::vector<double>{0.3}));
  // Both forms at once, one rate in the list, a repeated rate: refused at the target.
  for (const char* target : {R"({"recordings": "set", "rate_mm_s": 0.3, "rates_mm_s": [0.1, 0.3]})",
                             R"({"recordings": "set", "rates_mm_s": [0.3]})",
                             R"({"recordings": "set", "rates_mm_s": [0.3, 0.3]})"}) {
    const CampaignError e = error_of(head + target + "}}");
    ASSERT_GE(e.errors().size(), 1u) << target;
    EXPECT_EQ(e.errors()[0].pointer.rfind("/calibration/target", 0), 0u)
        << target << ": " << e.what();
  }
  // A rate above simulated_rate_mm_s is refused as for the run's own rate.
  const CampaignError fast =
      error_of(R"({"name": "d", "kind": "calibration", "simulated_rate_mm_s": 1,
      "run": {"preset": "small", "protocol": {"kind": "monotonic", "rate_mm_s": 0.3}},
      "calibration": {"parameters": {"h11": [100, 300]},
                      "target": {"recordings": "set", "rates_mm_s": [0.3, 3]}}})");
  EXPECT_EQ(fast.errors()[0].pointer, "/simulated_rate_mm_s");
}

TEST(Kinds, ValidationRatesComeFromTheRecordingsLessTheCalibrationRate) {
  Campaign c = from_text(R"({"name": "v", "kind": "validation", "seeds": {"count": 2},
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic"}},
      "validation": {"recordings": "set", "calibration_rate_mm_s": 3.0}})");
  EXPECT_THROW(expand(c), std::logic_error);  // not resolved yet
  resolve_validation_rates(c, {3.0, 0.5, 0.1, 0.5});
  EXPECT_EQ(c.rates_mm_s, (std::vector<double>{0.1, 0.5}));
  EXPECT_EQ(expand(c).size(), 4u);
  Campaign only = from_text(R"({"name": "v", "kind": "validation",
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic"}},
      "validation": {"recordings": "set", "calibration_rate_mm_s": 3.0}})");
  EXPECT_THROW(resolve_validation_rates(only, {3.0}), CampaignError);
  // Rates the file names are kept as written, and each must be one the set has.
  const std::string named = R"({"name": "v", "kind": "validation",
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic"}},
      "validation": {"recordings": "set"}, "rates_mm_s": )";
  Campaign kept = from_text(named + "[3.0, 0.5]}");
  resolve_validation_rates(kept, {0.1, 0.5, 3.0});
  EXPECT_EQ(kept.rates_mm_s, (std::vector<double>{3.0, 0.5}));
  Campaign typo = from_text(named + "[0.5, 2.0, 1.0]}");
  try {
    resolve_validation_rates(typo, {3.0, 0.1, 0.5, 1.0});
    ADD_FAILURE() << "a rate the set lacks was accepted";
  } catch (const CampaignError& e) {
    ASSERT_EQ(e.errors().size(), 1u) << e.what();
    EXPECT_EQ(e.errors()[0].pointer, "/rates_mm_s/1");
    EXPECT_NE(std::string(e.what()).find("no monotonic recordings at 2 mm/s (its rates: 0.1, "
                                         "0.5, 1, 3)"),
              std::string::npos)
        << e.what();
  }
}

TEST(Defaults, EnsembleGetsTwentySeedsFromOneAndTheDocumentedPolicy) {
  const Campaign c = from_text(R"({"name": "d", "kind": "ensemble",
      "run": {"preset": "paper", "protocol": {"kind": "monotonic", "rate_mm_s": 1}}})");
  ASSERT_EQ(c.seeds.size(), 20u);
  EXPECT_EQ(c.seeds.front(), 1u);
  EXPECT_EQ(c.seeds.back(), 20u);
  EXPECT_EQ(c.failure_policy.retries, 2);
  EXPECT_EQ(c.failure_policy.on_failure, OnFailure::kKeepGoing);
  EXPECT_EQ(c.failure_policy.unstable_step_halvings, 0);
  // Absent, the halvings are not filled in: campaigns written before they existed keep their
  // resolved definition and its hash.
  EXPECT_FALSE(c.document.at("failure_policy").contains("unstable_step_halvings"));
  EXPECT_EQ(c.run, Json::parse(R"({"preset": "paper", "lambda": 1, "overrides": {},
      "protocol": {"kind": "monotonic", "rate_mm_s": 1, "max_strain": 0.6}})"));
}

TEST(Policy, UnstableStepHalvingsAreReadAndBounded) {
  const std::string head = R"({"name": "d", "kind": "ensemble",
      "run": {"preset": "paper", "protocol": {"kind": "monotonic", "rate_mm_s": 1}},
      "failure_policy": {"unstable_step_halvings": )";
  EXPECT_EQ(from_text(head + "3}}").failure_policy.unstable_step_halvings, 3);
  const CampaignError e = error_of(head + "7}}");
  ASSERT_EQ(e.errors().size(), 1u) << e.what();
  EXPECT_EQ(e.errors()[0].pointer, "/failure_policy/unstable_step_halvings");
  EXPECT_EQ(e.errors()[0].rule, "maximum");
}

TEST(Defaults, RateSweepGetsThePaperRates) {
  const Campaign c = from_text(R"({"name": "d", "kind": "rate_sweep", "seeds": {"list": [7]},
      "run": {"preset": "paper", "protocol": {"kind": "cyclic"}}})");
  EXPECT_EQ(c.rates_mm_s, (std::vector<double>{0.10, 0.15, 0.30, 0.50, 1.00, 3.00}));
  EXPECT_EQ(c.seeds, std::vector<std::uint64_t>{7});
  EXPECT_FALSE(c.run.at("protocol").contains("max_strain"));  // only monotonic has a default
  EXPECT_EQ(expand(c).size(), 6u);
}

TEST(Identity, ExpansionIsIdempotent) {
  const auto first = expand(from_text(kEnsemble));
  const auto second = expand(from_text(kEnsemble));
  EXPECT_EQ(ids_of(first), ids_of(second));
  const auto ids = ids_of(first);
  const std::set<std::string> unique(ids.begin(), ids.end());
  EXPECT_EQ(unique.size(), first.size());
  for (const std::string& id : ids) EXPECT_EQ(id.size(), 64u);
}

TEST(Identity, SpellingKeyOrderAndWrittenOutDefaultsDoNotChangeIds) {
  const char* respelled = R"({
    "seeds": {"first": 1.0, "count": 4.0}, "kind": "ensemble", "name": "e",
    "failure_policy": {"retries": 2, "on_failure": "keep_going"}, "format_version": 1,
    "run": {"protocol": {"max_strain": 0.60, "rate_mm_s": 3.0, "kind": "monotonic"},
            "overrides": {"youngs_modulus": 100000000, "cohesion": {"h22": 5.120, "h11": 233.0}},
            "lambda": 2.0, "preset": "coarse"}})";
  const Campaign a = from_text(kEnsemble);
  const Campaign b = from_text(respelled);
  EXPECT_EQ(ids_of(expand(a)), ids_of(expand(b)));
  EXPECT_EQ(a.definition_sha256, b.definition_sha256);
}

TEST(Identity, JobIdIsTheHashOfTheDocumentedCanonicalText) {
  const Campaign c = from_text(R"({"name": "h", "kind": "ensemble", "seeds": {"list": [5]},
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "cyclic", "rate_mm_s": 0.5}}})");
  const auto jobs = expand(c, {.solver_version = "9.9.9"});
  ASSERT_EQ(jobs.size(), 1u);
  // Written out by hand from the rule in campaign.h and canonical.h.
  const std::string text =
      R"({"inputs":{},"run":{"lambda":2,"overrides":{},"preset":"coarse",)"
      R"("protocol":{"kind":"cyclic","rate_mm_s":0.5}},"seed":5,"solver_version":"9.9.9"})";
  EXPECT_EQ(jobs[0].job_id, json::sha256_hex(text));
  EXPECT_EQ(jobs[0].param_set_id,
            json::sha256_hex(R"({"inputs":{},"lambda":2,"overrides":{},"preset":"coarse",)"
                             R"("solver_version":"9.9.9"})"));
  // Without an explicit version the built-in one is used.
  EXPECT_EQ(expand(c)[0].job_id, job_id(jobs[0].run_config, 5, {}, kSolverVersion));
  ASSERT_NE(std::string(kSolverVersion), "9.9.9");
  EXPECT_NE(expand(c)[0].job_id, jobs[0].job_id);
}

TEST(Identity, MechanismsArePartOfTheParameterSetAndTimeScaleIsNot) {
  const std::string plain = R"({"name": "p", "kind": "ensemble", "seeds": {"list": [5]},
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic", "rate_mm_s": 1}}})";
  const std::string with = R"({"name": "p", "kind": "ensemble", "seeds": {"list": [5]},
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic", "rate_mm_s": 1},
              "mechanisms": {"maxwell": {"stiffness_ratio": 2, "relaxation_time_s": 1}}}})";
  const auto a = expand(from_text(plain), {.solver_version = "9.9.9"});
  const auto b = expand(from_text(with), {.solver_version = "9.9.9"});
  EXPECT_NE(a[0].param_set_id, b[0].param_set_id);
  // The documented derivation (campaign.h): from the id without mechanisms.
  EXPECT_EQ(b[0].param_set_id,
            json::sha256_hex(R"({"mechanisms":{"maxwell":{"relaxation_time_s":1,)"
                             R"("stiffness_ratio":2}},"model":")" +
                             a[0].param_set_id + R"("})"));
  // The same mechanisms at another simulated speed: another job, the same parameter set.
  std::string scaled = with;
  scaled.replace(scaled.find("\"run\""), 5, R"("simulated_rate_mm_s": 50, "run")");
  const auto c = expand(from_text(scaled), {.solver_version = "9.9.9"});
  EXPECT_NE(c[0].job_id, b[0].job_id);
  EXPECT_EQ(c[0].param_set_id, b[0].param_set_id);
}

TEST(Identity, ChangingOneRateChangesOnlyThatRatesJobs) {
  const std::string sweep = R"({"name": "s", "kind": "rate_sweep", "seeds": {"count": 3},
      "rates_mm_s": [0.1, RATE, 3.0],
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic"}}})";
  auto with_rate = [&](const std::string& rate) {
    std::string text = sweep;
    text.replace(text.find("RATE"), 4, rate);
    return ids_of(expand(from_text(text)));
  };
  const auto before = with_rate("0.5");
  const auto after = with_rate("0.6");
  ASSERT_EQ(before.size(), 9u);
  for (std::size_t i = 0; i < 9; ++i) {
    if (i >= 3 && i < 6) {
      EXPECT_NE(before[i], after[i]) << i;
    } else {
      EXPECT_EQ(before[i], after[i]) << i;
    }
  }
}

TEST(Identity, MoreSeedsKeepTheExistingJobs) {
  std::string text = kEnsemble;
  const auto four = ids_of(expand(from_text(text)));
  text.replace(text.find("\"count\": 4"), 10, "\"count\": 6");
  const auto six = ids_of(expand(from_text(text)));
  ASSERT_EQ(six.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(six.begin(), six.begin() + 4), four);
}

TEST(Identity, ParametersChangeEveryIdButBookkeepingChangesNone) {
  const auto base = expand(from_text(kEnsemble));
  std::string changed = kEnsemble;
  changed.replace(changed.find("233"), 3, "234");
  const auto other = expand(from_text(changed));
  for (std::size_t i = 0; i < base.size(); ++i) {
    EXPECT_NE(base[i].job_id, other[i].job_id);
    EXPECT_NE(base[i].param_set_id, other[i].param_set_id);
  }
  // Name, description and failure policy say how to run, not what is computed.
  std::string renamed = kEnsemble;
  renamed.replace(renamed.find("\"name\": \"e\""), 11,
                  R"("name": "other", "description": "x", "failure_policy": {"retries": 0})");
  const Campaign r = from_text(renamed);
  EXPECT_EQ(ids_of(expand(r)), ids_of(base));
  EXPECT_EQ(expand(r)[0].campaign, "other");
  EXPECT_NE(r.definition_sha256, from_text(kEnsemble).definition_sha256);
  // The protocol is part of the job but not of the parameter set.
  std::string slower = kEnsemble;
  slower.replace(slower.find("\"rate_mm_s\": 3"), 14, "\"rate_mm_s\": 1");
  const auto slow = expand(from_text(slower));
  EXPECT_NE(slow[0].job_id, base[0].job_id);
  EXPECT_EQ(slow[0].param_set_id, base[0].param_set_id);
  // A new solver version is a new realisation.
  EXPECT_NE(expand(from_text(kEnsemble), {.solver_version = "0.0.0-test"})[0].job_id,
            base[0].job_id);
}

class TempDir {
 public:
  // Named per process and test: ctest runs tests in parallel, in several build trees at once.
  TempDir()
      : path_(std::filesystem::temp_directory_path() /
              ("tetragel_campaign_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::filesystem::path write(const std::string& name, const std::string& content) const {
    const auto p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

TEST(Inputs, IdsHoldTheFileChecksumNotItsPath) {
  const TempDir dir;
  const char* campaign = R"({"name": "i", "kind": "ensemble", "seeds": {"count": 2},
      "run": {"preset": "coarse", "packing_file": "data/PACKING",
              "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})";
  auto text_for = [&](const std::string& file) {
    std::string t = campaign;
    t.replace(t.find("PACKING"), 7, file);
    return t;
  };
  dir.write("data/a.h5", "packing A");
  dir.write("data/b.h5", "packing A");
  dir.write("data/c.h5", "packing C");
  const auto a = from_text(text_for("a.h5"), dir.path());
  EXPECT_EQ(a.inputs.at("packing_file").sha256, json::sha256_hex("packing A"));
  const auto ids_a = ids_of(expand(a));
  EXPECT_EQ(ids_of(expand(from_text(text_for("b.h5"), dir.path()))), ids_a);  // same content
  EXPECT_NE(ids_of(expand(from_text(text_for("c.h5"), dir.path())))[0], ids_a[0]);
  // The solver gets the absolute path.
  EXPECT_EQ(expand(a)[0].run_config.at("packing_file"), (dir.path() / "data/a.h5").string());

  try {
    from_text(text_for("missing.h5"), dir.path());
    ADD_FAILURE() << "accepted a missing input";
  } catch (const CampaignError& e) {
    ASSERT_EQ(e.errors().size(), 1u);
    EXPECT_EQ(e.errors()[0].pointer, "/run/packing_file");
    EXPECT_EQ(e.errors()[0].rule, "file");
  }
}

TEST(Errors, RunConfigsAreCheckedAgainstTheSolversSchemaAtSubmission) {
  // A misspelt override and an unknown preset would otherwise fail in every job.
  const CampaignError e = error_of(R"({"name": "e", "kind": "ensemble",
      "run": {"preset": "papr", "overrides": {"cohesoin": {"h11": 233}},
              "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 2u) << e.what();
  EXPECT_EQ(e.errors()[0].pointer, "/run/overrides/cohesoin");
  EXPECT_EQ(e.errors()[0].rule, "additionalProperties");
  EXPECT_EQ(e.errors()[1].pointer, "/run/preset");
  EXPECT_EQ(e.errors()[1].rule, "enum");
  // Positions counted by hand in the text above (line 2: the value of "cohesoin", of "preset").
  const std::string text = e.what();
  EXPECT_NE(text.find("c.json:2:59: /run/overrides/cohesoin: property \"cohesoin\" is not allowed"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("c.json:2:25: /run/preset"), std::string::npos) << text;
}

TEST(Errors, SchemaViolationsCarryPointerRuleAndPosition) {
  const CampaignError e = error_of(
      "{\"name\": \"e\", \"kind\": \"ensemble\",\n"
      " \"seeds\": {\"count\": -3},\n"
      " \"failure_policy\": {\"on_failure\": \"retry\"},\n"
      " \"run\": {\"preset\": \"coarse\", \"protocol\": {\"kind\": \"monotonic\"}},\n"
      " \"rtaes\": [1]}");
  ASSERT_EQ(e.errors().size(), 4u) << e.what();
  EXPECT_EQ(e.errors()[0].pointer, "/failure_policy/on_failure");
  EXPECT_EQ(e.errors()[0].rule, "enum");
  EXPECT_EQ(e.errors()[1].pointer, "/rtaes");
  EXPECT_EQ(e.errors()[1].rule, "additionalProperties");
  EXPECT_EQ(e.errors()[2].pointer, "/seeds/count");
  EXPECT_EQ(e.errors()[2].rule, "minimum");
  EXPECT_EQ(e.errors()[2].message, "-3 is less than the minimum 1");
  // An ensemble needs its rate.
  EXPECT_EQ(e.errors()[3].pointer, "/run/protocol");
  EXPECT_EQ(e.errors()[3].rule, "required");
  const std::string text = e.what();
  EXPECT_NE(text.find("c.json:2:21: /seeds/count: -3 is less than the minimum 1 [minimum]"),
            std::string::npos)
      << text;
}

TEST(Errors, KindSpecificMembersAreCheckedPerKind) {
  // A rate sweep sets the rate per job: a fixed one would be ambiguous.
  auto e = error_of(R"({"name": "s", "kind": "rate_sweep",
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/run/protocol/rate_mm_s");
  EXPECT_EQ(e.errors()[0].rule, "false");
  // An ensemble has one rate: a list would be ignored.
  e = error_of(R"({"name": "s", "kind": "ensemble", "rates_mm_s": [1],
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/rates_mm_s");
  // Seeds are a count or a list, not both.
  e = error_of(R"({"name": "s", "kind": "ensemble", "seeds": {"count": 2, "list": [1]},
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/seeds/count");
  // Unknown kinds are not accepted.
  e = error_of(R"({"name": "s", "kind": "optimisation",
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/kind");
  EXPECT_EQ(e.errors()[0].rule, "enum");
  // A calibration needs its settings, and a target that is one of the two forms.
  e = error_of(R"({"name": "s", "kind": "calibration",
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "");
  EXPECT_EQ(e.errors()[0].rule, "required");
  e = error_of(R"({"name": "s", "kind": "calibration",
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"target": {"recordings": "x"}}})");
  ASSERT_GE(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/target");
  EXPECT_EQ(e.errors()[0].rule, "oneOf");
  // Bounds must be ordered; a validation has no fixed rate.
  e = error_of(R"({"name": "s", "kind": "calibration",
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "calibration": {"parameters": {"h11": [500, 100]},
                      "target": {"exponential": {"a_n": 0.023, "b": 6.551}}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/calibration/parameters/h11");
  e = error_of(R"({"name": "s", "kind": "validation", "validation": {"recordings": "x"},
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/run/protocol/rate_mm_s");
  // Duplicate rates are one rate written twice (1 and 1.0 are equal).
  e = error_of(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 1.0],
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic"}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].rule, "uniqueItems");
}

TEST(Errors, SeedRangeBeyond64BitsIsRejected) {
  const auto e = error_of(R"({"name": "s", "kind": "ensemble",
      "seeds": {"count": 2, "first": 18446744073709551615},
      "run": {"preset": "coarse", "protocol": {"kind": "monotonic", "rate_mm_s": 3}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/seeds/first");
}

TEST(RateTimeSimilarity, EveryRateRunsAtTheSimulatedSpeedWithItsOwnTimeScale) {
  const Campaign c = from_text(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [0.1, 0.5, 50],
      "simulated_rate_mm_s": 50, "seeds": {"count": 2, "first": 7},
      "run": {"preset": "small", "lambda": 2, "protocol": {"kind": "monotonic"},
              "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 1}}}})");
  const std::vector<JobSpec> jobs = expand(c);
  ASSERT_EQ(jobs.size(), 6u);
  const double expected[] = {500.0, 100.0, 1.0};
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    // The real rate is the job's and the protocol's; the walls' speed is alpha times it.
    EXPECT_DOUBLE_EQ(jobs[i].rate_mm_s, c.rates_mm_s[i / 2]);
    EXPECT_DOUBLE_EQ(jobs[i].run_config.at("protocol").at("rate_mm_s").get<double>(),
                     c.rates_mm_s[i / 2]);
    const double alpha = jobs[i].run_config.at("time_scale").get<double>();
    EXPECT_DOUBLE_EQ(alpha, expected[i / 2]);
    EXPECT_NEAR(alpha * jobs[i].rate_mm_s, 50.0, 1e-12);
  }
  // Without the option nothing changes: no time_scale, the same ids as before it existed.
  const Campaign plain = from_text(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [0.1],
      "seeds": {"count": 2, "first": 7},
      "run": {"preset": "small", "lambda": 2, "protocol": {"kind": "monotonic"}}})");
  EXPECT_FALSE(expand(plain)[0].run_config.contains("time_scale"));
}

TEST(RateTimeSimilarity, ARateAboveTheSimulatedSpeedOrAGivenTimeScaleIsRefused) {
  auto e = error_of(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 60],
      "simulated_rate_mm_s": 50, "run": {"preset": "small", "protocol": {"kind": "monotonic"}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/simulated_rate_mm_s");
  EXPECT_NE(std::string(e.what()).find("60"), std::string::npos) << e.what();
  e = error_of(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1],
      "simulated_rate_mm_s": 50,
      "run": {"preset": "small", "time_scale": 2, "protocol": {"kind": "monotonic"}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/run/time_scale");
}

TEST(Seeds, DistinctPerRateGivesEveryRateBeadsOfItsOwn) {
  const Campaign c = from_text(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 2, 3],
      "seeds": {"count": 3, "first": 10, "distinct_per_rate": true},
      "run": {"preset": "small", "protocol": {"kind": "monotonic"}}})");
  const std::vector<JobSpec> jobs = expand(c);
  ASSERT_EQ(jobs.size(), 9u);
  std::set<std::uint64_t> seeds;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(jobs[i].seed, 10 + i) << i;  // 10-12 at 1 mm/s, 13-15 at 2, 16-18 at 3
    seeds.insert(jobs[i].seed);
  }
  EXPECT_EQ(seeds.size(), 9u);
  // A list shifts by its span: {4, 9} -> {4, 9}, {10, 15}.
  const Campaign l = from_text(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 2],
      "seeds": {"list": [9, 4], "distinct_per_rate": true},
      "run": {"preset": "small", "protocol": {"kind": "monotonic"}}})");
  const std::vector<JobSpec> listed = expand(l);
  ASSERT_EQ(listed.size(), 4u);
  EXPECT_EQ(listed[0].seed, 9u);
  EXPECT_EQ(listed[1].seed, 4u);
  EXPECT_EQ(listed[2].seed, 15u);
  EXPECT_EQ(listed[3].seed, 10u);
  // The first rate's jobs are those of the same campaign without the option.
  const Campaign same = from_text(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 2, 3],
      "seeds": {"count": 3, "first": 10},
      "run": {"preset": "small", "protocol": {"kind": "monotonic"}}})");
  EXPECT_EQ(expand(same)[0].job_id, jobs[0].job_id);
  EXPECT_EQ(expand(same)[3].seed, 10u);
  const auto e = error_of(R"({"name": "s", "kind": "rate_sweep", "rates_mm_s": [1, 2],
      "seeds": {"count": 2, "first": 18446744073709551614, "distinct_per_rate": true},
      "run": {"preset": "small", "protocol": {"kind": "monotonic"}}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/seeds/distinct_per_rate");
}

TEST(Seeds, ADiameterDistributionGivesEverySeedItsOwnBeadSize) {
  const std::string head = R"({"name": "d", "kind": "rate_sweep", "rates_mm_s": [1, 2],
      "run": {"preset": "small", "protocol": {"kind": "monotonic"}},)";
  const std::string dist =
      R"("diameter_ratio_distribution": {"mean": 0.65, "sd": 0.05, "min": 0.55, "max": 0.8})";
  constexpr std::size_t kSeeds = 2000;
  const Campaign c = from_text(head + dist + R"(, "seeds": {"count": 2000}})");
  ASSERT_TRUE(c.diameter_ratios);
  const std::vector<JobSpec> jobs = expand(c);
  ASSERT_EQ(jobs.size(), 2 * kSeeds);
  std::set<std::string> ids, sets;
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const JobSpec& job = jobs[i];
    const double ratio = job.run_config.at("diameter_ratio").get<double>();
    ASSERT_GE(ratio, 0.55);
    ASSERT_LE(ratio, 0.8);
    EXPECT_EQ(ratio, diameter_ratio_for_seed(*c.diameter_ratios, job.seed));
    // Rounded to 1e-6 (the config, and the job id, carry no platform's last bits).
    EXPECT_NEAR(ratio * 1e6, std::round(ratio * 1e6), 1e-6);
    EXPECT_EQ(job.job_id, job_id(job.run_config, job.seed, {}, kSolverVersion));
    ids.insert(job.job_id);
    sets.insert(job.param_set_id);
    if (i < kSeeds) {
      sum += ratio;
      sum2 += ratio * ratio;
    } else {
      // Without distinct_per_rate the second rate has the same seeds, so the same beads.
      EXPECT_EQ(ratio, jobs[i - kSeeds].run_config.at("diameter_ratio").get<double>());
    }
  }
  EXPECT_EQ(ids.size(), jobs.size());
  // One model: the size is the bead's.
  EXPECT_EQ(sets.size(), 1u);
  // The truncated normal's moments (alpha = -2, beta = 3 standard deviations): mean
  // mu + sigma (phi(a) - phi(b)) / Z, variance sigma^2 (1 + (a phi(a) - b phi(b)) / Z -
  // ((phi(a) - phi(b)) / Z)^2). Tolerances: four standard errors of 2000 draws.
  const auto phi = [](double x) { return std::exp(-0.5 * x * x) / std::sqrt(2.0 * M_PI); };
  const auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  const double a = -2.0, b = 3.0, z = cdf(b) - cdf(a);
  const double shift = (phi(a) - phi(b)) / z;
  const double mean = 0.65 + 0.05 * shift;
  const double sd = 0.05 * std::sqrt(1.0 + (a * phi(a) - b * phi(b)) / z - shift * shift);
  const double n = static_cast<double>(kSeeds);
  const double sample_mean = sum / n;
  const double sample_sd = std::sqrt((sum2 - n * sample_mean * sample_mean) / (n - 1.0));
  EXPECT_NEAR(sample_mean, mean, 4.0 * sd / std::sqrt(n));
  EXPECT_NEAR(sample_sd, sd, 4.0 * sd / std::sqrt(2.0 * n));
  // Neighbouring seeds get unrelated sizes: the lag-one correlation is within noise.
  double lag = 0.0;
  for (std::size_t i = 0; i + 1 < kSeeds; ++i) {
    lag += (jobs[i].run_config.at("diameter_ratio").get<double>() - sample_mean) *
           (jobs[i + 1].run_config.at("diameter_ratio").get<double>() - sample_mean);
  }
  EXPECT_LT(std::abs(lag / ((n - 1.0) * sample_sd * sample_sd)), 4.0 / std::sqrt(n));

  // More seeds keep the others' sizes, and so their jobs.
  const std::vector<JobSpec> more =
      expand(from_text(head + dist + R"(, "seeds": {"count": 2001}})"));
  for (std::size_t i = 0; i < kSeeds; ++i) EXPECT_EQ(more[i].job_id, jobs[i].job_id) << i;
  // min and max default to mean -+ 3 sd within (0, 1].
  const Campaign d = from_text(head + R"("diameter_ratio_distribution": {"mean": 0.9, "sd": 0.05},
      "seeds": {"count": 2}})");
  EXPECT_DOUBLE_EQ(d.diameter_ratios->min, 0.75);
  EXPECT_DOUBLE_EQ(d.diameter_ratios->max, 1.0);

  // Refused, each at its pointer: another preset, a run that sets its own size, a mean outside
  // its bounds, a bound beyond the solver's range.
  auto e = error_of(R"({"name": "d", "kind": "ensemble", "seeds": {"count": 2},
      "run": {"preset": "coarse", "lambda": 2, "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "diameter_ratio_distribution": {"mean": 0.65, "sd": 0.05}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/diameter_ratio_distribution");
  EXPECT_EQ(e.errors()[0].rule, "preset");
  EXPECT_NE(std::string(e.what()).find("needs run.preset \"small\""), std::string::npos)
      << e.what();
  e = error_of(R"({"name": "d", "kind": "ensemble", "seeds": {"count": 2},
      "run": {"preset": "small", "diameter_ratio": 0.6,
              "protocol": {"kind": "monotonic", "rate_mm_s": 3}},
      "diameter_ratio_distribution": {"mean": 0.65, "sd": 0.05}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/run/diameter_ratio");
  e = error_of(head + R"("diameter_ratio_distribution": {"mean": 0.65, "sd": 0.05, "min": 0.7},
      "seeds": {"count": 2}})");
  ASSERT_EQ(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/diameter_ratio_distribution");
  EXPECT_EQ(e.errors()[0].rule, "bounds");
  e = error_of(head + R"("diameter_ratio_distribution": {"mean": 0.65, "sd": 0.05, "max": 1.2},
      "seeds": {"count": 2}})");
  ASSERT_GE(e.errors().size(), 1u);
  EXPECT_EQ(e.errors()[0].pointer, "/diameter_ratio_distribution/max");
}

TEST(Errors, UnreadableAndMalformedFilesAreCampaignErrors) {
  const TempDir dir;
  EXPECT_THROW(load_campaign_file(dir.path() / "none.json"), CampaignError);
  const auto bad = dir.write("bad.json", "{\"name\": \"x\",\n \"kind\": }");
  try {
    load_campaign_file(bad);
    ADD_FAILURE() << "accepted";
  } catch (const CampaignError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(bad.string() + ":2:10: ", 0), 0u) << e.what();
    EXPECT_TRUE(e.errors().empty());
  }
}

}  // namespace
}  // namespace tetragel::campaign
