#include "orchestrator/recordings/csv.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <system_error>

namespace tetragel::recordings {
namespace {

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(c < 0x80 ? std::tolower(c) : c); });
  return out;
}

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

// Splits one CSV line; double-quoted fields may contain the delimiter and "" for a quote.
std::vector<std::string> split_fields(std::string_view line, char delimiter) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"' && trim(field).empty()) {
      field.clear();
      quoted = true;
    } else if (c == delimiter) {
      fields.emplace_back(trim(field));
      field.clear();
    } else {
      field += c;
    }
  }
  fields.emplace_back(trim(field));
  return fields;
}

struct HeaderCell {
  std::string name;  // lower case, without the unit
  std::optional<std::string> unit;
};

HeaderCell parse_header_cell(std::string_view cell) {
  cell = trim(cell);
  for (const auto& [open, close] : {std::pair{'(', ')'}, std::pair{'[', ']'}}) {
    if (!cell.empty() && cell.back() == close) {
      const auto at = cell.rfind(open);
      if (at != std::string_view::npos) {
        return {lower(trim(cell.substr(0, at))),
                std::string(trim(cell.substr(at + 1, cell.size() - at - 2)))};
      }
    }
  }
  return {lower(cell), std::nullopt};
}

struct ColumnSpec {
  Quantity quantity;
  std::vector<std::string> names;  // lower case
  std::optional<std::string> declared_unit;
};

std::vector<std::string> default_names(Quantity quantity) {
  switch (quantity) {
    case Quantity::kTime:
      return {"time", "t"};
    case Quantity::kDisplacement:
      return {"displacement", "distance", "position", "travel", "height"};
    case Quantity::kForce:
      return {"force", "load"};
  }
  return {};
}

std::string base_unit(Quantity quantity) {
  switch (quantity) {
    case Quantity::kTime:
      return "s";
    case Quantity::kDisplacement:
      return "mm";
    case Quantity::kForce:
      return "N";
  }
  return "";
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) {
    if (!out.empty()) out += ", ";
    out += "'" + item + "'";
  }
  return out;
}

class IssueList {
 public:
  IssueList(std::string file, std::size_t max) : file_(std::move(file)), max_(max) {}
  void add(std::optional<int> line, std::optional<int> column, std::string message) {
    if (issues_.size() < max_) {
      issues_.push_back({file_, line, column, std::move(message)});
    } else {
      ++dropped_;
    }
  }
  std::vector<Issue> finish() {
    if (dropped_ > 0) {
      issues_.push_back({file_, std::nullopt, std::nullopt,
                         "... and " + std::to_string(dropped_) + " more problems in this file"});
    }
    return std::move(issues_);
  }
  bool empty() const { return issues_.empty(); }

 private:
  std::string file_;
  std::size_t max_;
  std::size_t dropped_ = 0;
  std::vector<Issue> issues_;
};

enum class NumberProblem { kNone, kNotNumeric, kNan, kInfinite, kEmpty };

NumberProblem parse_number(std::string_view text, char decimal_separator, double& value) {
  if (text.empty()) return NumberProblem::kEmpty;
  std::string buffer(text);
  if (decimal_separator != '.') {
    if (buffer.find('.') != std::string::npos) return NumberProblem::kNotNumeric;
    std::replace(buffer.begin(), buffer.end(), decimal_separator, '.');
  }
  // Spelled-out NaN and infinity are named as such, whatever from_chars makes of them.
  const std::size_t lead = buffer[0] == '+' || buffer[0] == '-' ? 1 : 0;
  if (lead < buffer.size() && std::isalpha(static_cast<unsigned char>(buffer[lead]))) {
    const std::string word = lower(std::string_view(buffer).substr(lead));
    if (word == "nan" || word.rfind("nan(", 0) == 0) return NumberProblem::kNan;
    if (word == "inf" || word == "infinity") return NumberProblem::kInfinite;
    return NumberProblem::kNotNumeric;
  }
  const char* begin = buffer.data();
  const char* end = buffer.data() + buffer.size();
  if (*begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc::result_out_of_range) return NumberProblem::kInfinite;
  if (ec != std::errc() || ptr != end) return NumberProblem::kNotNumeric;
  if (std::isnan(value)) return NumberProblem::kNan;
  if (std::isinf(value)) return NumberProblem::kInfinite;
  return NumberProblem::kNone;
}

std::string format_fixed(double value, int decimals) {
  std::array<char, 64> buffer{};
  // -0.000 would be a correct but confusing spelling of a quantised zero.
  if (std::abs(value) < 0.5 * std::pow(10.0, -decimals)) value = 0.0;
  const auto [ptr, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                                       std::chars_format::fixed, decimals);
  return ec == std::errc() ? std::string(buffer.data(), ptr) : std::to_string(value);
}

}  // namespace

std::string_view to_string(Quantity quantity) {
  switch (quantity) {
    case Quantity::kTime:
      return "time";
    case Quantity::kDisplacement:
      return "displacement";
    case Quantity::kForce:
      return "force";
  }
  return "";
}

std::optional<double> unit_factor(Quantity quantity, std::string_view unit) {
  const std::string u = lower(trim(unit));
  switch (quantity) {
    case Quantity::kTime:
      if (u == "s" || u == "sec" || u == "secs" || u == "second" || u == "seconds") return 1.0;
      if (u == "ms" || u == "msec") return 1e-3;
      return std::nullopt;
    case Quantity::kDisplacement:
      if (u == "mm") return 1.0;
      if (u == "um" || u == "\xc2\xb5m" || u == "\xce\xbcm" || u == "micron") return 1e-3;
      if (u == "m") return 1e3;
      return std::nullopt;
    case Quantity::kForce:
      if (u == "n") return 1.0;
      if (u == "mn") return 1e-3;
      if (u == "kn") return 1e3;
      if (u == "g" || u == "gf") return 9.80665e-3;
      if (u == "kg" || u == "kgf") return 9.80665;
      return std::nullopt;
  }
  return std::nullopt;
}

namespace {

struct TableSpec {
  ColumnSpec column;
  std::string label;  // for messages: "time", "compression", ...
};

struct Table {
  std::vector<std::vector<double>> columns;  // converted to base units
  std::vector<CsvColumnInfo> infos;
};

// Reads the columns of `specs` from a CSV text; the column `increasing` (an index into specs)
// must grow strictly from row to row.
Table parse_table(std::string_view text, const CsvDialect& dialect,
                  const std::vector<TableSpec>& specs, std::size_t increasing, IssueList& issues) {
  Table table;
  table.columns.resize(specs.size());
  table.infos.resize(specs.size());

  // Lines with their 1-based numbers; a UTF-8 byte-order mark is not part of the header.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start <= text.size();) {
    auto end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  const auto is_blank_or_comment = [](std::string_view line) {
    const auto t = trim(line);
    return t.empty() || t.front() == '#';
  };

  std::size_t header_index = lines.size();
  if (dialect.header_line) {
    if (*dialect.header_line >= 1 && static_cast<std::size_t>(*dialect.header_line) <= lines.size())
      header_index = static_cast<std::size_t>(*dialect.header_line - 1);
  } else {
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (!is_blank_or_comment(lines[i])) {
        header_index = i;
        break;
      }
    }
  }
  if (header_index >= lines.size()) {
    issues.add(dialect.header_line, std::nullopt,
               dialect.header_line
                   ? "header line " + std::to_string(*dialect.header_line) +
                         " does not exist (the file has " + std::to_string(lines.size()) + " lines)"
                   : "no header line (the file is empty)");
    return table;
  }
  const int header_line = static_cast<int>(header_index) + 1;
  const auto header = split_fields(lines[header_index], dialect.delimiter);
  std::vector<HeaderCell> cells;
  for (const auto& cell : header) cells.push_back(parse_header_cell(cell));

  std::vector<std::string> units_cells;
  if (dialect.units_line) {
    const auto at = static_cast<std::size_t>(*dialect.units_line - 1);
    if (*dialect.units_line <= header_line || at >= lines.size()) {
      issues.add(dialect.units_line, std::nullopt,
                 "units line " + std::to_string(*dialect.units_line) +
                     " must exist and come after the header (line " + std::to_string(header_line) +
                     ")");
      return table;
    }
    units_cells = split_fields(lines[at], dialect.delimiter);
  }

  bool columns_ok = true;
  for (std::size_t q = 0; q < specs.size(); ++q) {
    const ColumnSpec& spec = specs[q].column;
    const std::string& label = specs[q].label;
    std::optional<std::size_t> found;
    for (std::size_t c = 0; c < cells.size() && !found; ++c) {
      const std::string whole = lower(trim(header[c]));
      for (const auto& name : spec.names) {
        if (cells[c].name == name || whole == name) {
          found = c;
          break;
        }
      }
    }
    if (!found) {
      issues.add(header_line, std::nullopt,
                 "missing " + label + " column (looked for " + join(spec.names) +
                     "; the header has " + join(header) + ")");
      columns_ok = false;
      continue;
    }
    const int column = static_cast<int>(*found) + 1;
    std::optional<std::string> hint = cells[*found].unit;
    int hint_line = header_line;
    if (!hint && *found < units_cells.size() && !units_cells[*found].empty()) {
      hint = units_cells[*found];
      hint_line = *dialect.units_line;
    }
    const std::string unit = spec.declared_unit.value_or(hint.value_or(base_unit(spec.quantity)));
    if (hint && spec.declared_unit && lower(*hint) != lower(*spec.declared_unit)) {
      const auto hinted = unit_factor(spec.quantity, *hint);
      const auto declared = unit_factor(spec.quantity, *spec.declared_unit);
      if (!hinted || !declared || *hinted != *declared) {
        issues.add(hint_line, column,
                   "wrong unit hint '" + *hint + "' for the " + label + " column '" +
                       header[*found] + "': the manifest declares '" + *spec.declared_unit + "'");
        columns_ok = false;
        continue;
      }
    }
    const auto factor = unit_factor(spec.quantity, unit);
    if (!factor) {
      issues.add(hint ? hint_line : header_line, column,
                 "wrong unit hint '" + unit + "' for the " + label + " column '" + header[*found] +
                     "' (expected a " + std::string(to_string(spec.quantity)) + " unit such as '" +
                     base_unit(spec.quantity) + "')");
      columns_ok = false;
      continue;
    }
    table.infos[q] = CsvColumnInfo{header[*found], column, unit, *factor};
  }
  if (!columns_ok) return table;

  const std::size_t first_data =
      dialect.units_line ? static_cast<std::size_t>(*dialect.units_line) : header_index + 1;
  std::size_t needed = 0;
  for (const auto& info : table.infos)
    needed = std::max(needed, static_cast<std::size_t>(info.column));
  for (auto& column : table.columns)
    column.reserve(lines.size() - std::min(lines.size(), first_data));
  std::optional<double> previous;
  int previous_line = 0;
  std::vector<double> values(specs.size());
  for (std::size_t i = first_data; i < lines.size(); ++i) {
    if (is_blank_or_comment(lines[i])) continue;
    const int line = static_cast<int>(i) + 1;
    const auto fields = split_fields(lines[i], dialect.delimiter);
    if (fields.size() < needed) {
      issues.add(line, static_cast<int>(fields.size()) + 1,
                 "row has " + std::to_string(fields.size()) + " fields, the header has " +
                     std::to_string(header.size()) + " (missing value)");
      continue;
    }
    bool row_ok = true;
    for (std::size_t q = 0; q < specs.size(); ++q) {
      const CsvColumnInfo& info = table.infos[q];
      const std::string& field = fields[static_cast<std::size_t>(info.column - 1)];
      double value = 0.0;
      const NumberProblem problem = parse_number(field, dialect.decimal_separator, value);
      const std::string where = " in the " + specs[q].label + " column '" + info.header + "'";
      switch (problem) {
        case NumberProblem::kNone:
          break;
        case NumberProblem::kEmpty:
          issues.add(line, info.column, "empty value" + where);
          break;
        case NumberProblem::kNotNumeric:
          issues.add(line, info.column, "non-numeric value '" + field + "'" + where);
          break;
        case NumberProblem::kNan:
          issues.add(line, info.column, "NaN" + where);
          break;
        case NumberProblem::kInfinite:
          issues.add(line, info.column, "infinite value '" + field + "'" + where);
          break;
      }
      row_ok = row_ok && problem == NumberProblem::kNone;
      values[q] = value * info.factor;
    }
    if (!row_ok) continue;
    if (previous && !(values[increasing] > *previous)) {
      const CsvColumnInfo& info = table.infos[increasing];
      issues.add(line, info.column,
                 "non-monotonic " + specs[increasing].label + ": " +
                     fields[static_cast<std::size_t>(info.column - 1)] +
                     " is not larger than the value on line " + std::to_string(previous_line));
    }
    previous = values[increasing];
    previous_line = line;
    for (std::size_t q = 0; q < specs.size(); ++q) table.columns[q].push_back(values[q]);
  }
  return table;
}

std::vector<std::string> names_or(const std::optional<std::string>& configured, Quantity quantity) {
  return configured ? std::vector{lower(*configured)} : default_names(quantity);
}

}  // namespace

CsvResult parse_recording_csv(std::string_view text, const std::string& file,
                              const CsvDialect& dialect, std::size_t min_samples,
                              std::size_t max_issues) {
  CsvResult result;
  IssueList issues(file, max_issues);
  const std::vector<TableSpec> specs = {
      {{Quantity::kTime, names_or(dialect.time_column, Quantity::kTime), dialect.time_unit},
       "time"},
      {{Quantity::kDisplacement, names_or(dialect.displacement_column, Quantity::kDisplacement),
        dialect.displacement_unit},
       "displacement"},
      {{Quantity::kForce, names_or(dialect.force_column, Quantity::kForce), dialect.force_unit},
       "force"},
  };
  Table table = parse_table(text, dialect, specs, 0, issues);
  if (issues.empty()) {
    result.time = table.infos[0];
    result.displacement = table.infos[1];
    result.force = table.infos[2];
    result.samples.time_s = std::move(table.columns[0]);
    result.samples.displacement_mm = std::move(table.columns[1]);
    result.samples.force_n = std::move(table.columns[2]);
    if (result.samples.size() < min_samples) {
      issues.add(std::nullopt, std::nullopt,
                 "only " + std::to_string(result.samples.size()) + " data rows, at least " +
                     std::to_string(min_samples) + " needed");
    }
  }
  result.issues = issues.finish();
  return result;
}

CurveResult parse_curve_csv(std::string_view text, const std::string& file,
                            std::size_t max_issues) {
  CurveResult result;
  IssueList issues(file, max_issues);
  const std::vector<TableSpec> specs = {
      {{Quantity::kDisplacement, {"compression", "displacement", "travel"}, std::nullopt},
       "compression"},
      {{Quantity::kForce, default_names(Quantity::kForce), std::nullopt}, "force"},
  };
  Table table = parse_table(text, CsvDialect{}, specs, 0, issues);
  if (issues.empty()) {
    result.compression_mm = std::move(table.columns[0]);
    result.force_n = std::move(table.columns[1]);
    if (result.compression_mm.size() < 2) {
      issues.add(std::nullopt, std::nullopt, "a curve needs at least two rows");
    }
  }
  result.issues = issues.finish();
  return result;
}

std::string write_recording_csv(const Samples& samples, int time_decimals,
                                int displacement_decimals, int force_decimals,
                                const std::vector<std::string>& comments) {
  std::string out;
  for (const std::string& comment : comments) out += "# " + comment + "\n";
  out += "time (s),displacement (mm),force (N)\n";
  out.reserve(out.size() + samples.size() * 24);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    out += format_fixed(samples.time_s[i], time_decimals);
    out += ',';
    out += format_fixed(samples.displacement_mm[i], displacement_decimals);
    out += ',';
    out += format_fixed(samples.force_n[i], force_decimals);
    out += '\n';
  }
  return out;
}

}  // namespace tetragel::recordings
