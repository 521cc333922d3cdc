// ToJson: the effective mission as JSON, every default filled in.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mission_format.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core {

using namespace mission_detail;
using nlohmann::json;

namespace {

json Vec3Json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

json ToJson(const Mission& m) {
  json j;
  j["version"] = m.version;
  j["name"] = m.name;
  j["description"] = m.description;
  j["duration_s"] = m.duration_s;
  j["steady_from_s"] = m.steady_from_s;
  j["leader"] = {{"id", m.leader_id}, {"start_m", Vec3Json(m.leader_start_m)}};

  const TrajectorySpec& t = m.trajectory;
  json tj;
  tj["type"] = NameOf(kTrajectoryTypeNames, t.type);
  for (std::string_view key : TrajectoryKeys(t.type)) {
    const std::string k(key);
    if (key == "center_m") tj[k] = Vec3Json(t.center_m);
    if (key == "radius_m") tj[k] = t.radius_m;
    if (key == "angular_rate_rad_s") tj[k] = t.angular_rate_rad_s;
    if (key == "climb_rate_m_s") tj[k] = t.climb_rate_m_s;
    if (key == "forward_rate_m_s") tj[k] = t.forward_rate_m_s;
    if (key == "start_m") tj[k] = Vec3Json(t.start_m);
    if (key == "velocity_m_s") tj[k] = Vec3Json(t.velocity_m_s);
    if (key == "waypoints") {
      tj[k] = json::array();
      for (const Waypoint& w : t.waypoints) {
        tj[k].push_back({{"t_s", w.t_s}, {"p_m", Vec3Json(w.p_m)}});
      }
    }
  }
  j["trajectory"] = tj;

  json slots = json::array();
  for (const SlotSpec& s : m.slots) {
    slots.push_back({{"id", s.id},
                     {"offset_m", json::array({s.offset_m.x(), s.offset_m.y()})},
                     {"dz_m", s.dz_m},
                     {"start_m", Vec3Json(m.FollowerStart(s))}});
  }
  const FormationGains& g = m.formation_gains;
  j["formation"] = {{"law", ToString(m.formation_law)},
                    {"frame", ToString(m.formation_frame)},
                    {"gains",
                     {{"k_f_1_s", g.k_f_1_s},
                      {"L_m_s", g.L_m_s},
                      {"delta_f", g.delta_f},
                      {"leader_filter_tau_s", g.leader_filter_tau_s}}},
                    {"slots", slots}};
  j["controller"] = {{"type", NameOf(kControllerTypeNames, m.controller.type)},
                     {"switching", NameOf(kSwitchingNames, m.controller.switching)},
                     {"gains", NameOf(kGainSetNames, m.controller.gains)},
                     {"gain_scale", m.controller.gain_scale}};
  const WindParams& w = m.wind;
  j["wind"] = {{"model", NameOf(kWindModeNames, w.mode)},
               {"amplitude_m_s", w.amplitude_m_s},
               {"frequency_rad_s", w.frequency_rad_s},
               {"phase_rad", w.phase_rad},
               {"rho_cd_a_kg_m", w.rho_cd_a_kg_m},
               {"gusts", {{"stddev_m_s", w.gust_stddev_m_s}, {"tau_s", w.gust_tau_s}, {"seed", w.gust_seed}}}};
  j["uncertainty"] = {{"mass_fraction", m.uncertainty.mass_fraction},
                      {"inertia_fraction", m.uncertainty.inertia_fraction},
                      {"seed", m.uncertainty.seed}};
  j["on_leader_loss"] = ToString(m.on_leader_loss);
  const SafetySpec& sf = m.safety;
  j["safety"] = {{"min_separation_m", sf.min_separation_m},
                 {"avoidance",
                  {{"enabled", sf.avoidance.enabled},
                   {"radius_m", sf.avoidance.radius_m},
                   {"max_neighbors", sf.avoidance.max_neighbors}}}};
  if (sf.geofence.enabled) {
    j["safety"]["geofence"] = {
        {"min_m", json::array({sf.geofence.min_m.x(), sf.geofence.min_m.y(), sf.geofence.min_m.z()})},
        {"max_m", json::array({sf.geofence.max_m.x(), sf.geofence.max_m.y(), sf.geofence.max_m.z()})}};
  }
  json events = json::array();
  for (const FormationEvent& e : m.events) {
    json es = json::array();  // the resolved ids (after the assignment)
    for (const SlotSpec& s : e.slots) {
      es.push_back({{"id", s.id}, {"offset_m", json::array({s.offset_m.x(), s.offset_m.y()})}, {"dz_m", s.dz_m}});
    }
    events.push_back({{"at_s", e.at_s},
                      {"formation", {{"slots", es}}},
                      {"transition_s", e.transition_s},
                      {"assign", ToString(e.assign)}});
  }
  j["events"] = events;
  return j;
}

}  // namespace swarm::core
