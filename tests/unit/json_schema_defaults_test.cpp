// Schema::apply_defaults: absent properties take their schema's "default", also under
// references and in the branch an "if" selects, so that left-out and written-out values resolve
// to the same document.
#include <gtest/gtest.h>

#include "solver/json/schema.h"

namespace tetragel::json {
namespace {

using nlohmann::json;

TEST(ApplyDefaults, FillsAbsentPropertiesAndRecursesIntoDefaults) {
  const Schema schema(json::parse(R"({
    "properties": {
      "retries": {"type": "integer", "default": 2},
      "policy": {"type": "object", "default": {},
                 "properties": {"on_failure": {"default": "keep_going"}}},
      "given": {"default": 5}
    }})"));
  EXPECT_EQ(schema.apply_defaults(json::parse(R"({"given": 7})")),
            json::parse(R"({"given": 7, "retries": 2, "policy": {"on_failure": "keep_going"}})"));
  // Values that are present are never replaced, also when they are not valid.
  EXPECT_EQ(schema.apply_defaults(json::parse(R"({"retries": "x", "policy": {"on_failure": 1}})")),
            json::parse(R"({"retries": "x", "policy": {"on_failure": 1}, "given": 5})"));
  // Not an object: nothing to fill.
  EXPECT_EQ(schema.apply_defaults(json(3)), json(3));
}

TEST(ApplyDefaults, FollowsReferencesItemsAndAllOf) {
  const Schema schema(json::parse(R"({
    "definitions": {"wall": {"properties": {"friction": {"default": 0.4}}},
                    "lambda": {"type": "number", "default": 1}},
    "properties": {"walls": {"items": {"$ref": "#/definitions/wall"}},
                   "lambda": {"$ref": "#/definitions/lambda"}},
    "allOf": [{"properties": {"seeds": {"default": 20}}}]})"));
  EXPECT_EQ(schema.apply_defaults(json::parse(R"({"walls": [{}, {"friction": 0.7}]})")),
            json::parse(R"({"walls": [{"friction": 0.4}, {"friction": 0.7}],
                            "lambda": 1, "seeds": 20})"));
}

TEST(ApplyDefaults, IfSelectsWhichBranchDefaultsApply) {
  const Schema schema(json::parse(R"({
    "if": {"properties": {"kind": {"const": "rate_sweep"}}},
    "then": {"properties": {"rates": {"default": [0.1, 3.0]}}},
    "else": {"properties": {"rate": {"default": 3.0}}}})"));
  EXPECT_EQ(schema.apply_defaults(json::parse(R"({"kind": "rate_sweep"})")),
            json::parse(R"({"kind": "rate_sweep", "rates": [0.1, 3.0]})"));
  EXPECT_EQ(schema.apply_defaults(json::parse(R"({"kind": "ensemble"})")),
            json::parse(R"({"kind": "ensemble", "rate": 3.0})"));
}

TEST(ApplyDefaults, SelfContainingDefaultIsAnError) {
  const Schema schema(json::parse(R"({"properties": {"a": {"$ref": "#", "default": {}}}})"));
  // The $ref replaces its sibling "default" for validation, but the default is still read: the
  // schema as written says "a defaults to {}", and {} again lacks "a".
  EXPECT_THROW(schema.apply_defaults(json::object()), std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::json
