#pragma once
// Recording sets in the results database (tables of migration 1, see docs/database.md).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/recordings/recording.h"
#include "orchestrator/store/database.h"

namespace tetragel::recordings {

struct StoredSet {
  std::int64_t id = 0;
  std::string name;
  bool synthetic = false;
  std::optional<std::string> description;
  std::string source_dir;
  std::string imported_at;  // ISO 8601, UTC
  std::string tetragel_version;
  int recordings = 0;
  std::vector<double> rates_mm_s;  // distinct, ascending
};

// Stores a validated set in one transaction and returns its id. A set of the same name is an
// InvalidInput error unless `replace`, which deletes the old set (and its recordings) first.
std::int64_t save_recording_set(store::Database& db, const RecordingSet& set, bool replace);

// Throws InvalidInput naming the known sets when `name` is not stored.
RecordingSet load_recording_set(store::Database& db, const std::string& name);

std::vector<StoredSet> list_recording_sets(store::Database& db);

// True when a set was deleted.
bool delete_recording_set(store::Database& db, const std::string& name);

}  // namespace tetragel::recordings
