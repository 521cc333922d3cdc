// Mission revisions (mission_revision.hpp): a formation change request becomes one more event of
// the running mission's effective document, validated by ParseMission.
#include "swarm/core/mission_revision.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mission_json_reader.hpp"

namespace swarm::core {

namespace {

using mission_detail::Approx;
using mission_detail::Num;
using nlohmann::json;

constexpr std::string_view kRequestKeys[] = {"formation", "transition_s", "assign", "at_s"};

[[noreturn]] void Reject(const std::string& path, const char* rule, const std::string& detail) {
  throw MissionError(path, rule, "formation change " + (path.empty() ? std::string("(root)") : path) + ": " + detail);
}

[[noreturn]] void Conflict(const std::string& path, const char* rule, const std::string& detail) {
  throw RevisionConflict(path, rule,
                         "formation change " + (path.empty() ? std::string("(root)") : path) + ": " + detail);
}

// A MissionError of the revised document, with its path and message relative to the request.
[[noreturn]] void Rethrow(const MissionError& e, const std::string& event_path) {
  std::string path = e.path();
  if (path.compare(0, event_path.size(), event_path) == 0 &&
      (path.size() == event_path.size() || path[event_path.size()] == '/')) {
    path = path.substr(event_path.size());
  } else {
    path.clear();  // a rule of the mission as a whole (cannot happen for a parsed mission)
  }
  std::string detail = e.what();
  const std::string prefix = "mission " + (e.path().empty() ? std::string("(root)") : e.path()) + ": ";
  if (detail.compare(0, prefix.size(), prefix) == 0) detail = detail.substr(prefix.size());
  Reject(path, e.rule().c_str(), detail);
}

}  // namespace

Mission ReviseFormation(const Mission& running, const json& request, double now_s) {
  if (!request.is_object()) {
    Reject("", "wrong_type",
           "expected an object {\"formation\": ..., \"transition_s\", \"assign\", \"at_s\"}, found " +
               mission_detail::Describe(request));
  }
  for (auto it = request.begin(); it != request.end(); ++it) {
    bool known = false;
    for (std::string_view k : kRequestKeys) known = known || k == it.key();
    if (!known) {
      Reject(mission_detail::Child("", it.key()), "unknown_key",
             "unknown key " + mission_detail::Quote(it.key()) +
                 "; allowed keys: \"formation\", \"transition_s\", \"assign\", \"at_s\"");
    }
  }
  if (!request.contains("formation")) {
    Reject("/formation", "missing",
           "required key \"formation\" (the new formation: \"slots\" or \"preset\") is missing");
  }
  if (running.slots.empty()) Conflict("", "no_followers", "the mission has no followers to re-arrange");
  const double earliest =
      running.events.empty() ? 0.0 : running.events.back().at_s + running.events.back().transition_s;
  const auto at_it = request.find("at_s");
  if (at_it != request.end() && (!at_it->is_number() || !std::isfinite(at_it->get<double>()))) {
    Reject("/at_s", "wrong_type", "expected a number (mission time in s), found " + mission_detail::Describe(*at_it));
  }
  const double at_s = at_it != request.end() ? at_it->get<double>() : std::ceil((now_s + 1.0) * 1000.0) / 1000.0;
  // The effective mission with the change as one more event at `t`.
  const auto with_event = [&](double t) {
    json doc = ToJson(running);
    json event = {{"at_s", t}, {"formation", request.at("formation")}};
    for (const char* key : {"transition_s", "assign"}) {
      if (const auto it = request.find(key); it != request.end()) event[key] = *it;
    }
    doc["events"].push_back(std::move(event));
    return doc;
  };
  const std::string event_path = "/events/" + std::to_string(running.events.size());
  // Bad input is named first (422), whatever the timing: the change is validated as if it
  // started at the first time it could.
  if (const double probe_s = std::max(at_s, earliest); probe_s < running.duration_s) {
    try {
      (void)ParseMission(with_event(probe_s));
    } catch (const MissionError& e) {
      Rethrow(e, event_path);
    }
  }
  if (at_it != request.end()) {
    if (at_s <= now_s) {
      Conflict("/at_s", "too_late",
               "at_s = " + Num(at_s) + " s is not later than the mission time now (" + Approx(now_s) + " s)");
    }
    if (at_s < earliest) {
      Conflict("/at_s", "transition_in_progress",
               "at_s = " + Num(at_s) + " s is before the previous formation change ends (at " + Num(earliest) + " s)");
    }
  } else if (at_s < earliest) {
    Conflict("/at_s", "transition_in_progress",
             "a formation change is in transition until t = " + Num(earliest) + " s (now " + Approx(now_s) +
                 " s); change again from then on, or give an at_s >= " + Num(earliest));
  }
  if (at_s >= running.duration_s) {
    Conflict("/at_s", "mission_ending",
             "the change would start at " + Num(at_s) +
                 " s, not before the end of the mission (duration_s = " + Num(running.duration_s) + " s)");
  }
  try {
    return ParseMission(with_event(at_s));
  } catch (const MissionError& e) {
    Rethrow(e, event_path);
  }
}

bool IsRevisionOf(const Mission& next, const Mission& current) {
  if (next.events.size() < current.events.size()) return false;
  Mission prefix = next;
  prefix.events.resize(current.events.size());
  return prefix == current;
}

}  // namespace swarm::core
