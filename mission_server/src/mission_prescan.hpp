// Private to mission_server/src: the linear pre-scan of a submitted mission's JSON, run
// before core's parser (MissionService::Submit, mission_requests.cpp).
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/server/api_error.hpp"

namespace swarm::server::service_detail {

using nlohmann::json;

/// core::ParseMissionText's cost grew with the square of an array's length (10^6 slots
/// would have taken many minutes; core is linear and applies the same limits since), so a
/// linear SAX pass first refuses what core would refuse anyway: arrays longer than any the
/// format allows (10000 waypoints) and documents with more JSON values than any valid
/// mission has. Syntax errors are left to core's messages.
class MissionPreScan {
 public:
  static constexpr std::size_t kMaxArray = static_cast<std::size_t>(core::kMaxWaypoints);
  static constexpr std::size_t kMaxValues = 200000;
  static constexpr std::size_t kMaxDepth = 64;  // core's nesting limit

  static void Check(std::string_view text) {
    MissionPreScan h;
    json::sax_parse(text.begin(), text.end(), &h, json::input_format_t::json, true, false);
    if (!h.error_rule_.empty()) throw ApiError(400, h.error_rule_, h.error_message_, h.error_path_);
  }

  // nlohmann SAX interface.
  bool null() { return Value(); }
  bool boolean(bool) { return Value(); }
  bool number_integer(json::number_integer_t) { return Value(); }
  bool number_unsigned(json::number_unsigned_t) { return Value(); }
  bool number_float(json::number_float_t, const json::string_t&) { return Value(); }
  bool string(json::string_t&) { return Value(); }
  bool binary(json::binary_t&) { return Value(); }
  bool start_object(std::size_t) {
    if (!Value() || TooDeep()) return false;
    stack_.push_back({false, 0, Pointer()});
    return true;
  }
  bool key(json::string_t& k) {
    key_ = k;
    return true;
  }
  bool end_object() {
    stack_.pop_back();
    return true;
  }
  bool start_array(std::size_t) {
    if (!Value() || TooDeep()) return false;
    stack_.push_back({true, 0, Pointer()});
    return true;
  }
  bool end_array() {
    stack_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const json::exception&) { return false; }

 private:
  struct Level {
    bool array;
    std::size_t count;
    std::string path;
  };

  std::string Pointer() const {
    if (stack_.empty()) return "";
    const Level& top = stack_.back();
    if (top.array) return top.path + "/" + std::to_string(top.count - 1);
    std::string k;
    for (const char c : key_) {
      if (c == '~') {
        k += "~0";
      } else if (c == '/') {
        k += "~1";
      } else {
        k += c;
      }
    }
    return top.path + "/" + k;
  }

  bool Value() {
    if (++values_ > kMaxValues) {
      return Fail("too_large", "", "mission (root): more than " + std::to_string(kMaxValues) +
                                       " JSON values; no valid mission has that many");
    }
    if (!stack_.empty() && stack_.back().array && ++stack_.back().count > kMaxArray) {
      const std::string& p = stack_.back().path;
      if (p == "/formation/slots" || p == "/formation/follower_ids") {
        return Fail("too_many_agents", p,
                    "mission " + p + ": more than " + std::to_string(kMaxArray) + " entries; at most " +
                        std::to_string(core::kMaxAgents) + " agents in total");
      }
      if (p == "/trajectory/waypoints") {
        return Fail("out_of_range", p,
                    "mission " + p + ": more than " + std::to_string(kMaxArray) + " waypoints (at most " +
                        std::to_string(core::kMaxWaypoints) + ")");
      }
      return Fail("too_large", p,
                  "mission " + (p.empty() ? std::string("(root)") : p) + ": an array of more than " +
                      std::to_string(kMaxArray) + " elements; no key of the format takes one");
    }
    return true;
  }

  // Each level keeps its JSON pointer, so a deep document cost O(depth^2) here: 10^4 '['
  // took 2 s, 1.1 MB of them 5.5 GB of RAM (found by swarm_http_fuzz). Core refuses nesting
  // deeper than 64 levels with its own message; stop there and leave it to core.
  bool TooDeep() const { return stack_.size() >= kMaxDepth; }

  bool Fail(std::string rule, std::string path, std::string message) {
    error_rule_ = std::move(rule);
    error_path_ = std::move(path);
    error_message_ = std::move(message);
    return false;
  }

  std::vector<Level> stack_;
  std::string key_;
  std::size_t values_ = 0;
  std::string error_rule_, error_path_, error_message_;
};

}  // namespace swarm::server::service_detail
