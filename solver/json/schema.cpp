#include "solver/json/schema.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "solver/json/draft07.h"

// GCC 12 with -O2 and the sanitizers reports -Wmaybe-uninitialized inside libstdc++'s <regex>
// (std::function in the NFA states); the warning is in the library, not in this file.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <regex>
#pragma GCC diagnostic pop

namespace tetragel::json {

using Json = nlohmann::json;

// Compiled state. All pointers point into `owned` or into the static meta-schema, both of
// which live as long as the Impl and are never modified after construction.
struct Schema::Impl {
  Json owned;
  const Json* root = nullptr;
  // A schema object holding "$ref" -> the schema it refers to.
  std::unordered_map<const Json*, const Json*> ref_targets;
  // The "pattern" string value, or a patternProperties member's schema -> its compiled regex.
  std::unordered_map<const Json*, std::regex> regexes;
};

namespace {

// ---------------------------------------------------------------------------------------------
// Value helpers

bool is_integer_value(const Json& v) {
  if (v.is_number_integer()) return true;  // signed or unsigned
  if (!v.is_number_float()) return false;
  const double d = v.get<double>();
  return std::isfinite(d) && std::floor(d) == d;
}

// -1, 0 or 1. Integers compare exactly (signed against unsigned included); anything involving a
// float compares as double.
int compare_numbers(const Json& a, const Json& b) {
  auto three_way = [](auto x, auto y) { return x < y ? -1 : (y < x ? 1 : 0); };
  if (a.is_number_integer() && b.is_number_integer()) {
    const bool a_negative = !a.is_number_unsigned() && a.get<std::int64_t>() < 0;
    const bool b_negative = !b.is_number_unsigned() && b.get<std::int64_t>() < 0;
    if (a_negative != b_negative) return a_negative ? -1 : 1;
    if (a_negative) return three_way(a.get<std::int64_t>(), b.get<std::int64_t>());
    return three_way(a.get<std::uint64_t>(), b.get<std::uint64_t>());
  }
  return three_way(a.get<double>(), b.get<double>());
}

// JSON equality as the specification defines it: numbers by value (1 == 1.0), objects without
// regard to member order, arrays element by element.
bool equal_values(const Json& a, const Json& b) {
  if (a.is_number() && b.is_number()) return compare_numbers(a, b) == 0;
  if (a.type() != b.type()) return false;
  if (a.is_array()) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!equal_values(a[i], b[i])) return false;
    }
    return true;
  }
  if (a.is_object()) {
    if (a.size() != b.size()) return false;
    for (const auto& [key, value] : a.items()) {
      const auto it = b.find(key);
      if (it == b.end() || !equal_values(value, *it)) return false;
    }
    return true;
  }
  return a == b;
}

bool has_type(const Json& v, std::string_view type) {
  if (type == "integer") return is_integer_value(v);
  if (type == "number") return v.is_number();
  if (type == "string") return v.is_string();
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "boolean") return v.is_boolean();
  if (type == "null") return v.is_null();
  return false;
}

std::string type_name(const Json& v) {
  if (v.is_number()) return is_integer_value(v) ? "integer" : "number";
  return v.type_name();
}

// Draft-07 counts string length in Unicode code points, not bytes.
std::size_t code_points(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) {
    if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++n;
  }
  return n;
}

bool is_multiple_of(const Json& value, const Json& divisor) {
  if (value.is_number_integer() && divisor.is_number_integer()) {
    auto magnitude = [](const Json& v) -> std::uint64_t {
      if (v.is_number_unsigned()) return v.get<std::uint64_t>();
      const std::int64_t i = v.get<std::int64_t>();
      // Negate in unsigned arithmetic: -INT64_MIN does not fit in int64.
      return i < 0 ? std::uint64_t{0} - static_cast<std::uint64_t>(i)
                   : static_cast<std::uint64_t>(i);
    };
    return magnitude(value) % magnitude(divisor) == 0;
  }
  const double x = value.get<double>();
  if (x == 0.0) return true;
  const double quotient = x / divisor.get<double>();
  if (!std::isfinite(quotient)) return false;
  // Decimal multiples are not exact in binary (0.0075 / 0.0001 == 74.99999999999999); a few
  // ulps of the quotient absorb that without accepting 0.00751.
  const double tolerance = 8 * std::numeric_limits<double>::epsilon() * std::abs(quotient);
  return std::abs(quotient - std::round(quotient)) <= tolerance;
}

std::string json_string(std::string_view s) { return Json(std::string(s)).dump(); }

std::string show_pointer(const std::string& pointer) {
  return pointer.empty() ? "(root)" : pointer;
}

std::string percent_decode(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Validation

using Errors = std::vector<SchemaError>;

class Validator {
 public:
  explicit Validator(const Schema::Impl& impl) : impl_(impl) {}

  void check(const Json& schema, const Json& instance, const std::string& pointer,
             Errors& errors) const {
    if (schema.is_boolean()) {
      if (!schema.get<bool>()) {
        errors.push_back({pointer, "false",
                          describe_value(instance) + " is not allowed here (the schema is false)"});
      }
      return;
    }
    // In draft-07 a $ref replaces its siblings.
    if (const auto ref = impl_.ref_targets.find(&schema); ref != impl_.ref_targets.end()) {
      check(*ref->second, instance, pointer, errors);
      return;
    }
    check_generic(schema, instance, pointer, errors);
    if (instance.is_number()) check_number(schema, instance, pointer, errors);
    if (instance.is_string()) check_string(schema, instance, pointer, errors);
    if (instance.is_array()) check_array(schema, instance, pointer, errors);
    if (instance.is_object()) check_object(schema, instance, pointer, errors);
    check_combinators(schema, instance, pointer, errors);
  }

 private:
  static const Json* keyword(const Json& schema, const char* name) {
    const auto it = schema.find(name);
    return it == schema.end() ? nullptr : &*it;
  }

  bool valid(const Json& schema, const Json& instance, const std::string& pointer,
             Errors* collected = nullptr) const {
    Errors local;
    check(schema, instance, pointer, local);
    const bool ok = local.empty();
    if (collected != nullptr) *collected = std::move(local);
    return ok;
  }

  void check_generic(const Json& schema, const Json& instance, const std::string& pointer,
                     Errors& errors) const {
    if (const Json* type = keyword(schema, "type")) {
      bool ok = false;
      std::string expected;
      if (type->is_string()) {
        ok = has_type(instance, type->get<std::string>());
        expected = json_string(type->get<std::string>());
      } else {
        for (const Json& t : *type) {
          ok = ok || has_type(instance, t.get<std::string>());
          expected += (expected.empty() ? "" : " or ") + json_string(t.get<std::string>());
        }
      }
      if (!ok) {
        errors.push_back({pointer, "type",
                          describe_value(instance) + " is of type " +
                              json_string(type_name(instance)) + ", expected " + expected});
      }
    }
    if (const Json* options = keyword(schema, "enum")) {
      bool found = false;
      for (const Json& option : *options) found = found || equal_values(instance, option);
      if (!found) {
        errors.push_back(
            {pointer, "enum",
             describe_value(instance) + " is not one of " + describe_value(*options, 120)});
      }
    }
    if (const Json* constant = keyword(schema, "const")) {
      if (!equal_values(instance, *constant)) {
        errors.push_back(
            {pointer, "const",
             describe_value(instance) + " is not the required value " + describe_value(*constant)});
      }
    }
  }

  void check_number(const Json& schema, const Json& instance, const std::string& pointer,
                    Errors& errors) const {
    const std::string value = describe_value(instance);
    if (const Json* bound = keyword(schema, "minimum");
        bound && compare_numbers(instance, *bound) < 0) {
      errors.push_back({pointer, "minimum", value + " is less than the minimum " + bound->dump()});
    }
    if (const Json* bound = keyword(schema, "maximum");
        bound && compare_numbers(instance, *bound) > 0) {
      errors.push_back(
          {pointer, "maximum", value + " is greater than the maximum " + bound->dump()});
    }
    if (const Json* bound = keyword(schema, "exclusiveMinimum");
        bound && compare_numbers(instance, *bound) <= 0) {
      errors.push_back({pointer, "exclusiveMinimum",
                        value + " is not greater than the exclusive minimum " + bound->dump()});
    }
    if (const Json* bound = keyword(schema, "exclusiveMaximum");
        bound && compare_numbers(instance, *bound) >= 0) {
      errors.push_back({pointer, "exclusiveMaximum",
                        value + " is not less than the exclusive maximum " + bound->dump()});
    }
    if (const Json* divisor = keyword(schema, "multipleOf");
        divisor && !is_multiple_of(instance, *divisor)) {
      errors.push_back({pointer, "multipleOf", value + " is not a multiple of " + divisor->dump()});
    }
  }

  void check_string(const Json& schema, const Json& instance, const std::string& pointer,
                    Errors& errors) const {
    const std::string& s = instance.get_ref<const std::string&>();
    const std::size_t length = code_points(s);
    if (const Json* min = keyword(schema, "minLength"); min && length < min->get<std::size_t>()) {
      errors.push_back({pointer, "minLength",
                        describe_value(instance) + " has " + std::to_string(length) +
                            " characters, fewer than the minimum " + min->dump()});
    }
    if (const Json* max = keyword(schema, "maxLength"); max && length > max->get<std::size_t>()) {
      errors.push_back({pointer, "maxLength",
                        describe_value(instance) + " has " + std::to_string(length) +
                            " characters, more than the maximum " + max->dump()});
    }
    if (const Json* pattern = keyword(schema, "pattern")) {
      if (!std::regex_search(s, impl_.regexes.at(pattern))) {
        errors.push_back(
            {pointer, "pattern",
             describe_value(instance) + " does not match the pattern " + pattern->dump()});
      }
    }
  }

  void check_array(const Json& schema, const Json& instance, const std::string& pointer,
                   Errors& errors) const {
    const std::size_t n = instance.size();
    auto item_pointer = [&](std::size_t i) { return pointer + "/" + std::to_string(i); };
    if (const Json* items = keyword(schema, "items")) {
      if (items->is_array()) {
        for (std::size_t i = 0; i < n && i < items->size(); ++i) {
          check((*items)[i], instance[i], item_pointer(i), errors);
        }
        const Json* additional = keyword(schema, "additionalItems");
        if (additional != nullptr && n > items->size()) {
          if (additional->is_boolean() && !additional->get<bool>()) {
            errors.push_back({item_pointer(items->size()), "additionalItems",
                              "the array has " + std::to_string(n) + " items, at most " +
                                  std::to_string(items->size()) + " are allowed"});
          } else {
            for (std::size_t i = items->size(); i < n; ++i) {
              check(*additional, instance[i], item_pointer(i), errors);
            }
          }
        }
      } else {
        for (std::size_t i = 0; i < n; ++i) check(*items, instance[i], item_pointer(i), errors);
      }
    }
    if (const Json* min = keyword(schema, "minItems"); min && n < min->get<std::size_t>()) {
      errors.push_back(
          {pointer, "minItems",
           "the array has " + std::to_string(n) + " items, fewer than the minimum " + min->dump()});
    }
    if (const Json* max = keyword(schema, "maxItems"); max && n > max->get<std::size_t>()) {
      errors.push_back(
          {pointer, "maxItems",
           "the array has " + std::to_string(n) + " items, more than the maximum " + max->dump()});
    }
    if (const Json* unique = keyword(schema, "uniqueItems"); unique && unique->get<bool>()) {
      bool reported = false;
      for (std::size_t i = 0; i < n && !reported; ++i) {
        for (std::size_t j = i + 1; j < n && !reported; ++j) {
          if (equal_values(instance[i], instance[j])) {
            errors.push_back({pointer, "uniqueItems",
                              "items " + std::to_string(i) + " and " + std::to_string(j) +
                                  " are equal (" + describe_value(instance[i]) +
                                  "), items must be unique"});
            reported = true;
          }
        }
      }
    }
    if (const Json* contains = keyword(schema, "contains")) {
      bool found = false;
      for (std::size_t i = 0; i < n && !found; ++i) {
        found = valid(*contains, instance[i], item_pointer(i));
      }
      if (!found) {
        errors.push_back(
            {pointer, "contains", "no item of the array matches the 'contains' schema"});
      }
    }
  }

  void check_object(const Json& schema, const Json& instance, const std::string& pointer,
                    Errors& errors) const {
    const Json* properties = keyword(schema, "properties");
    const Json* patterns = keyword(schema, "patternProperties");
    const Json* additional = keyword(schema, "additionalProperties");
    for (const auto& [key, value] : instance.items()) {
      const std::string member = pointer + "/" + escape_pointer_token(key);
      bool matched = false;
      if (properties != nullptr) {
        if (const auto it = properties->find(key); it != properties->end()) {
          matched = true;
          check(*it, value, member, errors);
        }
      }
      if (patterns != nullptr) {
        for (const auto& [pattern, subschema] : patterns->items()) {
          if (std::regex_search(key, impl_.regexes.at(&subschema))) {
            matched = true;
            check(subschema, value, member, errors);
          }
        }
      }
      if (matched || additional == nullptr) continue;
      if (additional->is_boolean() && !additional->get<bool>()) {
        errors.push_back(
            {member, "additionalProperties",
             "property " + json_string(key) + " is not allowed here" + allowed_names(properties)});
      } else {
        check(*additional, value, member, errors);
      }
    }
    if (const Json* required = keyword(schema, "required")) {
      for (const Json& name : *required) {
        if (!instance.contains(name.get<std::string>())) {
          errors.push_back(
              {pointer, "required", "required property " + name.dump() + " is missing"});
        }
      }
    }
    if (const Json* min = keyword(schema, "minProperties");
        min && instance.size() < min->get<std::size_t>()) {
      errors.push_back({pointer, "minProperties",
                        "the object has " + std::to_string(instance.size()) +
                            " properties, fewer than the minimum " + min->dump()});
    }
    if (const Json* max = keyword(schema, "maxProperties");
        max && instance.size() > max->get<std::size_t>()) {
      errors.push_back({pointer, "maxProperties",
                        "the object has " + std::to_string(instance.size()) +
                            " properties, more than the maximum " + max->dump()});
    }
    if (const Json* names = keyword(schema, "propertyNames")) {
      for (const auto& [key, value] : instance.items()) {
        Errors sub;
        if (!valid(*names, Json(key), pointer + "/" + escape_pointer_token(key), &sub)) {
          errors.push_back(
              {pointer + "/" + escape_pointer_token(key), "propertyNames",
               "property name " + json_string(key) + " is not allowed: " + sub.front().message});
        }
      }
    }
    if (const Json* dependencies = keyword(schema, "dependencies")) {
      for (const auto& [key, dependency] : dependencies->items()) {
        if (!instance.contains(key)) continue;
        if (dependency.is_array()) {
          for (const Json& name : dependency) {
            if (!instance.contains(name.get<std::string>())) {
              errors.push_back({pointer, "dependencies",
                                "property " + name.dump() + " is required when " +
                                    json_string(key) + " is present"});
            }
          }
        } else {
          check(dependency, instance, pointer, errors);
        }
      }
    }
  }

  static std::string allowed_names(const Json* properties) {
    if (properties == nullptr || properties->empty()) return "";
    std::string names;
    for (const auto& [key, value] : properties->items()) {
      names += (names.empty() ? "" : ", ") + json_string(key);
    }
    return " (allowed: " + names + ")";
  }

  // "(0) /x: message; (1) ..." with the first error of every failed alternative.
  static std::string summarise(const std::vector<Errors>& failures) {
    std::string out;
    for (std::size_t i = 0; i < failures.size(); ++i) {
      if (failures[i].empty()) continue;
      const SchemaError& first = failures[i].front();
      out += (out.empty() ? "" : "; ") + std::string("(") + std::to_string(i) + ") " +
             show_pointer(first.pointer) + ": " + first.message;
    }
    return out;
  }

  void check_combinators(const Json& schema, const Json& instance, const std::string& pointer,
                         Errors& errors) const {
    if (const Json* all = keyword(schema, "allOf")) {
      for (const Json& sub : *all) check(sub, instance, pointer, errors);
    }
    if (const Json* any = keyword(schema, "anyOf")) {
      std::vector<Errors> failures(any->size());
      bool ok = false;
      for (std::size_t i = 0; i < any->size() && !ok; ++i) {
        ok = valid((*any)[i], instance, pointer, &failures[i]);
      }
      if (!ok) {
        errors.push_back({pointer, "anyOf",
                          describe_value(instance) + " matches none of the " +
                              std::to_string(any->size()) +
                              " alternatives: " + summarise(failures)});
      }
    }
    if (const Json* one = keyword(schema, "oneOf")) {
      std::vector<Errors> failures(one->size());
      std::vector<std::size_t> matches;
      for (std::size_t i = 0; i < one->size(); ++i) {
        if (valid((*one)[i], instance, pointer, &failures[i])) matches.push_back(i);
      }
      if (matches.empty()) {
        errors.push_back({pointer, "oneOf",
                          describe_value(instance) + " matches none of the " +
                              std::to_string(one->size()) +
                              " alternatives: " + summarise(failures)});
      } else if (matches.size() > 1) {
        errors.push_back({pointer, "oneOf",
                          describe_value(instance) + " matches alternatives " +
                              std::to_string(matches[0]) + " and " + std::to_string(matches[1]) +
                              ", exactly one must match"});
      }
    }
    if (const Json* negated = keyword(schema, "not");
        negated && valid(*negated, instance, pointer)) {
      errors.push_back(
          {pointer, "not", describe_value(instance) + " must not match the 'not' schema"});
    }
    if (const Json* condition = keyword(schema, "if")) {
      const char* branch = valid(*condition, instance, pointer) ? "then" : "else";
      if (const Json* sub = keyword(schema, branch)) check(*sub, instance, pointer, errors);
    }
  }

  const Schema::Impl& impl_;
};

// ---------------------------------------------------------------------------------------------
// Defaults

class DefaultFiller {
 public:
  explicit DefaultFiller(const Schema::Impl& impl) : impl_(impl) {}

  void fill(const Json& schema, Json& instance, int depth = 0) const {
    // A default that contains itself ({"properties": {"a": {"$ref": "#", "default": {}}}}) would
    // otherwise grow the instance forever.
    if (depth > kMaxDepth) {
      throw std::invalid_argument("schema defaults nest deeper than " + std::to_string(kMaxDepth) +
                                  " levels: a default recurses into itself");
    }
    if (!schema.is_object()) return;
    if (const auto ref = impl_.ref_targets.find(&schema); ref != impl_.ref_targets.end()) {
      fill(*ref->second, instance, depth + 1);
      return;
    }
    if (instance.is_object()) {
      if (const auto properties = schema.find("properties"); properties != schema.end()) {
        for (const auto& [key, sub] : properties->items()) {
          if (!instance.contains(key)) {
            if (const Json* value = default_of(sub)) instance[key] = *value;
          }
          if (const auto member = instance.find(key); member != instance.end())
            fill(sub, *member, depth + 1);
        }
      }
    }
    if (instance.is_array()) {
      if (const auto items = schema.find("items"); items != schema.end()) {
        for (std::size_t i = 0; i < instance.size(); ++i) {
          if (!items->is_array()) {
            fill(*items, instance[i], depth + 1);
          } else if (i < items->size()) {
            fill((*items)[i], instance[i], depth + 1);
          }
        }
      }
    }
    if (const auto all = schema.find("allOf"); all != schema.end()) {
      for (const Json& sub : *all) fill(sub, instance, depth + 1);
    }
    if (const auto condition = schema.find("if"); condition != schema.end()) {
      Errors errors;
      Validator(impl_).check(*condition, instance, "", errors);
      const auto branch = schema.find(errors.empty() ? "then" : "else");
      if (branch != schema.end()) fill(*branch, instance, depth + 1);
    }
  }

 private:
  static constexpr int kMaxDepth = 1000;

  const Json* default_of(const Json& schema) const {
    if (!schema.is_object()) return nullptr;
    if (const auto value = schema.find("default"); value != schema.end()) return &*value;
    if (const auto ref = impl_.ref_targets.find(&schema); ref != impl_.ref_targets.end()) {
      return default_of(*ref->second);
    }
    return nullptr;
  }

  const Schema::Impl& impl_;
};

// ---------------------------------------------------------------------------------------------
// Compilation: resolve references, compile patterns, reject what is not supported.

std::vector<SchemaError> metaschema_errors(const Json& schema);

class Compiler {
 public:
  Compiler(Schema::Impl& impl, bool trusted) : impl_(impl), trusted_(trusted) {}

  void compile(const Json& schema, const Json& document, const std::string& pointer) {
    if (!visited_.insert(&schema).second) return;
    const std::string here = location(document, pointer);
    if (schema.is_boolean()) return;
    if (!schema.is_object()) {
      throw std::invalid_argument(here + ": a schema must be an object or a boolean, not " +
                                  describe_value(schema));
    }
    if (&schema != &document && schema.contains("$id")) {
      throw std::invalid_argument(here +
                                  ": a nested \"$id\" (changing the base URI of the "
                                  "references below it) is not supported");
    }
    auto& edges = same_instance_[&schema];
    if (const auto ref = schema.find("$ref"); ref != schema.end()) {
      const auto [target_document, target, target_pointer] = resolve(*ref, document, here);
      impl_.ref_targets[&schema] = target;
      edges.push_back(target);
      if (!trusted_ && target_document != &draft07_metaschema() && !visited_.contains(target)) {
        // A reference may point anywhere, also outside the keywords the meta-schema checks.
        if (const auto errors = metaschema_errors(*target); !errors.empty()) {
          throw std::invalid_argument(location(*target_document, target_pointer) +
                                      " (the target of " + here +
                                      "/$ref) is not a valid schema: " + errors.front().message);
        }
      }
      compile(*target, *target_document, target_pointer);
    }
    if (const auto pattern = schema.find("pattern"); pattern != schema.end()) {
      impl_.regexes.emplace(&*pattern, make_regex(pattern->get<std::string>(), here + "/pattern"));
    }
    for (const char* name : {"additionalItems", "additionalProperties", "contains", "propertyNames",
                             "not", "if", "then", "else", "items"}) {
      const auto it = schema.find(name);
      if (it == schema.end()) continue;
      const std::string sub = pointer + "/" + name;
      if (it->is_array()) {  // "items" in array form
        for (std::size_t i = 0; i < it->size(); ++i) {
          compile((*it)[i], document, sub + "/" + std::to_string(i));
        }
      } else {
        compile(*it, document, sub);
      }
    }
    for (const char* name : {"allOf", "anyOf", "oneOf"}) {
      const auto it = schema.find(name);
      if (it == schema.end()) continue;
      for (std::size_t i = 0; i < it->size(); ++i) {
        compile((*it)[i], document, pointer + "/" + name + "/" + std::to_string(i));
        edges.push_back(&(*it)[i]);
      }
    }
    for (const char* name : {"not", "if", "then", "else"}) {
      if (const auto it = schema.find(name); it != schema.end()) edges.push_back(&*it);
    }
    for (const char* name : {"properties", "patternProperties", "definitions", "dependencies"}) {
      const auto it = schema.find(name);
      if (it == schema.end()) continue;
      for (const auto& [key, sub] : it->items()) {
        if (sub.is_array()) continue;  // a "dependencies" list of property names
        const std::string sub_pointer = pointer + "/" + name + "/" + escape_pointer_token(key);
        compile(sub, document, sub_pointer);
        if (std::string_view(name) == "patternProperties") {
          impl_.regexes.emplace(&sub, make_regex(key, location(document, sub_pointer)));
        }
        if (std::string_view(name) == "dependencies") edges.push_back(&sub);
      }
    }
    if (schema.contains("$ref")) {
      // Siblings of $ref are compiled (they may be referenced) but never applied.
      edges.assign(1, impl_.ref_targets.at(&schema));
    }
    names_[&schema] = here;
  }

  // A cycle through keywords that apply to the same instance (allOf, $ref, ...) would recurse
  // forever whatever the instance; reject it here instead of overflowing the stack later.
  void reject_cycles() const {
    enum class Mark { kActive, kDone };
    std::unordered_map<const Json*, Mark> marks;
    std::vector<const Json*> path;
    auto visit = [&](auto& self, const Json* node) -> void {
      if (const auto it = marks.find(node); it != marks.end()) {
        if (it->second == Mark::kActive) {
          std::string cycle;
          for (auto p = std::find(path.begin(), path.end(), node); p != path.end(); ++p) {
            cycle += name_of(*p) + " -> ";
          }
          throw std::invalid_argument(
              "the schema recurses without consuming the instance: " + cycle + name_of(node));
        }
        return;
      }
      marks[node] = Mark::kActive;
      path.push_back(node);
      if (const auto edges = same_instance_.find(node); edges != same_instance_.end()) {
        for (const Json* next : edges->second) self(self, next);
      }
      path.pop_back();
      marks[node] = Mark::kDone;
    };
    for (const auto& [node, edges] : same_instance_) visit(visit, node);
  }

 private:
  struct Resolved {
    const Json* document;
    const Json* target;
    std::string pointer;
  };

  std::string location(const Json& document, const std::string& pointer) const {
    if (&document == &draft07_metaschema())
      return std::string(kDraft07MetaschemaUri) + "#" + pointer;
    return "#" + pointer;
  }

  std::string name_of(const Json* node) const {
    const auto it = names_.find(node);
    return it == names_.end() ? "?" : it->second;
  }

  static std::string root_id(const Json& document) {
    if (!document.is_object()) return "";
    const auto id = document.find("$id");
    if (id == document.end() || !id->is_string()) return "";
    std::string s = id->get<std::string>();
    if (!s.empty() && s.back() == '#') s.pop_back();
    return s;
  }

  Resolved resolve(const Json& ref, const Json& document, const std::string& here) const {
    const std::string text = ref.get<std::string>();
    const std::size_t hash = text.find('#');
    const std::string base = text.substr(0, hash);
    const std::string fragment =
        hash == std::string::npos ? "" : percent_decode(text.substr(hash + 1));
    const Json* target_document = nullptr;
    if (base.empty() || (base == root_id(document) && !base.empty())) {
      target_document = &document;
    } else if (base == kDraft07MetaschemaUri) {
      target_document = &draft07_metaschema();
    } else {
      throw std::invalid_argument(here + ": $ref " + json_string(text) +
                                  " is not supported: only references within the document "
                                  "(\"#...\") and to the draft-07 meta-schema are");
    }
    if (!fragment.empty() && fragment.front() != '/') {
      throw std::invalid_argument(here + ": $ref " + json_string(text) +
                                  ": plain-name fragments ($id anchors) are not supported");
    }
    try {
      const Json::json_pointer pointer(fragment);
      if (!target_document->contains(pointer)) {
        throw std::invalid_argument(here + ": $ref " + json_string(text) + " does not resolve");
      }
      return {target_document, &target_document->at(pointer), fragment};
    } catch (const Json::exception&) {
      throw std::invalid_argument(here + ": $ref " + json_string(text) +
                                  " is not a valid JSON pointer");
    }
  }

  static std::regex make_regex(const std::string& pattern, const std::string& where) {
    try {
      return std::regex(pattern, std::regex::ECMAScript);
    } catch (const std::regex_error& e) {
      throw std::invalid_argument(where + ": " + json_string(pattern) +
                                  " is not a valid regular expression: " + e.what());
    }
  }

  Schema::Impl& impl_;
  bool trusted_;
  std::unordered_set<const Json*> visited_;
  std::unordered_map<const Json*, std::vector<const Json*>> same_instance_;
  std::unordered_map<const Json*, std::string> names_;
};

const Schema::Impl& metaschema_impl() {
  static const Schema::Impl impl = [] {
    Schema::Impl m;
    m.root = &draft07_metaschema();
    Compiler compiler(m, /*trusted=*/true);
    compiler.compile(*m.root, *m.root, "");
    compiler.reject_cycles();
    return m;
  }();
  return impl;
}

std::vector<SchemaError> metaschema_errors(const Json& schema) {
  Errors errors;
  Validator(metaschema_impl()).check(*metaschema_impl().root, schema, "", errors);
  return errors;
}

}  // namespace

Schema::Schema(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

Schema::Schema(nlohmann::json schema) {
  if (const auto errors = metaschema_errors(schema); !errors.empty()) {
    std::string text = "invalid JSON Schema (draft-07):";
    for (const SchemaError& e : errors) {
      text += "\n  #" + e.pointer + ": " + e.message + " [" + e.rule + "]";
    }
    throw std::invalid_argument(text);
  }
  auto impl = std::make_shared<Impl>();
  impl->owned = std::move(schema);
  impl->root = &impl->owned;
  Compiler compiler(*impl, /*trusted=*/false);
  compiler.compile(*impl->root, *impl->root, "");
  compiler.reject_cycles();
  impl_ = std::move(impl);
}

Schema Schema::from_file(const std::string& path) {
  Json document = parse_file(path);
  try {
    return Schema(std::move(document));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

std::vector<SchemaError> Schema::validate(const nlohmann::json& instance) const {
  Errors errors;
  Validator(*impl_).check(*impl_->root, instance, "", errors);
  return errors;
}

nlohmann::json Schema::apply_defaults(nlohmann::json instance) const {
  DefaultFiller(*impl_).fill(*impl_->root, instance);
  return instance;
}

const nlohmann::json& Schema::json() const { return *impl_->root; }

std::string describe_value(const nlohmann::json& value, std::size_t max_chars) {
  std::string text = value.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (text.size() > max_chars) {
    // Cut on a UTF-8 character boundary.
    std::size_t cut = max_chars;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text = text.substr(0, cut) + "...";
  }
  return text;
}

std::string format_errors(const std::string& source, const std::vector<SchemaError>& errors) {
  std::string out;
  for (const SchemaError& e : errors) {
    out += source + ": " + show_pointer(e.pointer) + ": " + e.message + " [" + e.rule + "]\n";
  }
  return out;
}

std::string format_errors(const Document& document, const std::vector<SchemaError>& errors) {
  std::string out;
  for (const SchemaError& e : errors) {
    out += document.source;
    if (const auto p = document.positions.locate(e.pointer)) {
      // Appended piecewise: GCC 12 reports a false -Wrestrict for ":" + std::to_string(...).
      out += ':';
      out += std::to_string(p->line);
      out += ':';
      out += std::to_string(p->column);
    }
    out += ": " + show_pointer(e.pointer) + ": " + e.message + " [" + e.rule + "]\n";
  }
  return out;
}

}  // namespace tetragel::json
