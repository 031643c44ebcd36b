#include "orchestrator/recordings/metadata.h"

#include <set>
#include <stdexcept>

#include "solver/json/schema.h"

namespace tetragel::recordings {
namespace {

using nlohmann::json;

const std::string& schema_path() {
  static const std::string path =
      std::string(TETRAGEL_SCHEMA_DIR) + "/recording-manifest.schema.json";
  return path;
}

const tetragel::json::Schema& document_schema() {
  static const tetragel::json::Schema schema = tetragel::json::Schema::from_file(schema_path());
  return schema;
}

// The same file's "resolved" definition as a schema of its own: a manifest entry is checked
// again after the defaults are merged into it, since "required" can only be decided then.
const tetragel::json::Schema& resolved_schema() {
  static const tetragel::json::Schema schema = [] {
    const json& full = document_schema().json();
    return tetragel::json::Schema(
        json{{"$schema", full.at("$schema")},
             {"definitions", full.at("definitions")},
             {"allOf", json::array({{{"$ref", "#/definitions/resolved"}}})}});
  }();
  return schema;
}

void append_schema_errors(const tetragel::json::Document& document, const std::string& prefix,
                          const std::vector<tetragel::json::SchemaError>& errors,
                          std::vector<Issue>& issues) {
  for (const auto& error : errors) {
    const std::string pointer = prefix + error.pointer;
    Issue issue{document.source, std::nullopt, std::nullopt,
                (pointer.empty() ? std::string("(root)") : pointer) + ": " + error.message + " [" +
                    error.rule + "]"};
    if (const auto position = document.positions.locate(pointer)) {
      issue.line = static_cast<int>(position->line);
      issue.column = static_cast<int>(position->column);
    }
    issues.push_back(std::move(issue));
  }
}

template <typename T>
std::optional<T> optional_field(const json& object, const char* key) {
  if (const auto it = object.find(key); it != object.end()) return it->get<T>();
  return std::nullopt;
}

// Checks that need more than one field, so the schema cannot express them.
void check_resolved(const tetragel::json::Document& document, const std::string& pointer,
                    const RecordingMetadata& metadata, std::vector<Issue>& issues) {
  if (metadata.displacement == DisplacementKind::kTravel && !metadata.start_height_mm &&
      !metadata.measured_diameter_mm) {
    Issue issue{document.source, std::nullopt, std::nullopt,
                (pointer.empty() ? std::string("(root)") : pointer) +
                    ": cannot determine the bead diameter: travel displacements need "
                    "start_height_mm (the probe's start height above the plate) or "
                    "measured_diameter_mm"};
    if (const auto position = document.positions.locate(pointer)) {
      issue.line = static_cast<int>(position->line);
      issue.column = static_cast<int>(position->column);
    }
    issues.push_back(std::move(issue));
  }
}

}  // namespace

RecordingMetadata metadata_from_json(const json& resolved) {
  RecordingMetadata m;
  m.replicate = resolved.at("replicate").get<std::string>();
  m.rate_mm_s = resolved.at("rate_mm_s").get<double>();
  const json& protocol = resolved.at("protocol");
  m.protocol.kind = protocol_kind_from_string(protocol.at("kind").get<std::string>());
  m.protocol.target_strain = optional_field<double>(protocol, "target_strain");
  m.protocol.hold_time_s = optional_field<double>(protocol, "hold_time_s");
  m.precompression_speed_mm_s = optional_field<double>(resolved, "precompression_speed_mm_s");
  m.batch = optional_field<std::string>(resolved, "batch");
  m.age_days = optional_field<double>(resolved, "age_days");
  m.measured_diameter_mm = optional_field<double>(resolved, "measured_diameter_mm");
  m.start_height_mm = optional_field<double>(resolved, "start_height_mm");
  if (const auto kind = optional_field<std::string>(resolved, "displacement")) {
    m.displacement = displacement_kind_from_string(*kind);
  }
  m.apparent_poisson_ratio = optional_field<double>(resolved, "apparent_poisson_ratio");
  return m;
}

CsvDialect dialect_from_json(const json& csv) {
  CsvDialect d;
  if (!csv.is_object()) return d;
  if (const auto v = optional_field<std::string>(csv, "delimiter")) d.delimiter = v->at(0);
  if (const auto v = optional_field<std::string>(csv, "decimal_separator"))
    d.decimal_separator = v->at(0);
  d.header_line = optional_field<int>(csv, "header_line");
  d.units_line = optional_field<int>(csv, "units_line");
  if (const auto it = csv.find("columns"); it != csv.end()) {
    d.time_column = optional_field<std::string>(*it, "time");
    d.displacement_column = optional_field<std::string>(*it, "displacement");
    d.force_column = optional_field<std::string>(*it, "force");
  }
  if (const auto it = csv.find("units"); it != csv.end()) {
    d.time_unit = optional_field<std::string>(*it, "time");
    d.displacement_unit = optional_field<std::string>(*it, "displacement");
    d.force_unit = optional_field<std::string>(*it, "force");
  }
  return d;
}

json to_json(const Protocol& protocol) {
  json out{{"kind", std::string(to_string(protocol.kind))}};
  if (protocol.target_strain) out["target_strain"] = *protocol.target_strain;
  if (protocol.hold_time_s) out["hold_time_s"] = *protocol.hold_time_s;
  return out;
}

json to_json(const RecordingMetadata& m) {
  json out{{"replicate", m.replicate},
           {"rate_mm_s", m.rate_mm_s},
           {"protocol", to_json(m.protocol)},
           {"displacement", std::string(to_string(m.displacement))}};
  if (m.precompression_speed_mm_s) out["precompression_speed_mm_s"] = *m.precompression_speed_mm_s;
  if (m.batch) out["batch"] = *m.batch;
  if (m.age_days) out["age_days"] = *m.age_days;
  if (m.measured_diameter_mm) out["measured_diameter_mm"] = *m.measured_diameter_mm;
  if (m.start_height_mm) out["start_height_mm"] = *m.start_height_mm;
  if (m.apparent_poisson_ratio) out["apparent_poisson_ratio"] = *m.apparent_poisson_ratio;
  return out;
}

std::vector<Issue> validate_recording_json(const tetragel::json::Document& document) {
  std::vector<Issue> issues;
  append_schema_errors(document, "", document_schema().validate(document.value), issues);
  return issues;
}

ParsedMetadata parse_manifest(const tetragel::json::Document& document,
                              std::vector<Issue>& issues) {
  ParsedMetadata parsed;
  const std::size_t before = issues.size();
  append_schema_errors(document, "", document_schema().validate(document.value), issues);
  if (issues.size() != before) return parsed;
  const json& root = document.value;
  if (!root.contains("recordings")) {
    issues.push_back({document.source, 1, 1,
                      "a manifest needs \"format\": \"tetragel-recordings\" and a "
                      "\"recordings\" list (this looks like a sidecar)"});
    return parsed;
  }
  parsed.synthetic = root.value("synthetic", false);
  parsed.description = optional_field<std::string>(root, "description");
  const json defaults = root.value("defaults", json::object());
  json set_csv = root.value("csv", json::object());
  if (defaults.contains("csv")) set_csv.merge_patch(defaults.at("csv"));

  std::set<std::string> files;
  const json& entries = root.at("recordings");
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const json& entry = entries[i];
    const std::string pointer = "/recordings/" + std::to_string(i);
    json resolved = defaults;
    for (const auto& [key, value] : entry.items()) resolved[key] = value;
    json csv = set_csv;
    if (entry.contains("csv")) csv.merge_patch(entry.at("csv"));
    if (!csv.empty()) resolved["csv"] = csv;

    const std::size_t entry_before = issues.size();
    append_schema_errors(document, pointer, resolved_schema().validate(resolved), issues);
    const std::string file = entry.at("file").get<std::string>();
    if (!files.insert(file).second) {
      issues.push_back({document.source, std::nullopt, std::nullopt,
                        pointer + "/file: '" + file + "' is listed twice"});
      if (const auto position = document.positions.locate(pointer + "/file")) {
        issues.back().line = static_cast<int>(position->line);
        issues.back().column = static_cast<int>(position->column);
      }
    }
    if (issues.size() != entry_before) continue;
    ResolvedMetadata r{file, metadata_from_json(resolved), dialect_from_json(csv), resolved};
    check_resolved(document, pointer, r.metadata, issues);
    if (issues.size() != entry_before) continue;
    parsed.recordings.push_back(std::move(r));
  }
  return parsed;
}

std::optional<ResolvedMetadata> parse_sidecar(const tetragel::json::Document& document,
                                              const std::string& csv_file,
                                              std::vector<Issue>& issues, bool& synthetic) {
  const std::size_t before = issues.size();
  append_schema_errors(document, "", document_schema().validate(document.value), issues);
  if (issues.size() != before) return std::nullopt;
  const json& root = document.value;
  if (root.contains("recordings")) {
    issues.push_back({document.source, 1, 1,
                      "this is a manifest; name it manifest.json so that it covers the folder"});
    return std::nullopt;
  }
  synthetic = root.value("synthetic", false);
  json resolved = root;
  resolved.erase("format");
  resolved.erase("version");
  resolved["file"] = csv_file;
  ResolvedMetadata r{csv_file, metadata_from_json(resolved),
                     dialect_from_json(root.value("csv", json::object())), resolved};
  check_resolved(document, "", r.metadata, issues);
  if (issues.size() != before) return std::nullopt;
  return r;
}

}  // namespace tetragel::recordings
