#pragma once
// The canonical text of a JSON value, the input of every content hash (job identities,
// parameter-set ids). Two values that mean the same thing must give the same bytes:
//
//   * objects: keys sorted by their UTF-8 bytes (memcmp order), no duplicates, no whitespace;
//   * arrays: elements in order, no whitespace;
//   * numbers: compared by value, not by spelling, so 1, 1.0, 1e0 and 1.00 are the same:
//       - a value that is integral and lies in [-2^63, 2^64) prints as a plain decimal integer
//         ("1", "-3", "100000000", "0" also for -0.0);
//       - any other finite value prints in the shortest form that reads back to the same
//         double (std::to_chars), e.g. "0.1", "2.5e-05", "1e+20";
//       - NaN and infinities have no JSON spelling: std::invalid_argument;
//   * strings: JSON string syntax as nlohmann::json writes it (UTF-8 kept as is; '"', '\\' and
//     control characters escaped), invalid UTF-8 is an error;
//   * true, false, null as usual.
//
// Changing this rule changes every job id: only do it together with a store migration.
#include <nlohmann/json.hpp>
#include <string>

namespace tetragel::json {

std::string canonical_dump(const nlohmann::json& value);

// The canonical spelling of a single number (the rule above); exposed for tests and for code
// that builds identities by hand.
std::string canonical_number(const nlohmann::json& number);

}  // namespace tetragel::json
