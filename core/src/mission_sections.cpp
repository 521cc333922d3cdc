// The parsers of the mission's trajectory and formation sections (presets included) and the
// geometry checks (mission_sections.hpp).
#include "mission_sections.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mission_format.hpp"
#include "mission_json_reader.hpp"
#include "swarm/core/formation_presets.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/safety_filter.hpp"
#include "swarm/core/spatial_hash.hpp"

namespace swarm::core::mission_detail {

// ---- sections
// -------------------------------------------------------------------------------------

namespace {

void ParseWaypoints(const Obj& o, TrajectorySpec& spec) {
  const json& arr = o.Require("waypoints", "an array of {\"t_s\", \"p_m\"}");
  const std::string path = o.PathOf("waypoints");
  if (!arr.is_array()) {
    Fail(path, "wrong_type", "expected an array of waypoints, found " + Describe(arr));
  }
  // Sizes first, before any element is looked at.
  if (arr.size() < 2 || arr.size() > static_cast<std::size_t>(kMaxWaypoints)) {
    Fail(path, "out_of_range",
         "expected 2 to " + std::to_string(kMaxWaypoints) + " waypoints, found " + std::to_string(arr.size()));
  }
  spec.waypoints.reserve(arr.size());
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const Obj w(arr[i], Child(path, i), kWaypointKeys, "a waypoint");
    Waypoint wp;
    wp.t_s = ReadNumber(w.Require("t_s", "time in s"), w.PathOf("t_s"), {0.0, kMaxDuration_s});
    wp.p_m = ReadVec3(w.Require("p_m", "position [x, y, z] in m"), w.PathOf("p_m"), kCoordRange);
    if (i > 0 && !(wp.t_s >= spec.waypoints.back().t_s + kMinWaypointGap_s)) {
      Fail(w.PathOf("t_s"), "out_of_range",
           "waypoint times must increase strictly, by at least " + Num(kMinWaypointGap_s) + " s; found " + Num(wp.t_s) +
               " after " + Num(spec.waypoints.back().t_s));
    }
    spec.waypoints.push_back(wp);
  }
}

// Largest |coordinate| the reference reaches on [0, T] (bounds, not exact for the periodic
// terms), so an absurd path is rejected at load time.
double TrajectoryExtent(const TrajectorySpec& s, double T) {
  const Vec3& c = s.center_m;
  const double r = s.radius_m;
  switch (s.type) {
    case TrajectoryType::kSpiral:
      return std::max(
          {std::abs(c.x()) + r, std::abs(c.y()) + r, std::abs(c.z()), std::abs(c.z() + s.climb_rate_m_s * T)});
    case TrajectoryType::kSPath:
      return std::max({std::abs(c.x()), std::abs(c.x() + s.forward_rate_m_s * T), std::abs(c.y()) + r, std::abs(c.z()),
                       std::abs(c.z() + s.climb_rate_m_s * T)});
    case TrajectoryType::kLine:
      return std::max(s.start_m.cwiseAbs().maxCoeff(), (s.start_m + s.velocity_m_s * T).cwiseAbs().maxCoeff());
    case TrajectoryType::kCircle:
    case TrajectoryType::kFigureEight:
      return std::max({std::abs(c.x()) + r, std::abs(c.y()) + r, std::abs(c.z())});
    case TrajectoryType::kHover:
    case TrajectoryType::kWaypoints:
      return 0.0;  // every point was range-checked
  }
  return 0.0;
}

}  // namespace

TrajectorySpec ParseTrajectory(const json& j, const std::string& path, double duration_s) {
  if (!j.is_object()) {
    Fail(path, "wrong_type", "expected the trajectory (an object), found " + Describe(j));
  }
  TrajectorySpec spec;
  const auto type_it = j.find("type");
  if (type_it == j.end()) {
    std::string allowed;
    for (const auto& e : kTrajectoryTypeNames) allowed += (allowed.empty() ? "" : ", ") + Quote(e.name);
    Fail(Child(path, "type"), "missing", "required key \"type\" (the trajectory type) is missing; allowed: " + allowed);
  }
  spec.type = ReadEnum(*type_it, Child(path, "type"), kTrajectoryTypeNames);
  const Obj o(j, path, TrajectoryKeys(spec.type), "a \"" + std::string(ToString(spec.type)) + "\" trajectory");
  const Range radius{0.0, kMaxCoordinate_m};
  const Range speed{-kMaxSpeed_m_s, kMaxSpeed_m_s};
  const Range rate{-kMaxAngularRate_rad_s, kMaxAngularRate_rad_s};
  o.Vector3("center_m", spec.center_m);
  o.Number("radius_m", spec.radius_m, radius);
  o.Number("angular_rate_rad_s", spec.angular_rate_rad_s, rate);
  o.Number("climb_rate_m_s", spec.climb_rate_m_s, speed);
  o.Number("forward_rate_m_s", spec.forward_rate_m_s, speed);
  o.Vector3("start_m", spec.start_m);
  o.Vector3("velocity_m_s", spec.velocity_m_s, speed);
  if (spec.type == TrajectoryType::kWaypoints) ParseWaypoints(o, spec);
  const double extent = TrajectoryExtent(spec, duration_s);
  if (extent > kMaxCoordinate_m) {
    Fail(path, "out_of_range",
         "the path reaches |coordinate| = " + Approx(extent) + " m within duration_s = " + Num(duration_s) +
             " s; allowed: at most " + Num(kMaxCoordinate_m) + " m");
  }
  return spec;
}

namespace {

// Slot ids: unique, never the leader's, and at most kMaxAgents agents in total.
class IdSet {
 public:
  explicit IdSet(int leader_id) : leader_id_(leader_id) {}
  void Add(int id, const std::string& path) {
    if (id == leader_id_) {
      Fail(path, "duplicate_id", "follower id " + std::to_string(id) + " is the leader's id (/leader/id)");
    }
    const auto [it, inserted] = ids_.emplace(id, path);
    if (!inserted) {
      Fail(path, "duplicate_id", "id " + std::to_string(id) + " is already used at " + it->second);
    }
  }

 private:
  int leader_id_;
  std::map<int, std::string> ids_;
};

void CheckAgentCount(std::size_t followers, const std::string& path) {
  if (followers + 1 > static_cast<std::size_t>(kMaxAgents)) {
    Fail(path, "too_many_agents",
         "the leader and " + std::to_string(followers) + " followers exceed " + std::to_string(kMaxAgents) + " agents");
  }
}

SlotSpec ParseSlot(const json& j, const std::string& path, IdSet& ids) {
  const Obj o(j, path, kSlotKeys, "a slot");
  SlotSpec s;
  s.id = ReadId(o.Require("id", "the follower's agent id"), o.PathOf("id"));
  ids.Add(s.id, o.PathOf("id"));
  const bool polar = o.Has("distance_m") || o.Has("angle_rad");
  if (polar && o.Has("offset_m")) {
    Fail(path, "conflicting_keys", "give either \"distance_m\" + \"angle_rad\" or \"offset_m\", not both");
  }
  if (polar) {
    const double d = ReadNumber(o.Require("distance_m", "lambda in m"), o.PathOf("distance_m"),
                                {0.0, kMaxCoordinate_m, true, false});
    const double a = ReadNumber(o.Require("angle_rad", "phi in rad"), o.PathOf("angle_rad"), {-kTwoPi, kTwoPi});
    s.offset_m = Vec2(d * std::cos(a), d * std::sin(a));  // (7.2)
  } else if (const json* off = o.Get("offset_m")) {
    const std::string p = o.PathOf("offset_m");
    if (!off->is_array() || (off->size() != 2 && off->size() != 3)) {
      Fail(p, "wrong_type", "expected an array of 2 or 3 numbers ([x, y] or [x, y, dz]), found " + Describe(*off));
    }
    s.offset_m = Vec2(ReadNumber((*off)[0], Child(p, 0), kCoordRange), ReadNumber((*off)[1], Child(p, 1), kCoordRange));
    if (off->size() == 3) {
      if (o.Has("dz_m")) {
        Fail(path, "conflicting_keys", "the height offset is given twice: as offset_m[2] and as \"dz_m\"");
      }
      s.dz_m = ReadNumber((*off)[2], Child(p, 2), kCoordRange);
    }
  } else {
    Fail(o.PathOf("offset_m"), "missing", "a slot needs \"offset_m\" or \"distance_m\" + \"angle_rad\"");
  }
  o.Number("dz_m", s.dz_m, kCoordRange);
  if (const json* st = o.Get("start_m")) s.start_m = ReadVec3(*st, o.PathOf("start_m"), kCoordRange);
  return s;
}

// Preset geometry, docs/missions.md "Presets". k is 1-based; n followers.
Vec2 PresetOffset(Preset p, int k, int n, double spacing, double angle) {
  const int row = (k + 1) / 2;  // ceil(k / 2)
  switch (p) {
    case Preset::kLine:
      return k * spacing * Vec2(std::cos(angle), std::sin(angle));
    case Preset::kTriangle: {
      const double a = (k % 2 == 1) ? kPi / 3.0 : 2.0 * kPi / 3.0;
      return row * spacing * Vec2(std::cos(a), std::sin(a));
    }
    case Preset::kV: {
      const double side = (k % 2 == 1) ? 1.0 : -1.0;
      return row * spacing * Vec2(-std::cos(angle), side * std::sin(angle));
    }
    case Preset::kRing: {
      const double a = 2.0 * kPi * (k - 1) / n;
      return spacing * Vec2(std::cos(a), std::sin(a));
    }
    case Preset::kGrid:
    case Preset::kRings:
      break;  // whole layouts at once: PresetLayout
  }
  return Vec2::Zero();
}

// The layouts computed for all n followers at once (formation_presets.hpp, O(n)); empty for
// the presets PresetOffset places one by one.
std::vector<Vec2> PresetLayout(Preset p, int n, double spacing, int columns) {
  if (p == Preset::kGrid) return GridOffsets(n, spacing, columns > 0 ? columns : GridDefaultColumns(n));
  if (p == Preset::kRings) return RingsOffsets(n, spacing);
  return {};
}

FormationResult ParsePresetFormation(const Obj& o, Preset preset, int leader_id) {
  if (o.Has("follower_ids") && o.Has("count")) {
    Fail(o.path(), "conflicting_keys", "give either \"follower_ids\" or \"count\", not both");
  }
  double spacing = 2.0;
  o.Number("spacing_m", spacing, {0.0, kMaxCoordinate_m, true, false});
  double angle = preset == Preset::kV ? kPi / 6.0 : kPi / 3.0;
  if (preset == Preset::kLine) o.Number("angle_rad", angle, {-kTwoPi, kTwoPi});
  if (preset == Preset::kV) o.Number("angle_rad", angle, {0.0, kPi / 2.0, true, false});
  int columns = 0;  // grid: 0 = ceil(sqrt(n))
  if (const json* c = o.Get("columns"); c != nullptr && preset == Preset::kGrid) {
    columns = static_cast<int>(ReadInteger(*c, o.PathOf("columns"), 1, kMaxAgents - 1));
  }

  std::vector<int> ids;
  if (const json* f = o.Get("follower_ids")) {
    const std::string p = o.PathOf("follower_ids");
    if (!f->is_array()) Fail(p, "wrong_type", "expected an array of ids, found " + Describe(*f));
    CheckAgentCount(f->size(), p);  // before any element is parsed
    if (f->empty()) Fail(p, "out_of_range", "expected at least 1 follower id, found none");
    IdSet seen(leader_id);
    for (std::size_t i = 0; i < f->size(); ++i) {
      const int id = ReadId((*f)[i], Child(p, i));
      seen.Add(id, Child(p, i));
      ids.push_back(id);
    }
  } else if (const json* c = o.Get("count")) {
    const std::string p = o.PathOf("count");
    // Read as a wide integer so that 10^6 reports too_many_agents, not out_of_range.
    const std::int64_t n = ReadInteger(*c, p, 1, std::numeric_limits<std::int32_t>::max());
    CheckAgentCount(static_cast<std::size_t>(n), p);
    if (leader_id + n > kMaxId) {
      Fail(p, "out_of_range",
           "ids leader_id+1 .. leader_id+count reach " + std::to_string(leader_id + n) + ", above " +
               std::to_string(kMaxId) + "; give \"follower_ids\" instead");
    }
    for (int k = 1; k <= n; ++k) ids.push_back(leader_id + k);
  } else {
    Fail(o.PathOf("count"), "missing", "a preset formation needs \"count\" or \"follower_ids\"");
  }

  FormationResult out;
  const int n = static_cast<int>(ids.size());
  const std::vector<Vec2> layout = PresetLayout(preset, n, spacing, columns);
  for (int k = 1; k <= n; ++k) {
    SlotSpec s;
    s.id = ids[static_cast<std::size_t>(k - 1)];
    s.offset_m = layout.empty() ? PresetOffset(preset, k, n, spacing, angle) : layout[static_cast<std::size_t>(k - 1)];
    if (s.offset_m.cwiseAbs().maxCoeff() > kMaxCoordinate_m) {
      Fail(o.PathOf("spacing_m"), "out_of_range",
           "follower " + std::to_string(k) + " of the preset would sit " + Approx(s.offset_m.norm()) +
               " m from the leader; offsets must stay within " + Num(kMaxCoordinate_m) + " m");
    }
    out.slots.push_back(s);
    out.slot_paths.push_back(o.path());
  }
  return out;
}

}  // namespace

FormationResult ParseFormation(const json& j, const std::string& path, int leader_id, Mission& m) {
  if (!j.is_object()) {
    Fail(path, "wrong_type", "expected the formation (an object), found " + Describe(j));
  }
  if (j.contains("preset") && j.contains("slots")) {
    Fail(path, "conflicting_keys", "give either \"preset\" or \"slots\", not both");
  }
  FormationResult out;
  std::optional<Obj> o;
  if (j.contains("preset")) {
    const Preset preset = ReadEnum(j.at("preset"), Child(path, "preset"), kPresets);
    const bool has_angle = preset == Preset::kLine || preset == Preset::kV;
    const Keys keys = has_angle                 ? Keys(kPresetAngleKeys)
                      : preset == Preset::kGrid ? Keys(kPresetColumnsKeys)
                                                : Keys(kPresetKeys);
    o.emplace(j, path, keys, "a \"" + std::string(NameOf(kPresets, preset)) + "\" preset formation");
    out = ParsePresetFormation(*o, preset, leader_id);
  } else {
    o.emplace(j, path, kFormationSlotsKeys, "the formation");
    const json& arr = o->Require("slots", "an array of slots, or give \"preset\" instead");
    const std::string p = o->PathOf("slots");
    if (!arr.is_array()) Fail(p, "wrong_type", "expected an array of slots, found " + Describe(arr));
    CheckAgentCount(arr.size(), p);  // before any element is parsed
    IdSet ids(leader_id);
    for (std::size_t i = 0; i < arr.size(); ++i) {
      out.slots.push_back(ParseSlot(arr[i], Child(p, i), ids));
      out.slot_paths.push_back(Child(p, i));
    }
  }
  o->Enum("law", m.formation_law, kFormationLawNames);
  o->Enum("frame", m.formation_frame, kFormationFrameNames);
  if (const json* g = o->Get("gains")) {
    const Obj go(*g, o->PathOf("gains"), kFormationGainsKeys, "the formation gains");
    FormationGains& fg = m.formation_gains;
    go.Number("k_f_1_s", fg.k_f_1_s, {0.0, 100.0, true, false});
    go.Number("L_m_s", fg.L_m_s, {0.0, 100.0});
    go.Number("delta_f", fg.delta_f, {0.0, 100.0, true, false});
    go.Number("leader_filter_tau_s", fg.leader_filter_tau_s, {0.0, 100.0, true, false});
  }
  return out;
}

// Slots apart from each other and from the leader; all start points apart. Each check reports
// the pair a double loop over the agents in slot order (the leader first) meets first, found
// with a spatial hash (FirstTooClose) in about linear time.
SlotSpacing SlotSpacingOf(const SafetySpec& s) {
  if (!s.avoidance.enabled) return {s.min_separation_m, 1.0};
  const SafetyFilterParams f{};  // the margin and downwash factor the agents fly with
  return {s.min_separation_m + f.margin_m, 1.0 / f.downwash_e};
}

std::string SlotSpacing::Rule() const {
  if (z_scale == 1.0) return "slots must be at least " + Num(min_m) + " m apart";
  return "with avoidance on, slots must be at least " + Num(min_m) +
         " m apart (min_separation_m plus the safety filter's margin; vertically " + Num(min_m / z_scale) +
         " m, for rotor downwash: docs/MATH.md §11)";
}

void CheckGeometry(Mission& m, const std::vector<std::string>& slot_paths) {
  const SlotSpacing spacing = SlotSpacingOf(m.safety);
  const double min_d = m.safety.min_separation_m;  // start points
  std::vector<Vec3> points;                        // [leader, slot 0, slot 1, ...]
  points.reserve(m.slots.size() + 1);
  points.push_back(Vec3::Zero());  // the leader's own slot
  for (const SlotSpec& s : m.slots) points.push_back(spacing.Point(s.offset_m, s.dz_m));
  if (const auto c = FirstTooClose(points, spacing.min_m)) {
    const std::size_t i = c->i - 1;
    if (c->k == 0) {
      Fail(slot_paths[i], "slots_too_close",
           "the slot of agent " + std::to_string(m.slots[i].id) + " is " + Approx(c->distance_m) +
               " m from the leader; " + spacing.Rule());
    }
    Fail(slot_paths[i], "slots_too_close",
         "the slots of agents " + std::to_string(m.slots[c->k - 1].id) + " and " + std::to_string(m.slots[i].id) +
             " are " + Approx(c->distance_m) + " m apart; " + spacing.Rule());
  }
  // Resolve the start points (the effective mission always carries them).
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    const Vec3 start = m.FollowerStart(m.slots[i]);
    if (start.cwiseAbs().maxCoeff() > kMaxCoordinate_m) {
      Fail(slot_paths[i], "out_of_range",
           "the start point of agent " + std::to_string(m.slots[i].id) +
               " leaves |coordinate| <= " + Num(kMaxCoordinate_m) + " m");
    }
    m.slots[i].start_m = start;
  }
  points.clear();
  points.push_back(m.leader_start_m);
  for (const SlotSpec& s : m.slots) points.push_back(*s.start_m);
  if (const auto c = FirstTooClose(points, min_d)) {
    const std::size_t i = c->i - 1;
    const int other = c->k == 0 ? m.leader_id : m.slots[c->k - 1].id;
    Fail(slot_paths[i], "starts_too_close",
         "agents " + std::to_string(other) + " and " + std::to_string(m.slots[i].id) + " would start " +
             Approx(c->distance_m) + " m apart; start points must be at least " + Num(min_d) +
             " m apart (set \"start_m\")");
  }
  const GeofenceSpec& fence = m.safety.geofence;
  if (!fence.enabled) return;
  auto inside = [&](const Vec3& p) {
    return (p.array() >= fence.min_m.array()).all() && (p.array() <= fence.max_m.array()).all();
  };
  auto text = [](const Vec3& p) { return "(" + Approx(p.x()) + ", " + Approx(p.y()) + ", " + Approx(p.z()) + ")"; };
  const std::string box = text(fence.min_m) + " .. " + text(fence.max_m);
  if (!inside(m.leader_start_m)) {
    Fail("/leader/start_m", "outside_geofence",
         "the leader (agent " + std::to_string(m.leader_id) + ") would start at " + text(m.leader_start_m) +
             ", outside the geofence " + box + " (/safety/geofence)");
  }
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    if (!inside(*m.slots[i].start_m)) {
      Fail(slot_paths[i], "outside_geofence",
           "agent " + std::to_string(m.slots[i].id) + " would start at " + text(*m.slots[i].start_m) +
               ", outside the geofence " + box + " (/safety/geofence)");
    }
  }
}

}  // namespace swarm::core::mission_detail
