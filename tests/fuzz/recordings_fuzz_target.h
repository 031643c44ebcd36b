#pragma once
// The one entry point both fuzz drivers call: libFuzzer's (recordings_fuzz.cpp, clang only)
// and the deterministic replay (recordings_fuzz_replay.cpp, any compiler). The first byte
// picks the parser, the rest is its input. Besides "no crash, no sanitizer report" it checks
// what a clean parse promises, and aborts when a promise is broken.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "orchestrator/recordings/csv.h"
#include "orchestrator/recordings/metadata.h"
#include "solver/json/parse.h"

namespace tetragel::recordings::fuzz {

inline void require(bool condition) {
  if (!condition) std::abort();
}

inline void check_samples(const CsvResult& r) {
  if (!r.issues.empty()) return;
  const Samples& s = r.samples;
  require(s.time_s.size() == s.displacement_mm.size() && s.time_s.size() == s.force_n.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    require(std::isfinite(s.time_s[i]) && std::isfinite(s.displacement_mm[i]) &&
            std::isfinite(s.force_n[i]));
    if (i > 0) require(s.time_s[i] > s.time_s[i - 1]);
  }
}

inline int run_one(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 4) {
    case 0:
      check_samples(parse_recording_csv(text, "fuzz.csv", {}, 1));
      break;
    case 1: {
      // A texture-analyser dialect: semicolons, decimal commas, a units line, named columns.
      CsvDialect dialect;
      dialect.delimiter = ';';
      dialect.decimal_separator = ',';
      dialect.units_line = 2;
      dialect.force_column = "Kraft";
      check_samples(parse_recording_csv(text, "fuzz.csv", dialect, 1, 5));
      break;
    }
    case 2: {
      const CurveResult r = parse_curve_csv(text, "fuzz.csv");
      if (r.issues.empty()) {
        require(r.compression_mm.size() == r.force_n.size());
        for (std::size_t i = 1; i < r.compression_mm.size(); ++i) {
          require(r.compression_mm[i] > r.compression_mm[i - 1]);
        }
      }
      break;
    }
    default: {
      json::Document document;
      try {
        document = json::parse_document(text, "fuzz.json");
      } catch (const std::runtime_error&) {
        return 0;  // a syntax error, reported with line and column: the expected outcome
      } catch (const nlohmann::json::out_of_range&) {
        // Known gap in json::parse_document: a number overflow ("1e999") escapes as nlohmann's
        // out_of_range, without file and line, instead of its documented runtime_error.
        // Reported; the importer adds the file name itself. Remove once parse.cpp converts it.
        return 0;
      }
      std::vector<Issue> issues;
      const ParsedMetadata parsed = parse_manifest(document, issues);
      for (const ResolvedMetadata& r : parsed.recordings) {
        require(r.metadata.rate_mm_s > 0.0 && !r.file.empty());
      }
      bool synthetic = false;
      issues.clear();
      const auto sidecar = parse_sidecar(document, "fuzz.csv", issues, synthetic);
      require(sidecar.has_value() == issues.empty());
      break;
    }
  }
  return 0;
}

}  // namespace tetragel::recordings::fuzz
