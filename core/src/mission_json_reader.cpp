// The message helpers and typed readers of mission JSON (mission_json_reader.hpp).
#include "mission_json_reader.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "swarm/core/mission.hpp"

namespace swarm::core::mission_detail {

// ---- messages ----------------------------------------------------------------------------------

// Four significant digits, for computed quantities in messages.
std::string Approx(double x) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.4g", x);
  return buf.data();
}

std::string Quote(std::string_view s) { return "\"" + std::string(s) + "\""; }

namespace {

std::string Where(const std::string& path) { return path.empty() ? "(root)" : path; }

}  // namespace

[[noreturn]] void Fail(const std::string& path, const char* rule, const std::string& detail) {
  throw MissionError(path, rule, "mission " + Where(path) + ": " + detail);
}

// JSON pointer (RFC 6901) of a member / element.
std::string Child(const std::string& path, std::string_view key) {
  std::string out = path + "/";
  for (char ch : key) {
    if (ch == '~') {
      out += "~0";
    } else if (ch == '/') {
      out += "~1";
    } else {
      out += ch;
    }
  }
  return out;
}
std::string Child(const std::string& path, std::size_t index) { return path + "/" + std::to_string(index); }

std::string Short(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

// "a string ("abc")", "an array of 4 elements", ...
std::string Describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array of " + std::to_string(v.size()) + " element" + (v.size() == 1 ? "" : "s");
    case json::value_t::string:
      return "a string (" + Short(v) + ")";
    case json::value_t::boolean:
      return "a boolean (" + Short(v) + ")";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number (" + Short(v) + ")";
    case json::value_t::binary:
    case json::value_t::discarded:
      break;
  }
  return "an unsupported value";
}

std::string Join(Keys keys) {
  std::string out;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (i > 0) out += ", ";
    out += Quote(keys[i]);
  }
  return out;
}

// Shortest text that reads back as x; integral values without ".0".
std::string Num(double x) {
  if (std::isfinite(x) && x == std::floor(x) && std::abs(x) < 1e15) {
    return std::to_string(static_cast<long long>(x));
  }
  return json(x).dump();
}

// ---- typed readers
// -------------------------------------------------------------------------------

double ReadNumber(const json& v, const std::string& path, const Range& r) {
  if (!v.is_number()) Fail(path, "wrong_type", "expected a number, found " + Describe(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected a finite number, found " + Num(x));
  if (!r.Contains(x)) {
    Fail(path, "out_of_range", "expected a number in " + r.Text() + ", found " + Short(v));
  }
  return x;
}

// Integers: JSON integers, or floats with an integral value (2.0), as JSON Schema's "integer".
std::int64_t ReadInteger(const json& v, const std::string& path, std::int64_t lo, std::int64_t hi) {
  const std::string want = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v.is_number()) Fail(path, "wrong_type", "expected " + want + ", found " + Describe(v));
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    // JSON text gives non-negative integers as unsigned: check the lower bound here too.
    if (u > static_cast<std::uint64_t>(hi) || (lo > 0 && u < static_cast<std::uint64_t>(lo))) {
      Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    }
    return static_cast<std::int64_t>(u);
  }
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if (i < lo || i > hi) Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    return i;
  }
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected " + want + ", found " + Num(x));
  if (x != std::floor(x)) Fail(path, "wrong_type", "expected " + want + ", found " + Short(v));
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
    Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
  }
  return static_cast<std::int64_t>(x);
}

std::uint64_t ReadSeed(const json& v, const std::string& path) {
  const std::string want = "an integer in [0, 18446744073709551615]";
  if (!v.is_number()) Fail(path, "wrong_type", "expected " + want + ", found " + Describe(v));
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if (i < 0) Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    return static_cast<std::uint64_t>(i);
  }
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected " + want + ", found " + Num(x));
  if (x != std::floor(x)) Fail(path, "wrong_type", "expected " + want + ", found " + Short(v));
  // Floats are exact integers only up to 2^53.
  if (x < 0.0 || x > 9007199254740992.0) {
    Fail(path, "out_of_range",
         "expected " + want + " (above 2^53 write it as an integer, not a float), found " + Short(v));
  }
  return static_cast<std::uint64_t>(x);
}

int ReadId(const json& v, const std::string& path) { return static_cast<int>(ReadInteger(v, path, 0, kMaxId)); }

const std::string& ReadString(const json& v, const std::string& path) {
  if (!v.is_string()) Fail(path, "wrong_type", "expected a string, found " + Describe(v));
  return v.get_ref<const std::string&>();
}

// An array of exactly 3 coordinates, each in kCoordRange.
Vec3 ReadVec3(const json& v, const std::string& path, const Range& r) {
  if (!v.is_array() || v.size() != 3) {
    Fail(path, "wrong_type", "expected an array of 3 numbers, found " + Describe(v));
  }
  Vec3 out;
  for (std::size_t i = 0; i < 3; ++i) {
    out[static_cast<Eigen::Index>(i)] = ReadNumber(v[i], Child(path, i), r);
  }
  return out;
}

}  // namespace swarm::core::mission_detail
