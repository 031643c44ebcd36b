// Aggregation into the database against statistics worked out by hand from curves chosen so
// that the answers are simple numbers; partial and failed realisations; idempotence.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "orchestrator/stats/aggregate.h"
#include "orchestrator/store/jobs.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/sha256.h"

namespace tetragel::stats {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class AggregateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_aggregate_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = std::make_unique<store::Database>(store::open_results_database(dir_ / "t.db"));
    store_ = std::make_unique<store::JobStore>(*db_);
  }
  void TearDown() override {
    store_.reset();
    db_.reset();
    fs::remove_all(dir_);
  }

  static store::NewJob bead(std::uint64_t seed, double rate) {
    store::NewJob j;
    j.kind = store::JobKind::kBead;
    j.config = {{"preset", "small"}, {"protocol", {{"kind", "monotonic"}, {"rate_mm_s", rate}}}};
    j.seed = seed;
    j.rate_mm_s = rate;
    j.protocol = "monotonic";
    j.param_set_id = "p";
    j.solver_version = "test";
    j.job_id = json::sha256_hex(std::to_string(seed) + "@" + std::to_string(rate));
    return j;
  }

  // Realisation k's curve: F = (k + 1) * strain on 0 .. max_strain in steps of 0.005, written as
  // the solver writes its grid (accumulated), and a scalar force_at_0.2 = 0.2 (k + 1).
  store::ResultRecord result(int k, double max_strain) {
    const std::string bytes = "result " + std::to_string(k) + " " + std::to_string(max_strain);
    const fs::path path = dir_ / (std::to_string(k) + "_" + std::to_string(max_strain) + ".h5");
    std::ofstream(path) << bytes;
    store::ResultRecord r;
    r.path = path;
    r.sha256 = json::sha256_hex(bytes);
    r.bytes = static_cast<std::int64_t>(bytes.size());
    r.solver_version = "test";
    for (double e = 0.0; e <= max_strain + 1e-12; e += 0.005) {
      r.curve_strain.push_back(e);
      r.curve_force.push_back((k + 1) * e);
    }
    r.scalars = {{"force_at_0.2", 0.2 * (k + 1)}, {"n_water", 500.0 + k}};
    return r;
  }

  std::int64_t campaign_id() { return store_->find_campaign("c")->id; }

  // Submits `jobs`, claims them all and lets `finish` decide each one's fate.
  void submit(const std::vector<store::NewJob>& jobs) {
    store::CampaignRecord c;
    c.name = "c";
    c.kind = "ensemble";
    c.definition = Json::object();
    c.definition_sha256 = json::sha256_hex("{}");
    store_->submit(c, jobs);
  }

  fs::path dir_;
  std::unique_ptr<store::Database> db_;
  std::unique_ptr<store::JobStore> store_;
};

TEST_F(AggregateTest, EnvelopeAndScalarsEqualHandComputedStatistics) {
  // Three realisations F = 1e, 2e, 3e to strain 0.6, 0.6 and 0.3: at strain e <= 0.3 the forces
  // are e, 2e, 3e (mean 2e, s = e, CV 0.5); beyond 0.3 only the first two (mean 1.5e,
  // s = e / sqrt(2)).
  submit({bead(1, 3.0), bead(2, 3.0), bead(3, 3.0)});
  const auto claims = store_->claim(campaign_id(), store::current_owner(), 3);
  ASSERT_EQ(claims.size(), 3u);
  const double reach[] = {0.6, 0.6, 0.3};
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(store_->record_success(claims[k], result(k, reach[k])));

  const auto reports = aggregate_campaign(*db_, campaign_id());
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_FALSE(reports[0].partial);
  EXPECT_EQ(reports[0].n_done, 3u);
  const auto groups = stored_groups(*db_, campaign_id());
  ASSERT_EQ(groups.size(), 1u);
  const auto envelope = stored_envelope(*db_, groups[0].id);
  ASSERT_EQ(envelope.size(), 121u);
  // Relative tolerance 1e-12: the forces are products of doubles and their statistics a few
  // additions, so only rounding separates them from the exact values.
  for (std::size_t i = 1; i < envelope.size(); ++i) {
    const double e = 0.005 * static_cast<double>(i);
    const Summary& f = envelope[i].force;
    EXPECT_NEAR(envelope[i].strain, e, 1e-15);
    if (e <= 0.3 + 1e-12) {
      ASSERT_EQ(f.n, 3u) << e;
      EXPECT_NEAR(*f.mean, 2 * e, 1e-12 * e);
      EXPECT_NEAR(*f.s, e, 1e-12 * e);
      EXPECT_NEAR(*f.cv, 0.5, 1e-12);
      EXPECT_NEAR(*f.min, e, 1e-12 * e);
      EXPECT_NEAR(*f.max, 3 * e, 1e-12 * e);
    } else {
      ASSERT_EQ(f.n, 2u) << e;
      EXPECT_NEAR(*f.mean, 1.5 * e, 1e-12 * e);
      EXPECT_NEAR(*f.s, e / std::sqrt(2.0), 1e-12 * e);
    }
  }
  std::map<std::string, Summary> scalars;
  for (const auto& [name, s] : stored_scalars(*db_, groups[0].id)) scalars[name] = s;
  EXPECT_NEAR(*scalars.at("force_at_0.2").mean, 0.4, 1e-15);  // 0.2, 0.4, 0.6
  EXPECT_NEAR(*scalars.at("force_at_0.2").s, 0.2, 1e-15);
  EXPECT_NEAR(*scalars.at("n_water").mean, 501.0, 1e-12);
  EXPECT_NEAR(*scalars.at("n_water").s, 1.0, 1e-12);

  // Arbitrary strains interpolate each realisation: at 0.3125 (between grid points) only the
  // two curves that reach it count.
  const auto at = force_at_strains(*db_, campaign_id(), groups[0].key, {0.3125, 0.1});
  EXPECT_EQ(at[0].n, 2u);
  EXPECT_NEAR(*at[0].mean, 1.5 * 0.3125, 1e-12);
  EXPECT_EQ(at[1].n, 3u);
  EXPECT_NEAR(*at[1].mean, 0.2, 1e-12);
}

TEST_F(AggregateTest, PartialAndFailedRealisationsAreCountedNotMixedIn) {
  submit({bead(1, 0.5), bead(2, 0.5), bead(3, 0.5), bead(4, 0.5), bead(1, 1.0)});
  const auto claims = store_->claim(campaign_id(), store::current_owner(), 3);
  ASSERT_TRUE(store_->record_success(claims[0], result(0, 0.6)));
  ASSERT_TRUE(store_->record_success(claims[1], result(1, 0.6)));
  store::AttemptFailure f;
  f.error = "solver exited with status 3";
  ASSERT_EQ(store_->record_failure(claims[2], f, 0), store::FailureOutcome::kFailed);

  const auto reports = aggregate_campaign(*db_, campaign_id());
  ASSERT_EQ(reports.size(), 2u);  // by rate: 0.5 then 1.0
  EXPECT_EQ(reports[0].key.rate_mm_s, 0.5);
  EXPECT_EQ(reports[0].n_jobs, 4u);
  EXPECT_EQ(reports[0].n_done, 2u);
  EXPECT_EQ(reports[0].n_failed, 1u);
  EXPECT_EQ(reports[0].n_pending, 1u);
  EXPECT_TRUE(reports[0].partial);
  EXPECT_EQ(reports[1].n_done, 0u);
  EXPECT_TRUE(reports[1].partial);
  const auto groups = stored_groups(*db_, campaign_id());
  const auto envelope = stored_envelope(*db_, groups[0].id);
  EXPECT_EQ(envelope[20].force.n, 2u);  // the failed one is not there
  EXPECT_NEAR(*envelope[20].force.mean, 1.5 * 0.1, 1e-12);
  EXPECT_EQ(stored_envelope(*db_, groups[1].id)[20].force.n, 0u);
}

TEST_F(AggregateTest, ReaggregationIsIdempotentAndFollowsNewResults) {
  submit({bead(1, 3.0), bead(2, 3.0)});
  const auto claims = store_->claim(campaign_id(), store::current_owner(), 2);
  ASSERT_TRUE(store_->record_success(claims[0], result(0, 0.6)));
  ASSERT_TRUE(aggregate_campaign(*db_, campaign_id()).at(0).rewritten);
  const std::string computed = stored_groups(*db_, campaign_id()).at(0).computed_at;
  EXPECT_TRUE(aggregates_current(*db_, campaign_id()));
  EXPECT_FALSE(aggregate_campaign(*db_, campaign_id()).at(0).rewritten);
  EXPECT_EQ(stored_groups(*db_, campaign_id()).at(0).computed_at, computed);

  ASSERT_TRUE(store_->record_success(claims[1], result(1, 0.6)));
  EXPECT_FALSE(aggregates_current(*db_, campaign_id()));
  const auto r = aggregate_campaign(*db_, campaign_id());
  EXPECT_TRUE(r.at(0).rewritten);
  EXPECT_FALSE(r.at(0).partial);
  const auto groups = stored_groups(*db_, campaign_id());
  EXPECT_EQ(stored_envelope(*db_, groups.at(0).id)[10].force.n, 2u);
}

}  // namespace
}  // namespace tetragel::stats
