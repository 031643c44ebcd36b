#pragma once
// A thin RAII layer over SQLite: one connection (Database), prepared statements (Statement) and
// write transactions (Transaction). Everything the orchestrator keeps in the results database
// goes through these three types; the tables themselves live in migrations.cpp.
//
// Conventions:
//   * Every failure throws store::Error with SQLite's message, its result code and, where there
//     is one, the SQL text; nothing returns an error code.
//   * Connections are not shared between threads: open one per thread (SQLite's default
//     serialized mode would allow sharing, but the statements would then interleave).
//   * Write transactions use BEGIN IMMEDIATE so that two writers fail at BEGIN, where a retry is
//     safe, rather than at COMMIT after work was done.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace tetragel::store {

class Error : public std::runtime_error {
 public:
  Error(const std::string& message, int sqlite_code);
  // The primary SQLite result code (SQLITE_BUSY, SQLITE_CONSTRAINT, ...).
  int code() const { return code_; }
  bool busy() const;

 private:
  int code_;
};

enum class JournalMode {
  kWal,     // readers never block the writer; the default (needs a local file system)
  kDelete,  // classic rollback journal, for file systems where WAL's shared memory fails (NFS)
};

struct DatabaseOptions {
  JournalMode journal = JournalMode::kWal;
  // How long a statement waits for another connection's lock before SQLITE_BUSY.
  std::chrono::milliseconds busy_timeout{5000};
  // Create the file (and its parent folders) when it does not exist.
  bool create = true;
  bool read_only = false;
};

class Statement;

class Database {
 public:
  explicit Database(const std::filesystem::path& path, const DatabaseOptions& options = {});
  ~Database();
  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows (schema text, PRAGMAs).
  void execute(std::string_view sql);
  Statement prepare(std::string_view sql);

  std::int64_t last_insert_rowid() const;
  // Rows changed by the most recent INSERT, UPDATE or DELETE.
  int changes() const;
  bool in_transaction() const;

  const std::filesystem::path& path() const { return path_; }
  const DatabaseOptions& options() const { return options_; }
  sqlite3* handle() { return db_; }

 private:
  void close() noexcept;

  sqlite3* db_ = nullptr;
  std::filesystem::path path_;
  DatabaseOptions options_;
};

// A prepared statement. Parameters are bound by 1-based index or by name (":name", "@name",
// "$name" — the name includes its prefix); columns are read by 0-based index.
class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind(int index, const std::string& text) {
    return bind(index, std::string_view(text));
  }
  Statement& bind_blob(int index, std::span<const std::byte> bytes);
  Statement& bind_null(int index);
  // std::nullopt binds NULL.
  template <typename T>
  Statement& bind(int index, const std::optional<T>& value) {
    return value ? bind(index, *value) : bind_null(index);
  }
  template <typename T>
  Statement& bind(std::string_view name, const T& value) {
    return bind(parameter_index(name), value);
  }
  Statement& bind_null(std::string_view name) { return bind_null(parameter_index(name)); }
  int parameter_index(std::string_view name) const;

  // Advances to the next row: true while there is one, false when the statement is done.
  bool step();
  // Steps a statement that must not return rows (INSERT, UPDATE, DELETE).
  void run();
  // Makes the statement reusable; bindings are kept unless cleared.
  void reset();
  void clear_bindings();

  int column_count() const;
  std::string column_name(int index) const;
  bool column_is_null(int index) const;
  std::int64_t column_int64(int index) const;
  double column_double(int index) const;
  std::string column_text(int index) const;
  std::vector<std::byte> column_blob(int index) const;
  std::optional<std::int64_t> column_optional_int64(int index) const;
  std::optional<double> column_optional_double(int index) const;
  std::optional<std::string> column_optional_text(int index) const;

  std::string sql() const;

 private:
  void check_bind(int rc, int index) const;

  sqlite3_stmt* stmt_ = nullptr;
  sqlite3* db_ = nullptr;
};

struct TransactionOptions {
  // BEGIN IMMEDIATE is retried this many times when another writer holds the lock beyond the
  // connection's busy timeout, with the pause doubling from initial_backoff up to max_backoff.
  int max_attempts = 8;
  std::chrono::milliseconds initial_backoff{20};
  std::chrono::milliseconds max_backoff{2000};
};

// A write transaction: BEGIN IMMEDIATE on construction, ROLLBACK on destruction unless commit()
// was called. Nested use is an error (SQLite has no nested BEGIN; use SAVEPOINT if ever needed).
class Transaction {
 public:
  explicit Transaction(Database& db, const TransactionOptions& options = {});
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();
  // How many BEGIN attempts it took (1 when the lock was free); for tests and diagnostics.
  int attempts() const { return attempts_; }

 private:
  Database& db_;
  TransactionOptions options_;
  bool open_ = false;
  int attempts_ = 0;
};

}  // namespace tetragel::store
