// Ordered migrations: a fresh database gets every migration, an older one the missing ones in
// order and atomically, a newer one is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <thread>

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
