// What a user sees when input is wrong: the JSON pointer of the offending value, the keyword
// broken, a sentence with the value; schemas that are themselves wrong; file positions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "solver/json/schema.h"

namespace tetragel::json {
namespace {

using nlohmann::json;

std::vector<SchemaError> errors_of(const char* schema, const char* instance) {
  return Schema(json::parse(schema)).validate(json::parse(instance));
}

TEST(SchemaErrors, NestedValueIsNamedByItsPointerRuleAndValue) {
  const auto errors = errors_of(
      R"({"properties": {"walls": {"type": "array",
                                   "items": {"properties": {"normal": {"minimum": 0}}}}}})",
      R"({"walls": [{"normal": 1}, {"normal": -3}]})");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].pointer, "/walls/1/normal");
  EXPECT_EQ(errors[0].rule, "minimum");
  EXPECT_EQ(errors[0].message, "-3 is less than the minimum 0");
}

TEST(SchemaErrors, AllViolationsAreCollected) {
  const auto errors = errors_of(
      R"({"type": "object", "required": ["kind", "seeds"],
          "properties": {"rate": {"type": "number", "exclusiveMinimum": 0},
                         "name": {"type": "string", "minLength": 2}},
          "additionalProperties": false})",
      R"({"rate": 0, "name": "x", "rtae": 3})");
  ASSERT_EQ(errors.size(), 5u) << format_errors("input", errors);
  // Object members are visited in key order, then the object's own keywords.
  EXPECT_EQ(errors[0].pointer, "/name");
  EXPECT_EQ(errors[0].rule, "minLength");
  EXPECT_EQ(errors[1].pointer, "/rate");
  EXPECT_EQ(errors[1].rule, "exclusiveMinimum");
  EXPECT_EQ(errors[1].message, "0 is not greater than the exclusive minimum 0");
  EXPECT_EQ(errors[2].pointer, "/rtae");
  EXPECT_EQ(errors[2].rule, "additionalProperties");
  EXPECT_EQ(errors[2].message,
            "property \"rtae\" is not allowed here (allowed: \"name\", \"rate\")");
  EXPECT_EQ(errors[3].pointer, "");
  EXPECT_EQ(errors[3].rule, "required");
  EXPECT_EQ(errors[3].message, "required property \"kind\" is missing");
  EXPECT_EQ(errors[4].message, "required property \"seeds\" is missing");
}

TEST(SchemaErrors, TypeMessageNamesValueActualAndExpectedType) {
  auto errors = errors_of(R"({"type": "integer"})", "1.5");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rule, "type");
  EXPECT_EQ(errors[0].message, "1.5 is of type \"number\", expected \"integer\"");
  errors = errors_of(R"({"type": ["string", "null"]})", "[1]");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].message, "[1] is of type \"array\", expected \"string\" or \"null\"");
  // Draft-07: a float with zero fractional part is an integer.
  EXPECT_TRUE(errors_of(R"({"type": "integer"})", "20.0").empty());
}

TEST(SchemaErrors, PointerTokensAreEscaped) {
  const auto errors =
      errors_of(R"({"additionalProperties": {"type": "string"}})", R"({"a/b~c": 1})");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].pointer, "/a~1b~0c");
}

TEST(SchemaErrors, ErrorsThroughReferencesPointAtTheInstance) {
  const auto errors = errors_of(
      R"({"definitions": {"rate": {"type": "number", "maximum": 10}},
          "properties": {"rates": {"type": "array", "items": {"$ref": "#/definitions/rate"}}}})",
      R"({"rates": [0.1, 30, "fast"]})");
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0].pointer, "/rates/1");
  EXPECT_EQ(errors[0].rule, "maximum");
  EXPECT_EQ(errors[1].pointer, "/rates/2");
  EXPECT_EQ(errors[1].rule, "type");
}

TEST(SchemaErrors, EnumConstUniqueAndDependencies) {
  auto errors = errors_of(R"({"enum": ["keep_going", "abort"]})", R"("retry")");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].message, "\"retry\" is not one of [\"keep_going\",\"abort\"]");
  errors = errors_of(R"({"uniqueItems": true})", "[1, 2, 1.0]");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].message, "items 0 and 2 are equal (1), items must be unique");
  errors = errors_of(R"({"dependencies": {"count": ["preset"]}})", R"({"count": 3})");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rule, "dependencies");
  EXPECT_EQ(errors[0].message, "property \"preset\" is required when \"count\" is present");
}

TEST(SchemaErrors, AnyOfSummarisesWhyEachAlternativeFailed) {
  const auto errors = errors_of(
      R"({"anyOf": [{"type": "integer", "minimum": 1}, {"type": "array", "minItems": 1}]})", "0");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rule, "anyOf");
  EXPECT_EQ(errors[0].message,
            "0 matches none of the 2 alternatives: (0) (root): 0 is less than the minimum 1; "
            "(1) (root): 0 is of type \"integer\", expected \"array\"");
}

TEST(SchemaErrors, IfThenReportsTheThenBranchErrorsDirectly) {
  const char* schema = R"({"if": {"properties": {"kind": {"const": "ensemble"}}},
                           "then": {"required": ["seeds"]}})";
  const auto errors = errors_of(schema, R"({"kind": "ensemble"})");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rule, "required");
  EXPECT_TRUE(errors_of(schema, R"({"kind": "rate_sweep"})").empty());
}

TEST(SchemaErrors, DecimalMultiplesAreMultiples) {
  // 0.07 / 0.01 == 7.000000000000001 in binary; the tolerance must accept it and still reject
  // 0.075, and integers must be exact far beyond 2^53.
  EXPECT_TRUE(errors_of(R"({"multipleOf": 0.01})", "0.07").empty());
  EXPECT_FALSE(errors_of(R"({"multipleOf": 0.01})", "0.075").empty());
  EXPECT_FALSE(errors_of(R"({"multipleOf": 2})", "9007199254740993").empty());
  EXPECT_TRUE(errors_of(R"({"multipleOf": 3})", "9007199254740993").empty());
}

TEST(SchemaErrors, StringLengthCountsCodePoints) {
  // "λλ" is 4 bytes, 2 characters.
  EXPECT_TRUE(errors_of(R"({"maxLength": 2})", "\"\xCE\xBB\xCE\xBB\"").empty());
  EXPECT_FALSE(errors_of(R"({"maxLength": 1})", "\"\xCE\xBB\xCE\xBB\"").empty());
}

void expect_invalid_schema(const char* schema, const std::string& expected_fragment) {
  try {
    Schema s{json::parse(schema)};
    ADD_FAILURE() << "accepted: " << schema;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(expected_fragment), std::string::npos)
        << "message: " << e.what();
  }
}

TEST(SchemaConstruction, RejectsInvalidSchemasNamingTheSchemaLocation) {
  expect_invalid_schema(R"({"properties": {"x": {"type": 1}}})", "#/properties/x/type");
  expect_invalid_schema(R"({"minimum": "zero"})", "#/minimum: \"zero\" is of type \"string\"");
  expect_invalid_schema(R"({"required": ["a", "a"]})", "uniqueItems");
  expect_invalid_schema(R"({"multipleOf": 0})", "exclusiveMinimum");
  expect_invalid_schema(R"({"properties": {"x": {"pattern": "(unclosed"}}})",
                        "#/properties/x/pattern: \"(unclosed\" is not a valid regular expression");
  expect_invalid_schema(R"({"patternProperties": {"[": {}}})", "#/patternProperties/[");
  expect_invalid_schema(R"({"items": {"$ref": "#/definitions/missing"}})",
                        "#/items: $ref \"#/definitions/missing\" does not resolve");
  expect_invalid_schema(R"({"$ref": "other.json#/a"})", "is not supported");
  expect_invalid_schema(R"({"$ref": "#anchor"})", "plain-name fragments");
  expect_invalid_schema(R"({"definitions": {"a": {"$id": "http://x/a"}}})", "nested \"$id\"");
  // A reference target outside the keywords the meta-schema checks is checked too.
  expect_invalid_schema(R"({"stash": {"type": 7}, "$ref": "#/stash"})", "#/stash");
}

TEST(SchemaConstruction, RejectsRecursionThatConsumesNothing) {
  expect_invalid_schema(R"({"$ref": "#"})", "recurses without consuming the instance");
  expect_invalid_schema(R"({"definitions": {"a": {"anyOf": [{"$ref": "#/definitions/b"}]},
                                            "b": {"not": {"$ref": "#/definitions/a"}}},
                            "$ref": "#/definitions/a"})",
                        "recurses without consuming the instance");
  // Recursion through properties consumes the instance and is fine.
  const Schema tree(json::parse(R"({"properties": {"child": {"$ref": "#"}}, "required": ["v"]})"));
  const auto errors = tree.validate(json::parse(R"({"v": 1, "child": {"child": {}}})"));
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0].pointer, "/child/child");
  EXPECT_EQ(errors[1].pointer, "/child");
}

TEST(SchemaConstruction, MetaschemaReferenceValidatesSchemas) {
  const Schema meta(json::parse(R"({"$ref": "http://json-schema.org/draft-07/schema#"})"));
  EXPECT_TRUE(meta.validate(json::parse(R"({"type": "object"})")).empty());
  EXPECT_FALSE(meta.validate(json::parse(R"({"type": "objekt"})")).empty());
}

class TempFile {
 public:
  TempFile(const std::string& name, const std::string& content)
      // The process id keeps parallel runs (ctest -j, several build trees) apart.
      : path_((std::filesystem::temp_directory_path() / (std::to_string(::getpid()) + "_" + name))
                  .string()) {
    std::ofstream(path_, std::ios::binary) << content;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string error_of_parsing(const std::string& path) {
  try {
    parse_file(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ParseFile, SyntaxErrorsNamePathLineAndColumn) {
  // Line 3, column 14 is the '}' that follows the dangling comma (counted by hand).
  const TempFile file("tetragel_parse_test.json",
                      "{\n  \"kind\": \"ensemble\",\n  \"seeds\": 4,}\n");
  const std::string message = error_of_parsing(file.path());
  EXPECT_EQ(message.rfind(file.path() + ":3:14: syntax error", 0), 0u) << message;
}

TEST(ParseFile, ColumnsCountCharactersNotBytes) {
  const TempFile file("tetragel_parse_utf8.json", "{\"\xCE\xBB\": 1 x}");
  const std::string message = error_of_parsing(file.path());
  // {"λ": 1 x  -> 'x' is the 9th character (10th byte).
  EXPECT_EQ(message.rfind(file.path() + ":1:9: ", 0), 0u) << message;
}

TEST(ParseFile, DuplicateKeysAreRejectedWithBothPositions) {
  const TempFile file("tetragel_parse_dup.json", "{\"run\": {\"seed\": 1,\n         \"seed\": 2}}");
  const std::string message = error_of_parsing(file.path());
  EXPECT_EQ(message, file.path() +
                         ":2:10: duplicate key \"seed\" in the object at \"/run\" (first given at "
                         "line 1, column 10)");
}

TEST(ParseFile, NumbersBeyondADoubleNamePathLineAndColumn) {
  const TempFile file("tetragel_parse_overflow.json", "{\"a\": 1,\n \"b\": 1e999}");
  const std::string message = error_of_parsing(file.path());
  // 1e999 starts at line 2, column 7.
  EXPECT_EQ(message.rfind(file.path() + ":2:7: ", 0), 0u) << message;
  EXPECT_NE(message.find("1e999"), std::string::npos) << message;
}

TEST(ParseFile, MissingFileIsNamed) {
  const std::string message = error_of_parsing("/nonexistent/campaign.json");
  EXPECT_EQ(message.rfind("/nonexistent/campaign.json: cannot open", 0), 0u) << message;
}

TEST(FormatErrors, OneLinePerErrorWithSourcePositions) {
  const Document doc = parse_document("{\n  \"seeds\": {\n    \"count\": -3\n  }\n}", "c.json");
  const Schema schema(json::parse(R"({"required": ["kind"],
      "properties": {"seeds": {"properties": {"count": {"minimum": 1}}}}})"));
  const auto errors = schema.validate(doc.value);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(format_errors(doc, errors),
            "c.json:3:14: /seeds/count: -3 is less than the minimum 1 [minimum]\n"
            "c.json:1:1: (root): required property \"kind\" is missing [required]\n");
  EXPECT_EQ(format_errors("c.json", errors),
            "c.json: /seeds/count: -3 is less than the minimum 1 [minimum]\n"
            "c.json: (root): required property \"kind\" is missing [required]\n");
}

TEST(SchemaFromFile, InvalidSchemaFileIsNamed) {
  const TempFile file("tetragel_bad_schema.json", R"({"type": "objekt"})");
  try {
    Schema::from_file(file.path());
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind(file.path() + ": invalid JSON Schema", 0), 0u)
        << e.what();
  }
}

TEST(DescribeValue, LongValuesAreCut) {
  EXPECT_EQ(describe_value(json(std::string(100, 'a')), 10), "\"aaaaaaaaa...");
  EXPECT_EQ(describe_value(json::parse(R"({"a":[1,2]})")), R"({"a":[1,2]})");
}

}  // namespace
}  // namespace tetragel::json
