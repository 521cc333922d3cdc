// Private to core/src: reading mission JSON with errors that name the JSON path and the rule
// broken (MissionError): the message helpers, the typed readers, and Obj, an object whose keys
// are checked.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>

#include "mission_format.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core::mission_detail {

using nlohmann::json;

// ---- messages ----------------------------------------------------------------------------------

// Four significant digits, for computed quantities in messages.
std::string Approx(double x);

std::string Quote(std::string_view s);

[[noreturn]] void Fail(const std::string& path, const char* rule, const std::string& detail);

// JSON pointer (RFC 6901) of a member / element.
std::string Child(const std::string& path, std::string_view key);
std::string Child(const std::string& path, std::size_t index);

std::string Short(const json& v);

// "a string ("abc")", "an array of 4 elements", ...
std::string Describe(const json& v);

std::string Join(Keys keys);

// Shortest text that reads back as x; integral values without ".0".
std::string Num(double x);

// ---- typed readers
// -------------------------------------------------------------------------------

struct Range {
  double lo;
  double hi;
  bool lo_open = false;
  bool hi_open = false;
  [[nodiscard]] bool Contains(double x) const { return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi); }
  [[nodiscard]] std::string Text() const {
    return std::string(lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) + (hi_open ? ")" : "]");
  }
};

inline constexpr Range kCoordRange{-kMaxCoordinate_m, kMaxCoordinate_m};

double ReadNumber(const json& v, const std::string& path, const Range& r);

// Integers: JSON integers, or floats with an integral value (2.0), as JSON Schema's "integer".
std::int64_t ReadInteger(const json& v, const std::string& path, std::int64_t lo, std::int64_t hi);

std::uint64_t ReadSeed(const json& v, const std::string& path);

int ReadId(const json& v, const std::string& path);

const std::string& ReadString(const json& v, const std::string& path);

// An array of exactly 3 coordinates, each in kCoordRange.
Vec3 ReadVec3(const json& v, const std::string& path, const Range& r);

template <typename E, std::size_t N>
E ReadEnum(const json& v, const std::string& path, const EnumName<E> (&table)[N]) {
  std::string allowed;
  for (std::size_t i = 0; i < N; ++i) allowed += (i > 0 ? ", " : "") + Quote(table[i].name);
  if (!v.is_string()) {
    Fail(path, "wrong_type", "expected one of " + allowed + ", found " + Describe(v));
  }
  const auto& s = v.get_ref<const std::string&>();
  for (const auto& e : table) {
    if (e.name == s) return e.value;
  }
  Fail(path, "unknown_value", "unknown value " + Short(v) + "; allowed: " + allowed);
}

// An object whose keys are checked against `allowed` on construction.
class Obj {
 public:
  Obj(const json& j, std::string path, Keys allowed, std::string_view what) : j_(j), path_(std::move(path)) {
    if (!j.is_object()) {
      Fail(path_, "wrong_type", "expected " + std::string(what) + " (an object), found " + Describe(j));
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end()) {
        Fail(Child(path_, it.key()), "unknown_key",
             "unknown key " + Quote(it.key()) + " in " + std::string(what) + "; allowed keys: " + Join(allowed));
      }
    }
  }

  [[nodiscard]] const json* Get(std::string_view key) const {
    const auto it = j_.find(std::string(key));
    return it == j_.end() ? nullptr : &*it;
  }
  [[nodiscard]] bool Has(std::string_view key) const { return Get(key) != nullptr; }
  [[nodiscard]] std::string PathOf(std::string_view key) const { return Child(path_, key); }
  [[nodiscard]] const std::string& path() const { return path_; }

  const json& Require(std::string_view key, const std::string& what) const {
    const json* v = Get(key);
    if (v == nullptr) {
      Fail(PathOf(key), "missing", "required key " + Quote(key) + " (" + what + ") is missing");
    }
    return *v;
  }

  void Number(std::string_view key, double& out, const Range& r) const {
    if (const json* v = Get(key)) out = ReadNumber(*v, PathOf(key), r);
  }
  void Vector3(std::string_view key, Vec3& out, const Range& r = kCoordRange) const {
    if (const json* v = Get(key)) out = ReadVec3(*v, PathOf(key), r);
  }
  void Seed(std::string_view key, std::uint64_t& out) const {
    if (const json* v = Get(key)) out = ReadSeed(*v, PathOf(key));
  }
  template <typename E, std::size_t N>
  void Enum(std::string_view key, E& out, const EnumName<E> (&table)[N]) const {
    if (const json* v = Get(key)) out = ReadEnum(*v, PathOf(key), table);
  }

 private:
  const json& j_;
  std::string path_;
};

}  // namespace swarm::core::mission_detail
