// The mission's "safety" and "events" sections (mission_events.hpp): each event's formation is
// parsed like the mission's own (ParseFormation), its followers assigned and its transition
// checked by PlanFormationChange (formation_change.hpp).
#include "mission_events.hpp"

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mission_format.hpp"
#include "mission_json_reader.hpp"
#include "mission_sections.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/safety_filter.hpp"

namespace swarm::core::mission_detail {

namespace {

// The new slots apart from each other and from the leader (as CheckGeometry for /formation).
void CheckSlotSpacing(const std::vector<SlotSpec>& slots, const SlotSpacing& spacing, const std::string& path) {
  auto off3 = [&](const SlotSpec& s) { return spacing.Point(s.offset_m, s.dz_m); };
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const double d0 = off3(slots[i]).norm();
    if (d0 < spacing.min_m) {
      Fail(path, "slots_too_close",
           "the slot of agent " + std::to_string(slots[i].id) + " is " + Approx(d0) + " m from the leader; " +
               spacing.Rule());
    }
    for (std::size_t k = 0; k < i; ++k) {
      const double d = (off3(slots[i]) - off3(slots[k])).norm();
      if (d < spacing.min_m) {
        Fail(path, "slots_too_close",
             "the slots of agents " + std::to_string(slots[k].id) + " and " + std::to_string(slots[i].id) + " are " +
                 Approx(d) + " m apart; " + spacing.Rule());
      }
    }
  }
}

FormationEvent ParseEvent(const json& j, const std::string& path, const Mission& m,
                          const std::vector<SlotSpec>& current, double earliest_s,
                          std::vector<MissionWarning>& warnings) {
  const Obj o(j, path, kEventKeys, "an event");
  FormationEvent e;
  e.at_s = ReadNumber(o.Require("at_s", "mission time of the change in s"), o.PathOf("at_s"),
                      {0.0, m.duration_s, false, true});
  if (e.at_s < earliest_s) {
    Fail(o.PathOf("at_s"), "out_of_range",
         "events must be in time order and start after the previous transition ends (at " + Num(earliest_s) +
             " s); found " + Num(e.at_s));
  }
  o.Enum("assign", e.assign, kFormationAssignNames);
  std::optional<double> transition;
  if (const json* t = o.Get("transition_s"))
    transition = ReadNumber(*t, o.PathOf("transition_s"), {0.0, kMaxDuration_s});

  const json& fj = o.Require("formation", "the new formation: \"slots\" or \"preset\"");
  const std::string fpath = o.PathOf("formation");
  if (fj.is_object()) {
    for (const char* key : {"law", "frame", "gains"}) {
      if (fj.contains(key)) {
        Fail(Child(fpath, key), "unknown_key",
             "\"" + std::string(key) + "\" is set for the whole mission at /formation/" + key + ", not per event");
      }
    }
  }
  Mission scratch = m;  // ParseFormation writes law, frame and gains, which events do not carry
  FormationResult fr = ParseFormation(fj, fpath, m.leader_id, scratch);
  for (SlotSpec& s : fr.slots) s.start_m.reset();
  if (fr.slots.size() != current.size()) {
    Fail(fpath, "followers_mismatch",
         "the new formation has " + std::to_string(fr.slots.size()) + " slots for the " +
             std::to_string(current.size()) + " followers of the mission; an event re-arranges the same followers");
  }
  for (const SlotSpec& s : fr.slots) {
    bool known = false;
    for (const SlotSpec& c : current) known = known || c.id == s.id;
    if (!known && e.assign == FormationAssign::kIds) {
      Fail(fpath, "followers_mismatch",
           "agent " + std::to_string(s.id) + " is not a follower of the mission (\"assign\": \"ids\")");
    }
  }
  const double min_sep = m.safety.min_separation_m;
  CheckSlotSpacing(fr.slots, SlotSpacingOf(m.safety), fpath);

  std::vector<SlotSpec> next = fr.slots;
  if (e.assign == FormationAssign::kOptimal) {
    for (std::size_t i = 0; i < next.size(); ++i) next[i].id = current[i].id;  // ids are assigned below
  }
  FormationChangePlan plan;
  try {
    plan = PlanFormationChange(current, next, transition, e.assign, min_sep, m.leader_id);
  } catch (const std::invalid_argument& ex) {
    Fail(fpath, "followers_mismatch", ex.what());
  }
  e.slots = plan.slots;
  e.transition_s = plan.transition_s;
  if (e.at_s + e.transition_s > m.duration_s) {
    Fail(transition ? o.PathOf("transition_s") : path, "out_of_range",
         "the transition ends at " + Approx(e.at_s + e.transition_s) + " s, after duration_s = " + Num(m.duration_s) +
             " s" + (transition ? "" : " (transition_s defaults to " + Approx(e.transition_s) + " s)"));
  }
  if (plan.conflict) {
    const TransitionConflict& c = *plan.conflict;
    const std::string what = "agents " + std::to_string(c.id_a) + " and " + std::to_string(c.id_b) +
                             " would come within " + Approx(c.distance_m) +
                             " m of each other at t = " + Approx(e.at_s + c.t_s) + " s on straight paths";
    if (m.safety.avoidance.enabled) {
      // Flown: the agents' safety filter keeps them apart (MATH.md §11).
      warnings.push_back({path, "transition_conflict",
                          what + "; the safety filter keeps them at least min_separation_m = " + Num(min_sep) +
                              " m apart (/safety/avoidance)"});
    } else {
      Fail(path, "transition_conflict",
           what + "; allowed: at least min_separation_m = " + Num(min_sep) +
               " m (/safety/min_separation_m); use \"assign\": \"optimal\", other slots, or "
               "\"safety\": {\"avoidance\": {\"enabled\": true}}");
    }
  }
  return e;
}

}  // namespace

void ParseSafety(const Obj& top, Mission& m) {
  const json* s = top.Get("safety");
  if (s == nullptr) return;
  const Obj so(*s, "/safety", kSafetyKeys, "the safety settings");
  so.Number("min_separation_m", m.safety.min_separation_m, {0.0, 100.0, true, false});
  if (const json* a = so.Get("avoidance")) {
    const Obj ao(*a, so.PathOf("avoidance"), kAvoidanceKeys, "the avoidance settings");
    AvoidanceSpec& av = m.safety.avoidance;
    if (const json* en = ao.Get("enabled")) {
      if (!en->is_boolean()) Fail(ao.PathOf("enabled"), "wrong_type", "expected true or false, found " + Describe(*en));
      av.enabled = en->get<bool>();
    }
    ao.Number("radius_m", av.radius_m, {0.0, 100.0, true, false});
    if (const json* n = ao.Get("max_neighbors")) {
      av.max_neighbors = static_cast<int>(ReadInteger(*n, ao.PathOf("max_neighbors"), 1, SafetyFilter::kMaxNeighbors));
    }
    const double keep_out = m.safety.min_separation_m + SafetyFilterParams{}.margin_m;
    if (av.radius_m <= keep_out) {
      Fail(ao.PathOf("radius_m"), "out_of_range",
           "radius_m = " + Num(av.radius_m) + " m must be above the keep-out distance " + Num(keep_out) +
               " m (min_separation_m plus the safety filter's margin)");
    }
  }
  if (const json* g = so.Get("geofence")) {
    const Obj go(*g, so.PathOf("geofence"), kGeofenceKeys, "the geofence");
    GeofenceSpec& f = m.safety.geofence;
    f.enabled = true;
    f.min_m =
        ReadVec3(go.Require("min_m", "the fence's lowest corner [x, y, z] in m"), go.PathOf("min_m"), kCoordRange);
    f.max_m =
        ReadVec3(go.Require("max_m", "the fence's highest corner [x, y, z] in m"), go.PathOf("max_m"), kCoordRange);
    const double room = 2.0 * Geofence{}.margin_m + m.safety.min_separation_m;
    for (int i = 0; i < 3; ++i) {
      if (!(f.max_m[i] - f.min_m[i] >= room)) {
        Fail(go.PathOf("max_m"), "out_of_range",
             "the geofence is " + Approx(f.max_m[i] - f.min_m[i]) + " m wide along " + std::string(1, "xyz"[i]) +
                 "; it must be at least " + Num(room) + " m (its margins on both sides and min_separation_m)");
      }
    }
  }
}

void ParseEvents(const Obj& top, Mission& m) {
  const json* ev = top.Get("events");
  if (ev == nullptr) return;
  const std::string path = "/events";
  if (!ev->is_array()) Fail(path, "wrong_type", "expected an array of events, found " + Describe(*ev));
  if (ev->size() > static_cast<std::size_t>(kMaxEvents)) {
    Fail(path, "out_of_range",
         "expected at most " + std::to_string(kMaxEvents) + " events, found " + std::to_string(ev->size()));
  }
  if (!ev->empty() && m.slots.empty()) Fail(path, "out_of_range", "events need a formation with followers");
  std::vector<SlotSpec> current = m.slots;
  for (SlotSpec& s : current) s.start_m.reset();
  double earliest = 0.0;
  for (std::size_t i = 0; i < ev->size(); ++i) {
    FormationEvent e = ParseEvent((*ev)[i], Child(path, i), m, current, earliest, m.warnings);
    earliest = e.at_s + e.transition_s;
    current = e.slots;
    m.events.push_back(std::move(e));
  }
}

}  // namespace swarm::core::mission_detail
