// Ordered migrations: a fresh database gets every migration, an older one the missing ones in
// order and atomically, a newer one is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "orchestrator/campaign/campaign.h"
#include "orchestrator/store/migrations.h"

namespace tetragel::store {
namespace {

namespace fs = std::filesystem;

class MigrationsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = fs::temp_directory_path() /
            ("tetragel_migrations_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db");
    remove();
  }
  void TearDown() override { remove(); }
  void remove() {
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(path_.string() + suffix);
  }
  fs::path path_;
};

bool has_table(Database& db, const std::string& name) {
  Statement q = db.prepare("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?1");
  q.bind(1, name);
  q.step();
  return q.column_int64(0) == 1;
}

TEST_F(MigrationsTest, ListIsOrderedFromOne) {
  const auto list = migrations();
  ASSERT_FALSE(list.empty());
  for (std::size_t i = 0; i < list.size(); ++i) {
    EXPECT_EQ(list[i].id, static_cast<int>(i) + 1);
    EXPECT_FALSE(list[i].description.empty());
  }
  EXPECT_EQ(latest_schema_version(), list.back().id);
}

TEST_F(MigrationsTest, FreshDatabaseGetsTheRecordingTables) {
  Database db = open_results_database(path_);
  EXPECT_EQ(schema_version(db), latest_schema_version());
  for (const char* table :
       {"schema_version", "recording_sets", "recordings", "recording_samples"}) {
    EXPECT_TRUE(has_table(db, table)) << table;
  }
  Statement q = db.prepare("SELECT description, applied_at FROM schema_version WHERE version = 1");
  ASSERT_TRUE(q.step());
  EXPECT_NE(q.column_text(0).find("recordings"), std::string::npos);
  EXPECT_EQ(q.column_text(1).size(), std::string("2025-01-01T00:00:00.000Z").size());
}

TEST_F(MigrationsTest, ReopeningAppliesNothing) {
  { Database db = open_results_database(path_); }
  Database db(path_);
  EXPECT_EQ(migrate(db), 0);
  Statement q = db.prepare("SELECT count(*) FROM schema_version");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_int64(0), latest_schema_version());
}

constexpr std::array kThree = {
    Migration{1, "a", "CREATE TABLE a (x INTEGER)"},
    Migration{2, "b", "CREATE TABLE b (y INTEGER); INSERT INTO a VALUES (2)"},
    Migration{3, "c", "ALTER TABLE b ADD COLUMN z TEXT; INSERT INTO a VALUES (3)"},
};

TEST_F(MigrationsTest, OlderDatabaseGetsTheMissingMigrationsInOrder) {
  {
    Database db(path_);
    EXPECT_EQ(migrate(db, std::span(kThree).first(1)), 1);
    EXPECT_EQ(schema_version(db), 1);
  }
  Database db(path_);
  EXPECT_EQ(migrate(db, kThree), 2);
  EXPECT_EQ(schema_version(db), 3);
  // Migration 3 altered the table migration 2 created, and both wrote into a in id order.
  Statement q = db.prepare("SELECT group_concat(x) FROM (SELECT x FROM a ORDER BY rowid)");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_text(0), "2,3");
  db.execute("INSERT INTO b (y, z) VALUES (1, 'ok')");
}

TEST_F(MigrationsTest, FailingMigrationLeavesTheDatabaseUntouched) {
  constexpr std::array broken = {
      Migration{1, "a", "CREATE TABLE a (x INTEGER)"},
      Migration{2, "bad", "CREATE TABLE b (y INTEGER); INSERT INTO missing VALUES (1)"},
  };
  Database db(path_);
  try {
    migrate(db, broken);
    FAIL() << "migration 2 refers to a missing table";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("migration 2 (bad)"), std::string::npos);
  }
  // All or nothing: not even migration 1 or the version table stayed.
  EXPECT_EQ(schema_version(db), 0);
  EXPECT_FALSE(has_table(db, "a"));
  EXPECT_FALSE(has_table(db, "b"));
  EXPECT_FALSE(db.in_transaction());
}

TEST_F(MigrationsTest, NewerDatabaseIsRefused) {
  {
    Database db(path_);
    migrate(db, kThree);
  }
  Database db(path_);
  try {
    migrate(db, std::span(kThree).first(2));
    FAIL() << "a version-3 database must not be used by a version-2 build";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("newer"), std::string::npos);
  }
}

TEST_F(MigrationsTest, OutOfOrderListIsRejected) {
  constexpr std::array gap = {Migration{1, "a", "SELECT 1"}, Migration{3, "c", "SELECT 1"}};
  Database db(path_);
  EXPECT_THROW(migrate(db, gap), Error);
}

TEST_F(MigrationsTest, Version3StoresReKeyTheirMechanismRunsAndReAggregate) {
  // A store written before mechanisms were part of a parameter set: the run with a Maxwell
  // element carries the id of the same model without it.
  const nlohmann::json plain = nlohmann::json::parse(R"({"preset": "small", "lambda": 2,
      "overrides": {}, "protocol": {"kind": "monotonic", "rate_mm_s": 1}})");
  nlohmann::json with = plain;
  with["mechanisms"] = {{"maxwell", {{"stiffness_ratio", 2}, {"relaxation_time_s", 1}}}};
  const std::string old_id = campaign::param_set_id(plain, {}, "1.0");
  ASSERT_NE(old_id, campaign::param_set_id(with, {}, "1.0"));
  {
    Database db(path_);
    ASSERT_EQ(migrate(db, migrations().first(3)), 3);
    db.execute(R"sql(
      INSERT INTO campaigns (id, name, kind, definition_json, definition_sha256, retries,
                             on_failure, aggregates_stale, created_at, updated_at)
      VALUES (1, 'plain', 'ensemble', '{}', 'x', 0, 'keep_going', 0, 't', 't'),
             (2, 'with', 'calibration', ')sql" +
               nlohmann::json{{"run", with}}.dump() +
               R"sql(', 'y', 0, 'keep_going', 0, 't', 't');)sql");
    Statement job = db.prepare(
        "INSERT INTO jobs (job_id, kind, config_json, seed, param_set_id, rate_mm_s, protocol, "
        "solver_version, created_at, updated_at) "
        "VALUES (?1, 'bead', ?2, 1, ?3, 1, 'monotonic', '1.0', 't', 't')");
    job.bind(1, std::string(64, 'a')).bind(2, plain.dump()).bind(3, old_id).run();
    job.reset();
    job.bind(1, std::string(64, 'b')).bind(2, with.dump()).bind(3, old_id).run();
    db.execute("INSERT INTO campaign_jobs VALUES (1, '" + std::string(64, 'a') + "', 0), (2, '" +
               std::string(64, 'b') + "', 0)");
    db.execute("UPDATE campaigns SET aggregates_stale = 0");
    db.execute(
        "INSERT INTO calibration_points (campaign_id, position, stage, iteration, "
        "parameters_json, param_set_id) VALUES (2, 0, 'factorial', 0, '{}', '" +
        old_id + "')");
  }
  Database db(path_);
  EXPECT_EQ(migrate(db), latest_schema_version() - 3);
  auto text = [&](const std::string& sql) {
    Statement q = db.prepare(sql);
    EXPECT_TRUE(q.step()) << sql;
    return q.column_text(0);
  };
  // The run with the mechanism now has the id a fresh expansion gives it; the other is as it was.
  EXPECT_EQ(text("SELECT param_set_id FROM jobs WHERE job_id LIKE 'b%'"),
            campaign::param_set_id(with, {}, "1.0"));
  EXPECT_EQ(text("SELECT param_set_id FROM jobs WHERE job_id LIKE 'a%'"), old_id);
  EXPECT_EQ(text("SELECT param_set_id FROM calibration_points"),
            campaign::param_set_id(with, {}, "1.0"));
  // Only the campaign holding a re-keyed job re-aggregates.
  EXPECT_EQ(text("SELECT group_concat(aggregates_stale) FROM (SELECT aggregates_stale FROM "
                 "campaigns ORDER BY id)"),
            "0,1");
}

TEST_F(MigrationsTest, TwoProcessesOpeningAFreshFileMigrateOnce) {
  // Two connections race; BEGIN IMMEDIATE serialises them and the loser sees the new version
  // inside its transaction, so every migration is recorded exactly once.
  std::thread first([&] { Database db = open_results_database(path_); });
  std::thread second([&] { Database db = open_results_database(path_); });
  first.join();
  second.join();
  Database db(path_);
  Statement q = db.prepare("SELECT count(*), count(DISTINCT version) FROM schema_version");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_int64(0), latest_schema_version());
  EXPECT_EQ(q.column_int64(1), latest_schema_version());
}

}  // namespace
}  // namespace tetragel::store
