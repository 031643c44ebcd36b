#include "solver/json/canonical.h"

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace tetragel::json {
namespace {

// 2^63 and 2^64 are exact doubles; integral doubles in this range convert to int64 / uint64
// without loss, so they can print as the integer a JSON writer would have written.
constexpr double kTwoTo63 = 9223372036854775808.0;
constexpr double kTwoTo64 = 18446744073709551616.0;

std::string format_double(double v) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument("canonical_dump: NaN or infinity has no JSON representation");
  }
  if (std::floor(v) == v && v >= -kTwoTo63 && v < kTwoTo64) {
    if (v < 0) return std::to_string(static_cast<std::int64_t>(v));
    return std::to_string(static_cast<std::uint64_t>(v));
  }
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, result.ptr);
}

void dump(const nlohmann::json& value, std::string& out) {
  switch (value.type()) {
    case nlohmann::json::value_t::object: {
      out += '{';
      bool first = true;
      // nlohmann::json's default object type is a std::map<std::string, ...>: iteration is
      // already in byte order of the keys.
      for (const auto& [key, member] : value.items()) {
        if (!first) out += ',';
        first = false;
        out += nlohmann::json(key).dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
        out += ':';
        dump(member, out);
      }
      out += '}';
      return;
    }
    case nlohmann::json::value_t::array: {
      out += '[';
      for (std::size_t i = 0; i < value.size(); ++i) {
        if (i > 0) out += ',';
        dump(value[i], out);
      }
      out += ']';
      return;
    }
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float:
      out += canonical_number(value);
      return;
    case nlohmann::json::value_t::binary:
      throw std::invalid_argument("canonical_dump: binary values have no JSON representation");
    case nlohmann::json::value_t::discarded:
      throw std::invalid_argument("canonical_dump: discarded value");
    default:  // string, boolean, null
      out += value.dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
      return;
  }
}

}  // namespace

std::string canonical_number(const nlohmann::json& number) {
  if (number.is_number_unsigned()) return std::to_string(number.get<std::uint64_t>());
  if (number.is_number_integer()) return std::to_string(number.get<std::int64_t>());
  if (number.is_number_float()) return format_double(number.get<double>());
  throw std::invalid_argument("canonical_number: not a number: " + number.dump());
}

std::string canonical_dump(const nlohmann::json& value) {
  std::string out;
  dump(value, out);
  return out;
}

}  // namespace tetragel::json
