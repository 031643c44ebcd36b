#include "orchestrator/app/table.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "solver/json/canonical.h"

namespace tetragel::app {
namespace {

std::string shortest(double value) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return ec == std::errc() ? std::string(buffer, ptr) : std::to_string(value);
}

std::string text_of(const Cell& c, int decimals, bool for_table) {
  return std::visit(
      [&](const auto& v) -> std::string {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::monostate>) {
          return for_table ? "-" : "";
        } else if constexpr (std::is_same_v<T, bool>) {
          return v ? "true" : "false";
        } else if constexpr (std::is_same_v<T, std::int64_t>) {
          return std::to_string(v);
        } else if constexpr (std::is_same_v<T, double>) {
          if (!std::isfinite(v)) return for_table ? "-" : "";
          if (!for_table) return shortest(v);
          char buffer[64];
          std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
          return buffer;
        } else {
          return v;
        }
      },
      c);
}

std::string csv_quote(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char ch : text) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

nlohmann::json json_of(const Cell& c) {
  return std::visit(
      [](const auto& v) -> nlohmann::json {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::monostate>) {
          return nullptr;
        } else if constexpr (std::is_same_v<T, double>) {
          return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
        } else {
          return v;
        }
      },
      c);
}

}  // namespace

void print(std::ostream& out, const Table& table, Format format, const nlohmann::json& envelope) {
  const std::size_t n = table.columns.size();
  if (format == Format::kJson) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& row : table.rows) {
      nlohmann::json object = nlohmann::json::object();
      for (std::size_t c = 0; c < n && c < row.size(); ++c) {
        object[table.columns[c].name] = json_of(row[c]);
      }
      rows.push_back(std::move(object));
    }
    if (envelope.is_object()) {
      nlohmann::json document = envelope;
      document["rows"] = std::move(rows);
      out << document.dump(2) << '\n';
    } else {
      out << rows.dump(2) << '\n';
    }
    return;
  }
  if (format == Format::kCsv) {
    for (std::size_t c = 0; c < n; ++c) out << (c ? "," : "") << csv_quote(table.columns[c].name);
    out << '\n';
    for (const auto& row : table.rows) {
      for (std::size_t c = 0; c < n; ++c) {
        out << (c ? "," : "") << csv_quote(c < row.size() ? text_of(row[c], 0, false) : "");
      }
      out << '\n';
    }
    return;
  }
  std::vector<std::vector<std::string>> cells;
  std::vector<std::size_t> width(n);
  for (std::size_t c = 0; c < n; ++c) width[c] = table.columns[c].name.size();
  for (const auto& row : table.rows) {
    auto& texts = cells.emplace_back();
    for (std::size_t c = 0; c < n; ++c) {
      texts.push_back(c < row.size() ? text_of(row[c], table.columns[c].decimals, true) : "-");
      width[c] = std::max(width[c], texts.back().size());
    }
  }
  const auto line = [&](const std::vector<std::string>& texts) {
    for (std::size_t c = 0; c < n; ++c) {
      const std::string& t = texts[c];
      if (c) out << "  ";
      // Numbers right-aligned, the first (label) column left-aligned.
      if (c == 0) {
        out << t << std::string(width[c] - t.size(), ' ');
      } else {
        out << std::string(width[c] - t.size(), ' ') << t;
      }
    }
    out << '\n';
  };
  std::vector<std::string> header;
  for (const auto& column : table.columns) header.push_back(column.name);
  line(header);
  for (const auto& texts : cells) line(texts);
}

std::string rates_words(const std::vector<double>& rates) {
  std::string out;
  for (std::size_t i = 0; i < rates.size(); ++i) {
    if (i > 0) out += i + 1 == rates.size() ? " and " : ", ";
    out += json::canonical_dump(nlohmann::json(rates[i]));
  }
  return out;
}

}  // namespace tetragel::app
