// A minimal JSON Schema (2020-12) validator for the keywords docs/mission.schema.json uses
// (tests/core/test_mission.cpp checks the schema against core's parser with it).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace swarm::test {

using nlohmann::json;

// No validator library is installed; MissionSchema.UsesOnlyKeywordsTheTestValidatorImplements
// fails if the schema uses another keyword, so nothing is silently ignored.
class MiniSchema {
 public:
  explicit MiniSchema(json root) : root_(std::move(root)) {}

  /// Empty when `x` is valid, else "<instance path>: <failed keyword>".
  [[nodiscard]] std::string Validate(const json& x) const {
    std::string err;
    Check(root_, x, "", err);
    return err;
  }

  static const std::set<std::string>& Keywords() {
    static const std::set<std::string> k = {"$schema",
                                            "$id",
                                            "$defs",
                                            "$comment",
                                            "title",
                                            "description",
                                            "default",  // annotations
                                            "$ref",
                                            "type",
                                            "enum",
                                            "const",
                                            "properties",
                                            "additionalProperties",
                                            "required",
                                            "items",
                                            "minItems",
                                            "maxItems",
                                            "uniqueItems",
                                            "minimum",
                                            "maximum",
                                            "exclusiveMinimum",
                                            "exclusiveMaximum",
                                            "minLength",
                                            "maxLength",
                                            "pattern",
                                            "oneOf",
                                            "anyOf",
                                            "allOf",
                                            "not"};
    return k;
  }

 private:
  static bool TypeIs(const std::string& t, const json& x) {
    if (t == "object") return x.is_object();
    if (t == "array") return x.is_array();
    if (t == "string") return x.is_string();
    if (t == "boolean") return x.is_boolean();
    if (t == "null") return x.is_null();
    if (t == "number") return x.is_number();
    if (t == "integer") {
      return x.is_number_integer() || (x.is_number_float() && std::floor(x.get<double>()) == x.get<double>());
    }
    return false;
  }

  const json& Resolve(const std::string& ref) const {
    const std::string prefix = "#/$defs/";
    if (ref.rfind(prefix, 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
    return root_.at("$defs").at(ref.substr(prefix.size()));
  }

  bool Check(const json& s, const json& x, const std::string& path, std::string& err) const {
    auto fail = [&](const std::string& kw) {
      if (err.empty()) err = (path.empty() ? "(root)" : path) + ": " + kw;
      return false;
    };
    if (s.is_boolean()) return s.get<bool>() || fail("false schema");
    for (auto it = s.begin(); it != s.end(); ++it) {
      const std::string& k = it.key();
      const json& v = it.value();
      if (k == "$ref") {
        if (!Check(Resolve(v.get<std::string>()), x, path, err)) return false;
      } else if (k == "type") {
        bool ok = false;
        if (v.is_string()) ok = TypeIs(v.get<std::string>(), x);
        for (const auto& t : v.is_array() ? v : json::array()) ok = ok || TypeIs(t, x);
        if (!ok) return fail("type");
      } else if (k == "enum") {
        if (std::find(v.begin(), v.end(), x) == v.end()) return fail("enum");
      } else if (k == "const") {
        if (x != v) return fail("const");
      } else if (k == "properties" && x.is_object()) {
        for (auto p = v.begin(); p != v.end(); ++p) {
          if (x.contains(p.key()) && !Check(p.value(), x.at(p.key()), path + "/" + p.key(), err)) {
            return false;
          }
        }
      } else if (k == "additionalProperties" && x.is_object()) {
        const json props = s.value("properties", json::object());
        for (auto p = x.begin(); p != x.end(); ++p) {
          if (!props.contains(p.key()) && !Check(v, p.value(), path + "/" + p.key(), err)) {
            return false;
          }
        }
      } else if (k == "required" && x.is_object()) {
        for (const auto& r : v) {
          if (!x.contains(r.get<std::string>())) return fail("required " + r.get<std::string>());
        }
      } else if (k == "items" && x.is_array()) {
        for (std::size_t i = 0; i < x.size(); ++i) {
          if (!Check(v, x[i], path + "/" + std::to_string(i), err)) return false;
        }
      } else if (k == "minItems" && x.is_array()) {
        if (x.size() < v.get<std::size_t>()) return fail("minItems");
      } else if (k == "maxItems" && x.is_array()) {
        if (x.size() > v.get<std::size_t>()) return fail("maxItems");
      } else if (k == "uniqueItems" && x.is_array() && v.get<bool>()) {
        for (std::size_t i = 0; i < x.size(); ++i) {
          for (std::size_t j = 0; j < i; ++j) {
            if (x[i] == x[j]) return fail("uniqueItems");
          }
        }
      } else if (x.is_number() &&
                 (k == "minimum" || k == "maximum" || k == "exclusiveMinimum" || k == "exclusiveMaximum")) {
        const double a = x.get<double>();
        const double b = v.get<double>();
        const bool ok = k == "minimum" ? a >= b : k == "maximum" ? a <= b : k == "exclusiveMinimum" ? a > b : a < b;
        if (!ok) return fail(k);
      } else if ((k == "minLength" || k == "maxLength") && x.is_string()) {
        const auto& str = x.get_ref<const std::string&>();
        const auto cps = static_cast<std::size_t>(std::count_if(
            str.begin(), str.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
        if (k == "minLength" ? cps < v.get<std::size_t>() : cps > v.get<std::size_t>()) return fail(k);
      } else if (k == "pattern" && x.is_string()) {
        if (!std::regex_search(x.get<std::string>(), std::regex(v.get<std::string>()))) {
          return fail("pattern");
        }
      } else if (k == "oneOf" || k == "anyOf" || k == "allOf") {
        std::size_t n = 0;
        for (const auto& sub : v) {
          std::string scratch;
          if (Check(sub, x, path, scratch)) ++n;
        }
        const bool ok = k == "oneOf" ? n == 1 : k == "anyOf" ? n >= 1 : n == v.size();
        if (!ok) return fail(k + " (" + std::to_string(n) + " matched)");
      } else if (k == "not") {
        std::string scratch;
        if (Check(v, x, path, scratch)) return fail("not");
      } else if (Keywords().count(k) == 0) {
        return fail("unsupported keyword " + k);
      }
    }
    return true;
  }

  json root_;
};

}  // namespace swarm::test
