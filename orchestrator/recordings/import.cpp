#include "orchestrator/recordings/import.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <tuple>

#include "orchestrator/recordings/csv.h"
#include "orchestrator/recordings/metadata.h"
#include "solver/json/parse.h"
#include "solver/json/sha256.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;

std::optional<std::string> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

bool has_extension(const fs::path& path, std::string_view ext) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ext;
}

struct CsvFile {
  std::string display;
  std::string sha256;
  Samples samples;
};

std::optional<CsvFile> read_csv(const fs::path& dir, const std::string& file,
                                const CsvDialect& dialect, const ImportOptions& options,
                                std::vector<Issue>& issues) {
  const fs::path path = dir / file;
  const std::string display = path.string();
  if (!fs::is_regular_file(path)) {
    issues.push_back({display, std::nullopt, std::nullopt, "file does not exist"});
    return std::nullopt;
  }
  const auto bytes = read_bytes(path);
  if (!bytes) {
    issues.push_back({display, std::nullopt, std::nullopt, "cannot read the file"});
    return std::nullopt;
  }
  CsvResult parsed = parse_recording_csv(*bytes, display, dialect, options.min_samples);
  if (!parsed.issues.empty()) {
    issues.insert(issues.end(), parsed.issues.begin(), parsed.issues.end());
    return std::nullopt;
  }
  return CsvFile{display, json::sha256_hex(*bytes), std::move(parsed.samples)};
}

std::optional<json::Document> read_json(const fs::path& path, std::string& sha256,
                                        std::vector<Issue>& issues) {
  const auto bytes = read_bytes(path);
  if (!bytes) {
    issues.push_back({path.string(), std::nullopt, std::nullopt, "cannot read the file"});
    return std::nullopt;
  }
  sha256 = json::sha256_hex(*bytes);
  try {
    return json::parse_document(*bytes, path.string());
  } catch (const std::runtime_error& error) {
    // The parser's message already reads "path:line:column: ...".
    issues.push_back({"", std::nullopt, std::nullopt, error.what()});
    return std::nullopt;
  } catch (const std::exception& error) {
    // nlohmann's own exceptions (a number overflow such as 1e999) carry no file name.
    issues.push_back({path.string(), std::nullopt, std::nullopt, error.what()});
    return std::nullopt;
  }
}

Recording make_recording(ResolvedMetadata&& metadata, CsvFile&& csv,
                         std::optional<std::string> metadata_file,
                         std::optional<std::string> metadata_sha256) {
  Recording r;
  r.file_name = metadata.file;
  r.file_sha256 = std::move(csv.sha256);
  r.metadata_file = std::move(metadata_file);
  r.metadata_sha256 = std::move(metadata_sha256);
  r.metadata = std::move(metadata.metadata);
  r.metadata_json = std::move(metadata.json);
  r.samples = std::move(csv.samples);
  return r;
}

void check_duplicates(const fs::path& dir, const RecordingSet& set, std::vector<Issue>& issues) {
  std::map<std::tuple<ProtocolKind, double, std::string>, std::string> seen;
  for (const Recording& r : set.recordings) {
    const auto key =
        std::tuple{r.metadata.protocol.kind, r.metadata.rate_mm_s, r.metadata.replicate};
    const auto [it, inserted] = seen.emplace(key, r.file_name);
    if (!inserted) {
      issues.push_back({(dir / r.file_name).string(), std::nullopt, std::nullopt,
                        "replicate '" + r.metadata.replicate + "' at " +
                            std::to_string(r.metadata.rate_mm_s) + " mm/s (" +
                            std::string(to_string(r.metadata.protocol.kind)) +
                            ") is also the replicate of " + it->second});
    }
  }
}

}  // namespace

void check_set_name(const std::string& name) {
  static const std::regex pattern("^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$");
  if (!std::regex_match(name, pattern)) {
    throw InvalidInput("invalid set name '" + name +
                       "': use 1-64 letters, digits, '_', '.' or '-', starting with a letter or "
                       "digit");
  }
}

RecordingSet read_recording_set(const fs::path& dir, const std::string& name,
                                const ImportOptions& options) {
  check_set_name(name);
  if (!fs::is_directory(dir)) {
    throw InvalidInput({{dir.string(), std::nullopt, std::nullopt, "not a folder"}});
  }
  RecordingSet set;
  set.name = name;
  set.source_dir = fs::absolute(dir).lexically_normal();
  std::vector<Issue> issues;

  std::vector<std::string> csv_files;
  for (const auto& item : fs::directory_iterator(dir)) {
    if (item.is_regular_file() && has_extension(item.path(), ".csv")) {
      csv_files.push_back(item.path().filename().string());
    }
  }
  std::sort(csv_files.begin(), csv_files.end());

  const fs::path manifest_path = dir / kManifestFileName;
  if (fs::exists(manifest_path)) {
    std::string sha;
    const auto document = read_json(manifest_path, sha, issues);
    if (document) {
      ParsedMetadata parsed = parse_manifest(*document, issues);
      set.synthetic = parsed.synthetic;
      set.description = parsed.description;
      set.manifest_file = std::string(kManifestFileName);
      set.manifest_sha256 = sha;
      set.manifest = document->value;
      std::vector<std::string> listed;
      for (ResolvedMetadata& entry : parsed.recordings) {
        listed.push_back(entry.file);
        auto csv = read_csv(dir, entry.file, entry.dialect, options, issues);
        if (csv) {
          set.recordings.push_back(
              make_recording(std::move(entry), std::move(*csv), std::nullopt, std::nullopt));
        }
      }
      if (parsed.recordings.size() == document->value.at("recordings").size()) {
        for (const auto& file : csv_files) {
          if (std::find(listed.begin(), listed.end(), file) == listed.end()) {
            issues.push_back({(dir / file).string(), std::nullopt, std::nullopt,
                              "not listed in " + manifest_path.string() +
                                  " (list it or move it out of the folder)"});
          }
        }
      }
    }
  } else {
    if (csv_files.empty()) {
      issues.push_back({dir.string(), std::nullopt, std::nullopt,
                        "no CSV files and no manifest.json in this folder"});
    }
    std::optional<bool> set_synthetic;
    for (const auto& file : csv_files) {
      const fs::path sidecar = (dir / file).replace_extension(".json");
      if (!fs::exists(sidecar)) {
        issues.push_back({(dir / file).string(), std::nullopt, std::nullopt,
                          "no metadata: expected " + sidecar.string() + " or a " +
                              std::string(kManifestFileName) + " in the folder"});
        continue;
      }
      std::string sha;
      const auto document = read_json(sidecar, sha, issues);
      if (!document) continue;
      bool synthetic = false;
      auto metadata = parse_sidecar(*document, file, issues, synthetic);
      if (!metadata) continue;
      if (set_synthetic && *set_synthetic != synthetic) {
        issues.push_back({sidecar.string(), std::nullopt, std::nullopt,
                          "mixes synthetic and laboratory recordings in one set"});
      }
      set_synthetic = synthetic;
      auto csv = read_csv(dir, file, metadata->dialect, options, issues);
      if (csv) {
        set.recordings.push_back(make_recording(std::move(*metadata), std::move(*csv),
                                                sidecar.filename().string(), sha));
      }
    }
    set.synthetic = set_synthetic.value_or(false);
  }
  check_duplicates(dir, set, issues);
  if (!issues.empty()) throw InvalidInput(std::move(issues));
  return set;
}

}  // namespace tetragel::recordings
