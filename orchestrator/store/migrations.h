#pragma once
// The results database's schema, as an ordered list of migrations. A database records which
// migrations it has in table schema_version; opening it applies the missing ones in order, all
// inside one write transaction, so a database is always at one well-defined version.
//
// Adding tables: append a Migration with the next id to the list in migrations.cpp and document
// the tables in docs/database.md. Never edit or reorder a migration that has shipped: databases
// in the field already have it.
#include <filesystem>
#include <span>
#include <string_view>

#include "orchestrator/store/database.h"

namespace tetragel::store {

struct Migration {
  int id;                        // 1, 2, 3, ... without gaps
  std::string_view description;  // one line, stored in schema_version
  std::string_view sql;          // any number of statements
  // Work SQL cannot do (re-computing an identity), run after `sql` in the same transaction.
  void (*after)(Database&) = nullptr;
};

// All migrations, ordered by id.
std::span<const Migration> migrations();

// The newest version this build knows.
int latest_schema_version();

// The version of an open database: 0 for a fresh file (no schema_version table).
int schema_version(Database& db);

// Applies every migration newer than the database's version. Throws store::Error if the
// database is newer than this build (it was written by a later tetragel).
// Returns how many migrations were applied.
int migrate(Database& db);
// The same for any ordered list (ids strictly increasing); the tests use it to check upgrades
// across several versions.
int migrate(Database& db, std::span<const Migration> list);

// The default location of the results database, relative to the working directory.
inline constexpr std::string_view kDefaultDatabasePath = "results/tetragel.db";

// Opens (creating if needed) a results database and brings its schema up to date.
Database open_results_database(const std::filesystem::path& path,
                               const DatabaseOptions& options = {});

}  // namespace tetragel::store
