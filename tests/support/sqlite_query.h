#pragma once
// One number from a results database that another process may be writing: opened read-only
// (WAL readers do not block the writer), with a busy timeout; for integration tests' checks of
// what the real binaries stored.
#include <sqlite3.h>

#include <filesystem>
#include <optional>
#include <string>

namespace tetragel::test {

// Opens `db` read-only, runs `sql` (its ?1 bound to `text` when given) and hands its first row
// to `read` when its first column is not NULL; false when any of that fails.
template <typename Read>
bool query_first(const std::filesystem::path& db, const std::string& sql,
                 const std::optional<std::string>& text, Read read) {
  sqlite3* handle = nullptr;
  bool found = false;
  if (sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(handle, 2000);
    sqlite3_stmt* q = nullptr;
    if (sqlite3_prepare_v2(handle, sql.c_str(), -1, &q, nullptr) == SQLITE_OK) {
      if (text) sqlite3_bind_text(q, 1, text->c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(q) == SQLITE_ROW && sqlite3_column_type(q, 0) != SQLITE_NULL) {
        read(q);
        found = true;
      }
    }
    sqlite3_finalize(q);
  }
  sqlite3_close(handle);
  return found;
}

// The first column of the first row of `sql` (its ?1 bound to `text` when given); nullopt when
// the file cannot be opened, the statement fails or gives no row, or the value is NULL.
inline std::optional<double> query_number(const std::filesystem::path& db, const std::string& sql,
                                          const std::optional<std::string>& text = {}) {
  std::optional<double> value;
  query_first(db, sql, text, [&](sqlite3_stmt* q) { value = sqlite3_column_double(q, 0); });
  return value;
}

// The same as text; "" when there is none.
inline std::string query_text(const std::filesystem::path& db, const std::string& sql) {
  std::string value;
  query_first(db, sql, std::nullopt, [&](sqlite3_stmt* q) {
    value = reinterpret_cast<const char*>(sqlite3_column_text(q, 0));
  });
  return value;
}

}  // namespace tetragel::test
