#pragma once
// Printing results as an aligned table (for people), CSV or JSON (for scripts).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <variant>
#include <vector>

#include "orchestrator/app/cli.h"

namespace tetragel::app {

// An empty cell (std::monostate) prints as "-" in tables, nothing in CSV and null in JSON.
using Cell = std::variant<std::monostate, bool, std::int64_t, double, std::string>;

struct Column {
  std::string name;
  int decimals = 4;  // digits after the point in tables; CSV and JSON keep full precision
};

struct Table {
  std::vector<Column> columns;
  std::vector<std::vector<Cell>> rows;
};

// JSON prints {"rows": [{column: value, ...}, ...]} merged into `envelope` (an object giving
// context such as the set name), or a bare array when `envelope` is null.
void print(std::ostream& out, const Table& table, Format format,
           const nlohmann::json& envelope = nullptr);

// A row from values of any cell type. (Braced lists of Cells trip GCC 12's
// -Wmaybe-uninitialized on std::variant<std::string>; building the vector element by element
// does not.)
template <typename... T>
std::vector<Cell> row_of(T&&... values) {
  std::vector<Cell> row;
  row.reserve(sizeof...(values));
  (row.emplace_back(std::forward<T>(values)), ...);
  return row;
}

// An id (job, parameter set) as tables show it: its first 12 characters.
inline std::string short_id(const std::string& id) { return id.substr(0, 12); }

// Rates for a sentence, as the JSON writes them: "0.3", "0.1 and 0.3", "0.1, 0.3 and 1".
std::string rates_words(const std::vector<double>& rates);

// An optional value as a cell.
template <typename T>
Cell cell(const std::optional<T>& value) {
  if (!value) return std::monostate{};
  return Cell(*value);
}

}  // namespace tetragel::app
