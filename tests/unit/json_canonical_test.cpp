// The canonical form that job identities are hashed from: equal meaning must give equal bytes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "solver/json/canonical.h"

namespace tetragel::json {
namespace {

using nlohmann::json;

std::string canonical_text(const char* text) { return canonical_dump(json::parse(text)); }

TEST(CanonicalDump, IntegralNumbersPrintAsIntegersWhateverTheSpelling) {
  EXPECT_EQ(canonical_text("1"), "1");
  EXPECT_EQ(canonical_text("1.0"), "1");
  EXPECT_EQ(canonical_text("1e0"), "1");
  EXPECT_EQ(canonical_text("10E-1"), "1");
  EXPECT_EQ(canonical_text("-3.000"), "-3");
  EXPECT_EQ(canonical_text("-0.0"), "0");
  EXPECT_EQ(canonical_text("1e8"), "100000000");
  EXPECT_EQ(canonical_dump(json(233)), canonical_dump(json(233.0)));
  EXPECT_EQ(canonical_dump(json(233u)), canonical_dump(json(233.0)));
}

TEST(CanonicalDump, IntegersKeepAllTheirDigits) {
  EXPECT_EQ(canonical_text("9007199254740993"), "9007199254740993");  // 2^53 + 1, not a double
  EXPECT_EQ(canonical_text("18446744073709551615"), "18446744073709551615");
  EXPECT_EQ(canonical_text("-9223372036854775808"), "-9223372036854775808");
  // 1e19 is an exact double within uint64: the same text as the integer literal.
  EXPECT_EQ(canonical_text("1e19"), canonical_text("10000000000000000000"));
  // Beyond 2^64 there is no integer type; the shortest round-trip form is used.
  EXPECT_EQ(canonical_text("1e20"), "1e+20");
}

TEST(CanonicalDump, NonIntegralNumbersUseTheShortestRoundTripForm) {
  EXPECT_EQ(canonical_text("0.1"), "0.1");
  EXPECT_EQ(canonical_text("0.10"), "0.1");
  EXPECT_EQ(canonical_text("2.5e-5"), "2.5e-05");
  EXPECT_EQ(canonical_text("5.12"), "5.12");
  EXPECT_EQ(canonical_text("1.98"), "1.98");
  const double values[] = {1.0 / 3.0,
                           2.0 / 3.0,
                           1e-300,
                           5e-324,
                           1.7976931348623157e308,
                           0.30000000000000004,
                           -2.2250738585072014e-308,
                           3.3300000000000001e-5};
  for (double v : values) {
    const std::string text = canonical_dump(json(v));
    // strtod, not stod: stod throws on the subnormal 5e-324.
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), v) << text;  // bit-exact round trip
  }
  // 0.1 + 0.2 is a different double from 0.3 and must stay distinguishable.
  EXPECT_NE(canonical_dump(json(0.1 + 0.2)), canonical_dump(json(0.3)));
}

TEST(CanonicalDump, KeysAreSortedAndWhitespaceRemovedAtEveryDepth) {
  EXPECT_EQ(canonical_text(R"({ "b" : 1, "a" : [ 1, 2.50, { "d" : null, "c" : true } ] })"),
            R"({"a":[1,2.5,{"c":true,"d":null}],"b":1})");
  const char* one =
      R"({"preset":"coarse","overrides":{"cohesion":{"h11":233,"h22":5.12},"youngs_modulus":1e8}})";
  const char* two =
      R"({"overrides":{"youngs_modulus":100000000.0,"cohesion":{"h22":5.120,"h11":233.0}},
                        "preset":"coarse"})";
  EXPECT_EQ(canonical_text(one), canonical_text(two));
  // Array order is meaning, not presentation.
  EXPECT_NE(canonical_text("[1,2]"), canonical_text("[2,1]"));
}

TEST(CanonicalDump, StringsUseJsonEscapes) {
  EXPECT_EQ(canonical_dump(json("a\"b\\c\n")), R"("a\"b\\c\n")");
  EXPECT_EQ(canonical_dump(json("\xCE\xBB")), "\"\xCE\xBB\"");  // UTF-8 kept as is
  EXPECT_EQ(canonical_dump(json::object({{"\xCE\xBB", 1}, {"z", 2}})), "{\"z\":2,\"\xCE\xBB\":1}");
  EXPECT_THROW(canonical_dump(json("\xFF")), json::type_error);
}

TEST(CanonicalDump, RejectsValuesWithoutJsonSpelling) {
  EXPECT_THROW(canonical_dump(json(std::nan(""))), std::invalid_argument);
  EXPECT_THROW(canonical_dump(json::array({1, std::numeric_limits<double>::infinity()})),
               std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::json
