// Mission format version 1: the Mission type (enum names, MissionError, start points,
// equality). The rest of the format lives next to this file: mission_parse.cpp (ParseMission),
// mission_sections.cpp (trajectory, formation, geometry), mission_json_reader.cpp (typed JSON
// readers and messages), mission_text_parser.cpp (ParseMissionText), mission_to_json.cpp
// (ToJson), mission_format.cpp (limits, key and enum name tables, MissionKeys).
#include "swarm/core/mission.hpp"

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "mission_format.hpp"

namespace swarm::core {

std::string_view ToString(LeaderLossPolicy p) { return NameOf(kLeaderLossPolicyNames, p); }

std::string_view ToString(FormationLawType f) { return NameOf(kFormationLawNames, f); }

std::string_view ToString(FormationFrame f) { return NameOf(kFormationFrameNames, f); }
std::string_view ToString(FormationAssign a) { return NameOf(kFormationAssignNames, a); }

MissionError::MissionError(std::string path, std::string rule, const std::string& message)
    : std::runtime_error(message), path_(std::move(path)), rule_(std::move(rule)) {}

Vec3 Mission::FollowerStart(const SlotSpec& slot) const {
  if (slot.start_m) return *slot.start_m;
  // MATH.md §8: initial slot (leader start, psi_L = 0) + (-1, -1, 0) m.
  return leader_start_m + Vec3(slot.offset_m.x(), slot.offset_m.y(), slot.dz_m) + Vec3(-1.0, -1.0, 0.0);
}

Vec3 Mission::StartOf(int agent_id) const {
  if (agent_id == leader_id) return leader_start_m;
  if (const SlotSpec* s = SlotOf(agent_id)) return FollowerStart(*s);
  throw std::out_of_range("mission \"" + name + "\" has no agent " + std::to_string(agent_id));
}

std::vector<int> Mission::AgentIds() const {
  std::vector<int> ids;
  ids.reserve(slots.size() + 1);
  ids.push_back(leader_id);
  for (const SlotSpec& s : slots) ids.push_back(s.id);
  return ids;
}

const SlotSpec* Mission::SlotOf(int agent_id) const {
  for (const SlotSpec& s : slots) {
    if (s.id == agent_id) return &s;
  }
  return nullptr;
}

namespace {

bool Same(const TrajectorySpec& a, const TrajectorySpec& b) {
  if (a.type != b.type || a.center_m != b.center_m || a.radius_m != b.radius_m ||
      a.angular_rate_rad_s != b.angular_rate_rad_s || a.climb_rate_m_s != b.climb_rate_m_s ||
      a.forward_rate_m_s != b.forward_rate_m_s || a.start_m != b.start_m || a.velocity_m_s != b.velocity_m_s ||
      a.waypoints.size() != b.waypoints.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.waypoints.size(); ++i) {
    if (a.waypoints[i].t_s != b.waypoints[i].t_s || a.waypoints[i].p_m != b.waypoints[i].p_m) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool operator==(const Mission& a, const Mission& b) {
  if (a.version != b.version || a.name != b.name || a.description != b.description || a.duration_s != b.duration_s ||
      a.steady_from_s != b.steady_from_s || a.leader_id != b.leader_id || a.leader_start_m != b.leader_start_m ||
      !Same(a.trajectory, b.trajectory) || a.slots.size() != b.slots.size() || a.formation_law != b.formation_law ||
      a.formation_frame != b.formation_frame || a.on_leader_loss != b.on_leader_loss) {
    return false;
  }
  for (std::size_t i = 0; i < a.slots.size(); ++i) {
    const SlotSpec& x = a.slots[i];
    const SlotSpec& y = b.slots[i];
    if (x.id != y.id || x.offset_m != y.offset_m || x.dz_m != y.dz_m || a.FollowerStart(x) != b.FollowerStart(y)) {
      return false;
    }
  }
  const SafetySpec &sa = a.safety, &sb = b.safety;
  if (sa.min_separation_m != sb.min_separation_m || sa.avoidance.enabled != sb.avoidance.enabled ||
      sa.avoidance.radius_m != sb.avoidance.radius_m || sa.avoidance.max_neighbors != sb.avoidance.max_neighbors ||
      sa.geofence.enabled != sb.geofence.enabled || sa.geofence.min_m != sb.geofence.min_m ||
      sa.geofence.max_m != sb.geofence.max_m || a.events.size() != b.events.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    const FormationEvent& x = a.events[i];
    const FormationEvent& y = b.events[i];
    if (x.at_s != y.at_s || x.transition_s != y.transition_s || x.assign != y.assign ||
        x.slots.size() != y.slots.size()) {
      return false;
    }
    for (std::size_t k = 0; k < x.slots.size(); ++k) {
      if (x.slots[k].id != y.slots[k].id || x.slots[k].offset_m != y.slots[k].offset_m ||
          x.slots[k].dz_m != y.slots[k].dz_m) {
        return false;
      }
    }
  }
  const FormationGains& fa = a.formation_gains;
  const FormationGains& fb = b.formation_gains;
  const ControllerConfig& ca = a.controller;
  const ControllerConfig& cb = b.controller;
  const WindParams& wa = a.wind;
  const WindParams& wb = b.wind;
  const UncertaintySpec& ua = a.uncertainty;
  const UncertaintySpec& ub = b.uncertainty;
  return fa.k_f_1_s == fb.k_f_1_s && fa.L_m_s == fb.L_m_s && fa.delta_f == fb.delta_f &&
         fa.leader_filter_tau_s == fb.leader_filter_tau_s && ca.type == cb.type && ca.switching == cb.switching &&
         ca.gains == cb.gains && ca.gain_scale == cb.gain_scale && wa.mode == wb.mode &&
         wa.amplitude_m_s == wb.amplitude_m_s && wa.frequency_rad_s == wb.frequency_rad_s &&
         wa.phase_rad == wb.phase_rad && wa.rho_cd_a_kg_m == wb.rho_cd_a_kg_m &&
         wa.gust_stddev_m_s == wb.gust_stddev_m_s && wa.gust_tau_s == wb.gust_tau_s && wa.gust_seed == wb.gust_seed &&
         ua.mass_fraction == ub.mass_fraction && ua.inertia_fraction == ub.inertia_fraction && ua.seed == ub.seed;
}

}  // namespace swarm::core
