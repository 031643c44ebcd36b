#pragma once
// The draft-07 meta-schema, built in so that schemas are checked without network access and
// "$ref": "http://json-schema.org/draft-07/schema#" resolves.
#include <nlohmann/json.hpp>
#include <string_view>

namespace tetragel::json {

inline constexpr std::string_view kDraft07MetaschemaUri = "http://json-schema.org/draft-07/schema";

const nlohmann::json& draft07_metaschema();

}  // namespace tetragel::json
