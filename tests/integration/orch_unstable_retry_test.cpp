// A realisation whose protocol goes unstable, through real campaigns: failure_policy
// unstable_step_halvings runs it again with the protocol's time step halved (tetragel-solver
// --time-step-factor), outside the retry budget, until it finishes or the halvings run out.
//
// The case is real, not a script: the small bead (0.6 x) with the time step at 0.35 of the
// Rayleigh time (the default is 0.1), loaded at 300 mm/s. Seed 1 prepares (the preparation
// stages are damped) and goes unstable in the loading at strain 0.27 with the full step and at
// 0.39 with half of it; with a quarter it reaches strain 0.5 (1.7, 2.3 and 3.5 s of one core).
// The solver is bit-deterministic for a build, and these are this machine's places. The margins
// are wide at half the step (a sphere moving 0.094 of the smallest radius per step, against the
// limit 0.05); at the full step the run trips at 0.0503, and would only trip later if it did not.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "orchestrator/stats/result_reader.h"
#include "tests/support/process.h"
#include "tests/support/sqlite_query.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const std::string kBin = std::string(TETRAGEL_BINARY_DIR) + "/bin/";

// The bead of this file's header; `policy` is the campaign's failure_policy.
Json campaign(const std::string& name, const Json& policy) {
  return {{"name", name},
          {"kind", "ensemble"},
          {"run",
           {{"preset", "small"},
            {"lambda", 2},
            {"diameter_ratio", 0.6},
            {"protocol", {{"kind", "monotonic"}, {"rate_mm_s", 300}, {"max_strain", 0.5}}},
            {"overrides", {{"dt_rayleigh_fraction", 0.35}}}}},
          {"seeds", {{"list", {1}}}},
          {"failure_policy", policy}};
}

class UnstableRetry : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_unstable_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = dir_ / "tetragel.db";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  test::Exit run(const Json& c, const std::vector<std::string>& extra = {}) {
    const fs::path file = dir_ / (c.at("name").get<std::string>() + ".json");
    std::ofstream(file) << c.dump(2);
    std::vector<std::string> argv = {kBin + "tetragel", "run",      file.string(), "--db",
                                     db_.string(),      "--format", "json"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return test::run_in(dir_, argv);
  }
  double number(const std::string& sql) {
    return test::query_number(db_, sql).value_or(std::nan(""));
  }
  // Every attempt's exit status and time-step factor, in order ("-" for NULL).
  std::string attempts() {
    std::string out;
    const int n = static_cast<int>(number("SELECT count(*) FROM attempts"));
    for (int i = 1; i <= n; ++i) {
      const std::string at = " FROM attempts WHERE number = " + std::to_string(i);
      const auto status = test::query_number(db_, "SELECT exit_status" + at);
      const auto factor = test::query_number(db_, "SELECT time_step_factor" + at);
      out += (status ? std::to_string(static_cast<int>(*status)) : "-") + "@" +
             (factor ? std::to_string(*factor).substr(0, 4) : "-") + " ";
    }
    return out;
  }

  fs::path dir_, db_;
};

TEST_F(UnstableRetry, WithoutHalvingsItFailsAtOnceAndWithThemItRunsAgainWithHalfTheStep) {
  const test::Exit e = run(campaign("c", {{"retries", 2}}));
  EXPECT_EQ(Json::parse(e.out).at("failed"), 1) << e.out << e.err;
  // Not retried: the same step goes unstable at the same place again.
  EXPECT_EQ(attempts(), "3@- ");
  const std::string error = test::query_text(db_, "SELECT error FROM attempts");
  // The solver's own words, without its log prefix, and what would help.
  EXPECT_NE(error.find("(simulation unstable): simulation unstable at t = "), std::string::npos)
      << error;
  EXPECT_NE(error.find("failure_policy.unstable_step_halvings"), std::string::npos) << error;

  // The user allows three halvings and a retry budget of 0, and retries the failed job. The
  // unstable attempt already made counts: the next starts at half the step, goes unstable again
  // and is re-queued within the run; a quarter of the step finishes. The third halving allowed
  // is not needed.
  const test::Exit again =
      run(campaign("c", {{"retries", 0}, {"unstable_step_halvings", 3}}), {"--retry-failed"});
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  const Json out = Json::parse(again.out);
  EXPECT_EQ(out.at("done"), 1) << again.out;
  EXPECT_EQ(out.at("smaller_step_requeued"), 1) << again.out;
  EXPECT_EQ(out.at("smaller_step_done"), 1) << again.out;
  EXPECT_EQ(attempts(), "3@- 3@0.50 0@0.25 ");
  // The halving within the run did not count against the retry budget of 0.
  EXPECT_EQ(number("SELECT failures FROM jobs"), 0.0);
  const std::string log = test::read_text(dir_ / "c" / "campaign.log");
  EXPECT_NE(log.find("went unstable, will run again with the protocol's time step x 0.25"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("protocol time step x 0.5"), std::string::npos) << log;
  // The result says the step it ran with, and that step is a quarter of the prepared bead's.
  const std::string path = test::query_text(db_, "SELECT path FROM results");
  const stats::ResultFile r = stats::read_result_file(path);
  EXPECT_EQ(r.derived.at("protocol_time_step_factor").get<double>(), 0.25);
  EXPECT_GE(r.derived.at("max_strain_reached").get<double>(), 0.5 - 1e-9);
  EXPECT_EQ(r.derived.value("ended_early", std::string("?")), "");
  // tetragel status says so too.
  const test::Exit status = test::run_in(dir_, {kBin + "tetragel", "status", "--campaign", "c",
                                                "--format", "json", "--db", db_.string()});
  ASSERT_EQ(status.code, 0) << status.err;
  const Json st = Json::parse(status.out);
  EXPECT_EQ(st.at("unstable_step_halvings"), 3);
  EXPECT_EQ(st.at("smaller_step_done"), 1);
  EXPECT_EQ(st.at("job_list").at(0).at("time_step_factor"), 0.25);
}

TEST_F(UnstableRetry, WhenTheHalvingsRunOutTheJobFails) {
  const test::Exit e = run(campaign("once", {{"retries", 2}, {"unstable_step_halvings", 1}}));
  EXPECT_EQ(Json::parse(e.out).at("failed"), 1) << e.out << e.err;
  EXPECT_EQ(attempts(), "3@- 3@0.50 ");
  const std::string reason = test::query_text(db_, "SELECT error FROM jobs");
  EXPECT_NE(reason.find("not retried"), std::string::npos) << reason;
}

TEST_F(UnstableRetry, AnInstabilityWhileTheBeadIsPreparedIsNotRetriedWithASmallerStep) {
  // At half the Rayleigh time the preparation itself goes unstable: the solver exits 4, and a
  // smaller protocol step cannot help it.
  Json c = campaign("prep", {{"retries", 2}, {"unstable_step_halvings", 2}});
  c["run"]["overrides"]["dt_rayleigh_fraction"] = 0.5;
  const test::Exit e = run(c);
  EXPECT_EQ(Json::parse(e.out).at("failed"), 1) << e.out << e.err;
  EXPECT_EQ(attempts(), "4@- ");
  const std::string error = test::query_text(db_, "SELECT error FROM attempts");
  EXPECT_NE(error.find("unstable while the bead was prepared"), std::string::npos) << error;
  EXPECT_NE(error.find("while preparing the bead: simulation unstable"), std::string::npos)
      << error;
}

// The factor applies to the protocol only: the same seed gives the same prepared bead, and only
// the loading's step changes.
TEST(TimeStepFactor, TheSameSeedPreparesTheSameBeadAndOnlyTheProtocolStepChanges) {
  const fs::path dir = fs::temp_directory_path() / ("tetragel_step_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "run.json") << R"({"preset": "small", "lambda": 2, "diameter_ratio": 0.52,
    "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.05}})";
  std::vector<stats::ResultFile> r;
  for (const std::string factor : {"1", "0.5"}) {
    const fs::path out = dir / ("r" + factor + ".h5");
    const test::Exit e = test::run_in(
        dir, {kBin + "tetragel-solver", "run", "--config", (dir / "run.json").string(), "--seed",
              "3", "--out", out.string(), "--quiet", "--time-step-factor", factor});
    ASSERT_EQ(e.code, 0) << e.err;
    r.push_back(stats::read_result_file(out));
  }
  // Every figure of the preparation but the run's total steps and wall time.
  for (const char* key : {"bead_diameter", "bead_volume_fraction", "precompaction_steps",
                          "shell_final_radius", "equilibration_steps", "equilibration_force_ratio"})
    EXPECT_EQ(r[0].preparation.at(key), r[1].preparation.at(key)) << key;
  EXPECT_EQ(r[0].packing_stats, r[1].packing_stats);
  // The bead rests between the walls' approach at either step: its height at contact agrees to
  // far better than the seed-to-seed scatter of a few per cent.
  const double h = r[0].derived.at("initial_height").get<double>();
  EXPECT_NEAR(r[1].derived.at("initial_height").get<double>(), h, 1e-3 * h);
  EXPECT_EQ(r[1].derived.at("protocol_time_step_factor").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(r[1].derived.at("protocol_dt_s").get<double>(),
                   0.5 * r[0].derived.at("protocol_dt_s").get<double>());
  // A scene sets its own step: the factor is refused as an input error (exit 2).
  std::ofstream(dir / "scene.json") << "{}";
  const test::Exit scene =
      test::run_in(dir, {kBin + "tetragel-solver", "run", "--config", (dir / "scene.json").string(),
                         "--out", (dir / "s.h5").string(), "--time-step-factor", "0.5"});
  EXPECT_EQ(scene.code, 2) << scene.err;
  EXPECT_NE(scene.err.find("--time-step-factor applies to bead runs only"), std::string::npos)
      << scene.err;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace tetragel
