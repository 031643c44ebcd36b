// The SQLite layer against a real database file: connection settings, statements, and write
// transactions under contention from a second connection.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "orchestrator/store/database.h"

namespace tetragel::store {
namespace {

namespace fs = std::filesystem;

class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_store_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::string pragma_text(Database& db, const char* pragma) {
  Statement q = db.prepare(std::string("PRAGMA ") + pragma);
  EXPECT_TRUE(q.step());
  return q.column_text(0);
}

TEST_F(DatabaseTest, CreatesFileAndFoldersWithWalForeignKeysAndBusyTimeout) {
  const fs::path path = dir_ / "nested" / "a.db";
  Database db(path);
  EXPECT_TRUE(fs::exists(path));
  EXPECT_EQ(pragma_text(db, "journal_mode"), "wal");
  EXPECT_EQ(pragma_text(db, "foreign_keys"), "1");
  EXPECT_EQ(pragma_text(db, "busy_timeout"), "5000");
}

TEST_F(DatabaseTest, DeleteJournalModeOnRequest) {
  DatabaseOptions options;
  options.journal = JournalMode::kDelete;
  options.busy_timeout = std::chrono::milliseconds(250);
  Database db(dir_ / "b.db", options);
  EXPECT_EQ(pragma_text(db, "journal_mode"), "delete");
  EXPECT_EQ(pragma_text(db, "busy_timeout"), "250");
}

TEST_F(DatabaseTest, MissingFileWithoutCreateIsAnError) {
  DatabaseOptions options;
  options.create = false;
  EXPECT_THROW(Database(dir_ / "missing.db", options), Error);
}

TEST_F(DatabaseTest, BindsByIndexAndNameAndReadsColumnsBack) {
  Database db(dir_ / "c.db");
  db.execute("CREATE TABLE t (i INTEGER, x REAL, s TEXT, b BLOB, n REAL)");
  const std::byte blob[] = {std::byte{0}, std::byte{255}, std::byte{7}};
  Statement insert = db.prepare("INSERT INTO t VALUES (?1, :x, @s, ?4, ?5)");
  insert.bind(1, std::int64_t{1} << 40)
      .bind(":x", 0.1)
      .bind("@s", std::string("h\xc3\xa9llo"))
      .bind_blob(4, blob)
      .bind(5, std::optional<double>());
  insert.run();
  EXPECT_EQ(db.changes(), 1);
  EXPECT_EQ(db.last_insert_rowid(), 1);

  Statement query = db.prepare("SELECT i, x, s, b, n FROM t");
  ASSERT_TRUE(query.step());
  EXPECT_EQ(query.column_count(), 5);
  EXPECT_EQ(query.column_name(1), "x");
  EXPECT_EQ(query.column_int64(0), std::int64_t{1} << 40);
  EXPECT_EQ(query.column_double(1), 0.1);  // REAL round-trips exactly
  EXPECT_EQ(query.column_text(2), "h\xc3\xa9llo");
  const auto back = query.column_blob(3);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[1], std::byte{255});
  EXPECT_TRUE(query.column_is_null(4));
  EXPECT_FALSE(query.column_optional_double(4).has_value());
  EXPECT_EQ(query.column_optional_int64(0), std::int64_t{1} << 40);
  EXPECT_FALSE(query.step());
}

TEST_F(DatabaseTest, UnknownParameterNameAndSecondStatementAreErrors) {
  Database db(dir_ / "d.db");
  db.execute("CREATE TABLE t (i INTEGER)");
  Statement insert = db.prepare("INSERT INTO t VALUES (:i)");
  EXPECT_THROW(insert.bind(":nope", 1), Error);
  EXPECT_THROW(db.prepare("SELECT 1; SELECT 2"), Error);
  EXPECT_THROW(db.prepare("SELEC 1"), Error);
}

TEST_F(DatabaseTest, StatementIsReusableAfterReset) {
  Database db(dir_ / "e.db");
  db.execute("CREATE TABLE t (i INTEGER PRIMARY KEY)");
  Statement insert = db.prepare("INSERT INTO t VALUES (?1)");
  for (int i = 0; i < 5; ++i) {
    insert.reset();
    insert.bind(1, i).run();
  }
  Statement count = db.prepare("SELECT count(*), sum(i) FROM t");
  ASSERT_TRUE(count.step());
  EXPECT_EQ(count.column_int64(0), 5);
  EXPECT_EQ(count.column_int64(1), 0 + 1 + 2 + 3 + 4);
}

TEST_F(DatabaseTest, ConstraintViolationCarriesTheSqliteCode) {
  Database db(dir_ / "f.db");
  db.execute(
      "CREATE TABLE p (id INTEGER PRIMARY KEY); CREATE TABLE c (p INTEGER REFERENCES p(id))");
  try {
    db.prepare("INSERT INTO c VALUES (42)").run();
    FAIL() << "a dangling foreign key must be rejected (foreign_keys is on)";
  } catch (const Error& error) {
    EXPECT_EQ(error.code() & 0xff, SQLITE_CONSTRAINT);
    EXPECT_FALSE(error.busy());
  }
}

TEST_F(DatabaseTest, TransactionRollsBackUnlessCommitted) {
  Database db(dir_ / "g.db");
  db.execute("CREATE TABLE t (i INTEGER)");
  {
    Transaction transaction(db);
    db.execute("INSERT INTO t VALUES (1)");
    EXPECT_TRUE(db.in_transaction());
  }
  EXPECT_FALSE(db.in_transaction());
  {
    Transaction transaction(db);
    db.execute("INSERT INTO t VALUES (2)");
    transaction.commit();
    EXPECT_EQ(transaction.attempts(), 1);
  }
  Statement q = db.prepare("SELECT group_concat(i) FROM t");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_text(0), "2");
}

TEST_F(DatabaseTest, NestedTransactionIsAnError) {
  Database db(dir_ / "h.db");
  Transaction outer(db);
  EXPECT_THROW(Transaction inner(db), Error);
}

// A second connection holds the write lock; BEGIN IMMEDIATE on the first meets SQLITE_BUSY
// after its (short) busy timeout, backs off and succeeds once the lock is released.
TEST_F(DatabaseTest, BeginImmediateRetriesWhileAnotherWriterHoldsTheLock) {
  const fs::path path = dir_ / "i.db";
  DatabaseOptions options;
  options.busy_timeout = std::chrono::milliseconds(10);
  Database writer(path, options);
  writer.execute("CREATE TABLE t (i INTEGER)");
  Database other(path, options);

  writer.execute("BEGIN IMMEDIATE");
  std::atomic<bool> released{false};
  std::thread holder([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    writer.execute("INSERT INTO t VALUES (1)");
    writer.execute("COMMIT");
    released = true;
  });
  TransactionOptions retry;
  retry.max_attempts = 50;
  retry.initial_backoff = std::chrono::milliseconds(5);
  retry.max_backoff = std::chrono::milliseconds(40);
  {
    Transaction transaction(other, retry);
    EXPECT_TRUE(released.load());
    EXPECT_GT(transaction.attempts(), 1);
    other.execute("INSERT INTO t VALUES (2)");
    transaction.commit();
  }
  holder.join();
  Statement q = other.prepare("SELECT count(*) FROM t");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_int64(0), 2);
}

TEST_F(DatabaseTest, BeginImmediateGivesUpAfterMaxAttempts) {
  const fs::path path = dir_ / "j.db";
  DatabaseOptions options;
  options.busy_timeout = std::chrono::milliseconds(1);
  Database writer(path, options);
  Database other(path, options);
  writer.execute("BEGIN IMMEDIATE");
  TransactionOptions retry;
  retry.max_attempts = 3;
  retry.initial_backoff = std::chrono::milliseconds(1);
  try {
    Transaction transaction(other, retry);
    FAIL() << "the lock is never released";
  } catch (const Error& error) {
    EXPECT_TRUE(error.busy());
  }
  writer.execute("ROLLBACK");
}

TEST_F(DatabaseTest, WalReadersDoNotBlockTheWriter) {
  const fs::path path = dir_ / "k.db";
  Database writer(path);
  writer.execute("CREATE TABLE t (i INTEGER); INSERT INTO t VALUES (1)");
  Database reader(path);
  reader.execute("BEGIN");
  Statement read = reader.prepare("SELECT count(*) FROM t");
  ASSERT_TRUE(read.step());
  EXPECT_EQ(read.column_int64(0), 1);
  {
    Transaction transaction(writer);
    writer.execute("INSERT INTO t VALUES (2)");
    transaction.commit();
  }
  // The reader's snapshot still sees one row until it ends its transaction.
  read.reset();
  ASSERT_TRUE(read.step());
  EXPECT_EQ(read.column_int64(0), 1);
  read.reset();
  reader.execute("COMMIT");
  ASSERT_TRUE(read.step());
  EXPECT_EQ(read.column_int64(0), 2);
}

}  // namespace
}  // namespace tetragel::store
