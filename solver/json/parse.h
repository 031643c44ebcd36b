#pragma once
// Reading JSON input files so that every error names the file, line and column. Besides
// nlohmann::json's syntax check this rejects duplicate object keys (nlohmann would silently keep
// one of them, and a campaign whose "seeds" is given twice is a mistake, not a choice) and
// records where each value starts, so that schema errors found later can point at a line.
#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace tetragel::json {

// 1-based line and column; columns count Unicode code points, as editors do.
struct TextPosition {
  std::size_t line = 1;
  std::size_t column = 1;
};

// Where each value of a parsed text starts, keyed by JSON pointer ("" is the root).
class SourceMap {
 public:
  void add(std::string pointer, TextPosition position);
  // The position of `pointer`, or of its nearest ancestor that exists in the text (a missing
  // required property is reported at the object that lacks it). Empty only for an empty map.
  std::optional<TextPosition> locate(const std::string& pointer) const;

 private:
  std::map<std::string, TextPosition> positions_;
};

struct Document {
  std::string source;  // the file path, or a name for text that did not come from a file
  nlohmann::json value;
  SourceMap positions;
};

// Parses `text`; errors are std::runtime_error "source:line:column: message".
Document parse_document(std::string_view text, const std::string& source);
// Reads and parses a file; errors are std::runtime_error "path:line:column: message" (or
// "path: cannot open ..." when the file cannot be read).
Document load_document(const std::string& path);
nlohmann::json parse_file(const std::string& path);

// A JSON pointer reference token for `key` ("~" -> "~0", "/" -> "~1").
std::string escape_pointer_token(std::string_view key);

}  // namespace tetragel::json
