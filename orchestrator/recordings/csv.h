#pragma once
// The CSV side of the recording format: one file per test with a time, a displacement and a
// force column. Texture-analyser exports differ in column names, units, delimiter and preamble,
// so the dialect is configurable (in the manifest's "csv" block); the defaults read files that
// tetragel synth writes and the common "Time (s), Distance (mm), Force (N)" exports.
//
// Column recognition: a header cell is "name", "name (unit)" or "name [unit]". Without
// configured names, time is "time"/"t", displacement is "displacement"/"distance"/"position"/
// "travel"/"height", force is "force"/"load" (case-insensitive). A unit hint that is not a unit
// of that quantity, or that contradicts the unit the manifest declares, is an error; known
// units are converted to s, mm and N.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/recording.h"

namespace tetragel::recordings {

enum class Quantity { kTime, kDisplacement, kForce };

std::string_view to_string(Quantity quantity);

// The factor that converts a value in `unit` to the base unit of `quantity` (s, mm, N), or
// nullopt when `unit` is not a unit of that quantity. Accepts s/sec/ms; mm/um/µm/m; N/mN/kN,
// g and kg (texture analysers report gram-force; 1 g = 9.80665 mN).
std::optional<double> unit_factor(Quantity quantity, std::string_view unit);

struct CsvDialect {
  char delimiter = ',';
  char decimal_separator = '.';
  // 1-based line of the header; unset: the first line that is neither blank nor a '#' comment.
  std::optional<int> header_line;
  // 1-based line holding the units below the header (some exports put them there).
  std::optional<int> units_line;
  // Header names to look for instead of the recognised defaults (matched case-insensitively
  // against the whole cell or its name without the unit).
  std::optional<std::string> time_column;
  std::optional<std::string> displacement_column;
  std::optional<std::string> force_column;
  // Declared units; a header hint must agree. Unset: the hint decides, base unit without hint.
  std::optional<std::string> time_unit;
  std::optional<std::string> displacement_unit;
  std::optional<std::string> force_unit;
};

struct CsvColumnInfo {
  std::string header;  // the cell as written
  int column = 0;      // 1-based
  std::string unit;    // the unit used for conversion
  double factor = 1.0;
};

struct CsvResult {
  Samples samples;  // converted to s, mm, N; complete only when issues is empty
  std::vector<Issue> issues;
  CsvColumnInfo time, displacement, force;
};

// Parses a whole recording. `file` names the source in issues. Problems reported (each with
// line and column): missing columns, unknown or contradicting unit hints, rows with too few
// fields, non-numeric values, NaN or infinite values, time not strictly increasing, fewer than
// `min_samples` rows. At most `max_issues` issues are listed, then a count of the rest.
CsvResult parse_recording_csv(std::string_view text, const std::string& file,
                              const CsvDialect& dialect = {}, std::size_t min_samples = 10,
                              std::size_t max_issues = 20);

// A two-column curve (compression in mm, force in N), e.g. a force-compression truth for
// tetragel synth. Compression must increase strictly; the same problems as above are reported.
struct CurveResult {
  std::vector<double> compression_mm;
  std::vector<double> force_n;
  std::vector<Issue> issues;
};
CurveResult parse_curve_csv(std::string_view text, const std::string& file,
                            std::size_t max_issues = 20);

// Writes samples in the import format: "time (s),displacement (mm),force (N)" and one row per
// sample, printed with `decimals` digits after the point for each column (time, displacement,
// force) — the synthetic sets use 3/3/3, the instrument's 1 ms, 1 um and 1 mN.
// `comments` become "# " lines before the header (the reader skips them).
std::string write_recording_csv(const Samples& samples, int time_decimals = 4,
                                int displacement_decimals = 4, int force_decimals = 4,
                                const std::vector<std::string>& comments = {});

}  // namespace tetragel::recordings
