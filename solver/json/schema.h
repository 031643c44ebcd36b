#pragma once
// A JSON Schema (draft-07) validator on nlohmann::json. Debian packages no C++ validator, and
// the input files of the solver and the orchestrator are all checked against schemas in
// schemas/, so the project carries this one.
//
// Supported: every draft-07 validation keyword (type, enum, const, the numeric, string, array
// and object keywords, dependencies, allOf/anyOf/oneOf/not, if/then/else), boolean schemas,
// definitions and $ref. Annotations are ignored: default, format, title, description,
// $comment, examples, readOnly, content*.
//
// Deliberate limits, each rejected with std::invalid_argument at construction rather than
// validated wrongly:
//   * $ref resolves only within the same document ("#", "#/json/pointer", percent-decoded) or
//     into the draft-07 meta-schema (http://json-schema.org/draft-07/schema#...), which is built
//     in. No remote or relative-file references.
//   * $id is honoured only at the root of a document (it is an annotation there); a nested $id
//     would change the base URI of the references below it, which is not implemented.
//   * pattern and patternProperties use std::regex (ECMAScript grammar) on UTF-8 bytes: patterns
//     with non-ASCII character classes or \p{...} are not supported.
// Numbers: 1.0 is an integer (draft-07 semantics); integers compare exactly, mixed
// integer/float comparisons go through double. multipleOf with a non-integer divisor accepts a
// quotient within a few ulps of an integer, since 0.0075 is meant to be a multiple of 0.0001
// although neither is exact in binary.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "solver/json/parse.h"

namespace tetragel::json {

struct SchemaError {
  std::string pointer;  // JSON pointer of the offending instance value, e.g. "/walls/1/normal"
  std::string rule;     // the keyword broken, e.g. "minimum", "required", "type"
  std::string message;  // a sentence with the offending value, e.g. "-3 is less than the minimum 0"
};

class Schema {
 public:
  // Checks `schema` against the draft-07 meta-schema, compiles its patterns and resolves its
  // references; throws std::invalid_argument naming the schema location of the first problem.
  explicit Schema(nlohmann::json schema);
  // Reads a schema file; parse errors are std::runtime_error "path:line:column: message", an
  // invalid schema std::invalid_argument "path: ...".
  static Schema from_file(const std::string& path);

  // All violations of the schema by `instance`; empty means valid. Errors inside anyOf/oneOf
  // alternatives are summarised in the anyOf/oneOf error rather than listed separately.
  std::vector<SchemaError> validate(const nlohmann::json& instance) const;

  // `instance` with the "default" of every absent property filled in, so that a value left out
  // and the same value written out resolve identically. Walks "properties" (recursing into
  // present and newly defaulted members), "items", "allOf", "$ref" and "if"/"then"/"else" (the
  // branch chosen by the instance as filled so far); anyOf/oneOf/not are not walked, since which
  // alternative's defaults apply would be ambiguous. A default is taken from the property's
  // schema as written, or from its $ref target. Validate before and after: defaults are not
  // checked here.
  nlohmann::json apply_defaults(nlohmann::json instance) const;

  const nlohmann::json& json() const;

  struct Impl;

 private:
  explicit Schema(std::shared_ptr<const Impl> impl);
  // Shared and immutable: compiled state points into the owned JSON, and copies stay cheap.
  std::shared_ptr<const Impl> impl_;
};

// One line per error: "source: /pointer: message [rule]" ("(root)" for the empty pointer).
std::string format_errors(const std::string& source, const std::vector<SchemaError>& errors);
// As above with the line and column of each offending value: "path:line:col: /pointer: ...".
std::string format_errors(const Document& document, const std::vector<SchemaError>& errors);

// A short rendering of a value for messages (compact JSON, cut after `max_chars`).
std::string describe_value(const nlohmann::json& value, std::size_t max_chars = 60);

}  // namespace tetragel::json
