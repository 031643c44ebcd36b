#pragma once
// Reading a folder of recordings into memory, validating everything before anything is stored:
// `tetragel recordings import DIR --name SET` calls read_recording_set and, only when it
// returns, save_recording_set (repository.h) in one transaction.
#include <filesystem>
#include <string>

#include "orchestrator/recordings/recording.h"

namespace tetragel::recordings {

struct ImportOptions {
  // A recording needs a pre-contact baseline and a loading curve; fewer rows is a truncated
  // export rather than a test.
  std::size_t min_samples = 50;
};

// Reads DIR: manifest.json with the CSVs it lists, or else every *.csv with its NAME.json
// sidecar. Throws InvalidInput listing every problem of every file (nothing half-read is
// returned). `name` is the set's name in the database ([A-Za-z0-9_.-], 1-64 characters).
RecordingSet read_recording_set(const std::filesystem::path& dir, const std::string& name,
                                const ImportOptions& options = {});

// Throws InvalidInput unless `name` is a valid set name.
void check_set_name(const std::string& name);

}  // namespace tetragel::recordings
