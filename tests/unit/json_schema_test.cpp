// The validator against the official JSON-Schema-Test-Suite (draft-07 files of Debian's
// json-schema-test-suite package): every case of every supported keyword file must give the
// suite's verdict. refRemote.json (references to other servers) and optional/ are out of scope.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "solver/json/schema.h"

namespace tetragel::json {
namespace {

const std::string kSuiteDir = "/usr/share/json-schema-test-suite/tests/draft7/";

const std::vector<std::string> kSupportedFiles = {"additionalItems.json",
                                                  "additionalProperties.json",
                                                  "allOf.json",
                                                  "anyOf.json",
                                                  "boolean_schema.json",
                                                  "const.json",
                                                  "contains.json",
                                                  "default.json",
                                                  "definitions.json",
                                                  "dependencies.json",
                                                  "enum.json",
                                                  "exclusiveMaximum.json",
                                                  "exclusiveMinimum.json",
                                                  "if-then-else.json",
                                                  "items.json",
                                                  "maxItems.json",
                                                  "maxLength.json",
                                                  "maxProperties.json",
                                                  "maximum.json",
                                                  "minItems.json",
                                                  "minLength.json",
                                                  "minProperties.json",
                                                  "minimum.json",
                                                  "multipleOf.json",
                                                  "not.json",
                                                  "oneOf.json",
                                                  "pattern.json",
                                                  "patternProperties.json",
                                                  "properties.json",
                                                  "propertyNames.json",
                                                  "ref.json",
                                                  "required.json",
                                                  "type.json",
                                                  "uniqueItems.json"};

// Test groups whose schema needs a feature we leave out on purpose. The constructor must reject
// them (std::invalid_argument) rather than validate them wrongly; that is checked too.
struct Skip {
  const char* file;
  const char* group;
  const char* reason;
};
const Skip kSkips[] = {
    {"ref.json", "Recursive references between schemas",
     "nested $id changing the base URI of references (\"$ref\": \"node\") is not supported"},
};

const Skip* find_skip(const std::string& file, const std::string& group) {
  for (const Skip& s : kSkips) {
    if (file == s.file && group == s.group) return &s;
  }
  return nullptr;
}

class Draft7Suite : public ::testing::TestWithParam<std::string> {};

TEST_P(Draft7Suite, EveryCaseGivesTheSuitesVerdict) {
  const std::string file = GetParam();
  ASSERT_TRUE(std::filesystem::exists(kSuiteDir + file))
      << kSuiteDir << file << " is missing: install the Debian package json-schema-test-suite";
  const nlohmann::json groups = parse_file(kSuiteDir + file);
  int cases = 0;
  int skipped = 0;
  for (const auto& group : groups) {
    const std::string group_name = group.at("description").get<std::string>();
    if (const Skip* skip = find_skip(file, group_name)) {
      EXPECT_THROW(Schema{group.at("schema")}, std::invalid_argument) << group_name;
      skipped += static_cast<int>(group.at("tests").size());
      std::cout << "skipped " << group.at("tests").size() << " cases of \"" << group_name
                << "\": " << skip->reason << "\n";
      continue;
    }
    std::optional<Schema> schema;
    try {
      schema.emplace(group.at("schema"));
    } catch (const std::exception& e) {
      ADD_FAILURE() << "group \"" << group_name << "\": schema rejected: " << e.what();
      continue;
    }
    for (const auto& test : group.at("tests")) {
      ++cases;
      const bool expected = test.at("valid").get<bool>();
      const auto errors = schema->validate(test.at("data"));
      EXPECT_EQ(errors.empty(), expected) << "group \"" << group_name << "\", case \""
                                          << test.at("description").get<std::string>() << "\"\n"
                                          << format_errors("data", errors);
      for (const SchemaError& e : errors) {
        EXPECT_FALSE(e.rule.empty());
        EXPECT_FALSE(e.message.empty());
      }
    }
  }
  std::cout << file << ": " << cases << " cases checked, " << skipped << " skipped\n";
  EXPECT_GT(cases, 0);
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = info.param.substr(0, info.param.size() - 5);  // without ".json"
  std::replace_if(
      name.begin(), name.end(), [](char c) { return !std::isalnum(c); }, '_');
  return name;
}

INSTANTIATE_TEST_SUITE_P(Draft7, Draft7Suite, ::testing::ValuesIn(kSupportedFiles), test_name);

// A new suite version adding a keyword file must not go unnoticed.
TEST(Draft7SuiteFiles, EveryFileIsEitherCheckedOrExcludedOnPurpose) {
  ASSERT_TRUE(std::filesystem::is_directory(kSuiteDir))
      << "install the Debian package json-schema-test-suite";
  std::set<std::string> expected(kSupportedFiles.begin(), kSupportedFiles.end());
  expected.insert("refRemote.json");
  std::set<std::string> found;
  for (const auto& entry : std::filesystem::directory_iterator(kSuiteDir)) {
    if (entry.is_regular_file()) found.insert(entry.path().filename().string());
  }
  EXPECT_EQ(found, expected);
}

// The project's own schemas must be valid draft-07 and use only what this validator supports
// (the constructor checks both).
TEST(ProjectSchemas, EverySchemaFileInSchemasCompiles) {
  int files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(TETRAGEL_SOURCE_DIR) + "/schemas")) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    EXPECT_NO_THROW(Schema::from_file(entry.path().string())) << entry.path();
  }
  EXPECT_GE(files, 1);
}

}  // namespace
}  // namespace tetragel::json
