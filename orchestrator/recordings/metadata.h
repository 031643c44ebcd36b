#pragma once
// The JSON side of the recording format: a manifest (manifest.json, one per folder, listing
// every CSV) or a sidecar (NAME.json beside NAME.csv). Both are checked against
// schemas/recording-manifest.schema.json before anything is converted; problems come back as
// Issues with file, line and column.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/recordings/csv.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/recording.h"
#include "solver/json/parse.h"

namespace tetragel::recordings {

inline constexpr std::string_view kManifestFileName = "manifest.json";
inline constexpr std::string_view kManifestFormat = "tetragel-recordings";
inline constexpr std::string_view kSidecarFormat = "tetragel-recording";
inline constexpr int kFormatVersion = 1;

// One recording's metadata as resolved from a manifest entry (defaults applied) or a sidecar.
struct ResolvedMetadata {
  std::string file;  // the CSV, relative to the folder
  RecordingMetadata metadata;
  CsvDialect dialect;
  nlohmann::json json;  // the resolved object, stored with the recording
};

struct ParsedMetadata {
  bool synthetic = false;
  std::optional<std::string> description;
  std::vector<ResolvedMetadata> recordings;
};

// Validates a manifest document and resolves its entries. Issues are appended; the result is
// meaningful only for the entries that raised none (recordings holds only those).
ParsedMetadata parse_manifest(const json::Document& document, std::vector<Issue>& issues);

// Validates a sidecar for `csv_file`; nullopt (with issues appended) when it is invalid.
std::optional<ResolvedMetadata> parse_sidecar(const json::Document& document,
                                              const std::string& csv_file,
                                              std::vector<Issue>& issues, bool& synthetic);

// Conversions between JSON that passed the schema and the typed structs; the inverse
// functions write what the schema accepts (tetragel synth uses them for its manifests).
RecordingMetadata metadata_from_json(const nlohmann::json& resolved);
CsvDialect dialect_from_json(const nlohmann::json& csv);
nlohmann::json to_json(const RecordingMetadata& metadata);
nlohmann::json to_json(const Protocol& protocol);

// Checks any JSON value against the recording schema (the whole document: manifest or
// sidecar). Exposed for the fuzz targets and for tools that write manifests.
std::vector<Issue> validate_recording_json(const json::Document& document);

}  // namespace tetragel::recordings
