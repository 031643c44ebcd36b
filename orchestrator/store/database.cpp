#include "orchestrator/store/database.h"

#include <sqlite3.h>

#include <algorithm>
#include <thread>
#include <utility>

namespace tetragel::store {
namespace {

[[noreturn]] void fail(sqlite3* db, int rc, std::string_view what) {
  std::string message(what);
  message += ": ";
  message += db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw Error(message, rc);
}

// Runs `step` until it does not fail with SQLITE_BUSY/LOCKED, at most options.max_attempts times,
// the pause doubling from initial_backoff up to max_backoff; the last error goes to the caller.
template <typename Step>
void retry_while_busy(const TransactionOptions& options, Step step) {
  auto backoff = options.initial_backoff;
  for (int attempt = 1;; ++attempt) {
    try {
      step();
      return;
    } catch (const Error& error) {
      if (!error.busy() || attempt >= options.max_attempts) throw;
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, options.max_backoff);
  }
}

}  // namespace

Error::Error(const std::string& message, int sqlite_code)
    : std::runtime_error(message), code_(sqlite_code) {}

bool Error::busy() const {
  const int primary = code_ & 0xff;
  return primary == SQLITE_BUSY || primary == SQLITE_LOCKED;
}

// ---------------------------------------------------------------------------------------------
Database::Database(const std::filesystem::path& path, const DatabaseOptions& options)
    : path_(path), options_(options) {
  if (options.create && !options.read_only && path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path());
  }
  int flags = SQLITE_OPEN_NOMUTEX;
  if (options.read_only) {
    flags |= SQLITE_OPEN_READONLY;
  } else {
    flags |= SQLITE_OPEN_READWRITE;
    if (options.create) flags |= SQLITE_OPEN_CREATE;
  }
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string message = "cannot open database " + path.string() + ": " +
                                (db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
    close();
    throw Error(message, rc);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, static_cast<int>(options.busy_timeout.count()));
  try {
    execute("PRAGMA foreign_keys = ON");
    if (!options.read_only) {
      // journal_mode returns a row, so it cannot go through execute(). Switching a fresh file
      // to WAL needs its exclusive lock; when two processes open the file at once, both hold
      // SHARED and SQLite answers one of them SQLITE_BUSY at once instead of calling the busy
      // handler (waiting could deadlock). That one retries, with the transactions' backoff.
      Statement journal(*this, options.journal == JournalMode::kWal
                                   ? "PRAGMA journal_mode = WAL"
                                   : "PRAGMA journal_mode = DELETE");
      retry_while_busy(TransactionOptions{}, [&] { journal.step(); });
      const std::string mode = journal.column_text(0);
      const std::string wanted = options.journal == JournalMode::kWal ? "wal" : "delete";
      if (mode != wanted) {
        throw Error("database " + path.string() + ": journal mode stays '" + mode + "', wanted '" +
                        wanted + "'",
                    SQLITE_ERROR);
      }
      // WAL with synchronous=NORMAL is durable across application crashes and only loses the
      // last transactions on power loss; FULL is kept for the rollback journal.
      execute(options.journal == JournalMode::kWal ? "PRAGMA synchronous = NORMAL"
                                                   : "PRAGMA synchronous = FULL");
    }
  } catch (...) {
    close();
    throw;
  }
}

Database::~Database() { close(); }

Database::Database(Database&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)),
      path_(std::move(other.path_)),
      options_(other.options_) {}

Database& Database::operator=(Database&& other) noexcept {
  if (this != &other) {
    close();
    db_ = std::exchange(other.db_, nullptr);
    path_ = std::move(other.path_);
    options_ = other.options_;
  }
  return *this;
}

void Database::close() noexcept {
  if (db_ != nullptr) {
    // sqlite3_close_v2 defers the close until every statement is finalized, so a Statement that
    // outlives its Database (a bug, but not a crash) is still safe.
    sqlite3_close_v2(db_);
    db_ = nullptr;
  }
}

void Database::execute(std::string_view sql) {
  const std::string text(sql);
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message);
  if (rc != SQLITE_OK) {
    std::string what = message != nullptr ? message : sqlite3_errstr(rc);
    sqlite3_free(message);
    throw Error(what + " (in: " + text.substr(0, 200) + ")", rc);
  }
}

Statement Database::prepare(std::string_view sql) { return Statement(*this, sql); }

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }

int Database::changes() const { return sqlite3_changes(db_); }

bool Database::in_transaction() const { return sqlite3_get_autocommit(db_) == 0; }

// ---------------------------------------------------------------------------------------------
Statement::Statement(Database& db, std::string_view sql) : db_(db.handle()) {
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt_, &tail);
  if (rc != SQLITE_OK) {
    fail(db_, rc, "cannot prepare '" + std::string(sql.substr(0, 200)) + "'");
  }
  if (stmt_ == nullptr) {
    throw Error("empty SQL statement", SQLITE_MISUSE);
  }
  const std::string_view rest(tail, static_cast<std::size_t>(sql.data() + sql.size() - tail));
  if (rest.find_first_not_of(" \t\r\n;") != std::string_view::npos) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    throw Error("prepare() takes one statement; use execute() for scripts: '" +
                    std::string(sql.substr(0, 200)) + "'",
                SQLITE_MISUSE);
  }
}

Statement::~Statement() {
  if (stmt_ != nullptr) sqlite3_finalize(stmt_);
}

Statement::Statement(Statement&& other) noexcept
    : stmt_(std::exchange(other.stmt_, nullptr)), db_(other.db_) {}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    stmt_ = std::exchange(other.stmt_, nullptr);
    db_ = other.db_;
  }
  return *this;
}

void Statement::check_bind(int rc, int index) const {
  if (rc != SQLITE_OK) {
    fail(db_, rc, "cannot bind parameter " + std::to_string(index) + " of '" + sql() + "'");
  }
}

Statement& Statement::bind(int index, std::int64_t value) {
  check_bind(sqlite3_bind_int64(stmt_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, double value) {
  check_bind(sqlite3_bind_double(stmt_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, std::string_view text) {
  check_bind(
      sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
      index);
  return *this;
}

Statement& Statement::bind_blob(int index, std::span<const std::byte> bytes) {
  check_bind(sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT),
             index);
  return *this;
}

Statement& Statement::bind_null(int index) {
  check_bind(sqlite3_bind_null(stmt_, index), index);
  return *this;
}

int Statement::parameter_index(std::string_view name) const {
  const int index = sqlite3_bind_parameter_index(stmt_, std::string(name).c_str());
  if (index == 0) {
    throw Error("no parameter '" + std::string(name) + "' in '" + sql() + "'", SQLITE_RANGE);
  }
  return index;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // The statement must be reset before it can run again; do it so a caller can retry.
  sqlite3_reset(stmt_);
  fail(db_, rc, "cannot run '" + sql() + "'");
}

void Statement::run() {
  if (step()) {
    throw Error("statement returned rows where none were expected: '" + sql() + "'", SQLITE_MISUSE);
  }
}

void Statement::reset() { sqlite3_reset(stmt_); }

void Statement::clear_bindings() { sqlite3_clear_bindings(stmt_); }

int Statement::column_count() const { return sqlite3_column_count(stmt_); }

std::string Statement::column_name(int index) const {
  const char* name = sqlite3_column_name(stmt_, index);
  return name != nullptr ? name : "";
}

bool Statement::column_is_null(int index) const {
  return sqlite3_column_type(stmt_, index) == SQLITE_NULL;
}

std::int64_t Statement::column_int64(int index) const { return sqlite3_column_int64(stmt_, index); }

double Statement::column_double(int index) const { return sqlite3_column_double(stmt_, index); }

std::string Statement::column_text(int index) const {
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, index));
  if (text == nullptr) return {};
  return std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, index)));
}

std::vector<std::byte> Statement::column_blob(int index) const {
  const auto* data = static_cast<const std::byte*>(sqlite3_column_blob(stmt_, index));
  const auto size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, index));
  if (data == nullptr) return {};
  return std::vector<std::byte>(data, data + size);
}

std::optional<std::int64_t> Statement::column_optional_int64(int index) const {
  if (column_is_null(index)) return std::nullopt;
  return column_int64(index);
}

std::optional<double> Statement::column_optional_double(int index) const {
  if (column_is_null(index)) return std::nullopt;
  return column_double(index);
}

std::optional<std::string> Statement::column_optional_text(int index) const {
  if (column_is_null(index)) return std::nullopt;
  return column_text(index);
}

std::string Statement::sql() const {
  const char* text = stmt_ != nullptr ? sqlite3_sql(stmt_) : nullptr;
  return text != nullptr ? std::string(text).substr(0, 200) : std::string();
}

// ---------------------------------------------------------------------------------------------
Transaction::Transaction(Database& db, const TransactionOptions& options)
    : db_(db), options_(options) {
  if (db.in_transaction()) {
    throw Error("a transaction is already open on " + db.path().string(), SQLITE_MISUSE);
  }
  retry_while_busy(options, [&] {
    ++attempts_;
    db_.execute("BEGIN IMMEDIATE");
  });
  open_ = true;
}

Transaction::~Transaction() {
  if (open_) {
    try {
      db_.execute("ROLLBACK");
    } catch (const Error&) {
      // SQLite may already have rolled back (after SQLITE_FULL, SQLITE_IOERR, ...); there is
      // nothing left to undo and a destructor must not throw.
    }
  }
}

void Transaction::commit() {
  if (!open_) {
    throw Error("commit() on a transaction that is not open", SQLITE_MISUSE);
  }
  // With the rollback journal a COMMIT can meet readers still holding SHARED locks; the busy
  // timeout waits for them, and a retry after it is still safe because nothing was written yet.
  retry_while_busy(options_, [&] { db_.execute("COMMIT"); });
  open_ = false;
}

}  // namespace tetragel::store
