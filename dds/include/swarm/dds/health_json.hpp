// An agent's health counters as JSON fields, the same names everywhere they are shown:
// `swarm_ctl watch --json`, the server's /api/v1/agents, the agent's --stats file
// (docs/agents.md "Health"). Header-only: the includer brings nlohmann-json.
#pragma once

#include <nlohmann/json.hpp>

#include "swarm/dds/health.hpp"

namespace swarm::dds {

/// Adds (or overwrites) the loop and leader-sample counters of `h` in the JSON object `j`.
inline void AddHealthCounters(nlohmann::json& j, const AgentHealth& h) {
  j["steps"] = h.steps;
  j["loop_overruns"] = h.loop_overruns;
  j["deadline_misses"] = h.deadline_misses;
  j["dds_deadline_missed"] = h.dds_deadline_missed;
  j["leader_samples_received"] = h.leader_samples_received;
  j["leader_accepted"] = h.leader_accepted;
  j["leader_non_finite"] = h.leader_non_finite;
  j["leader_out_of_order"] = h.leader_out_of_order;
  j["leader_implausible"] = h.leader_implausible;
  j["leader_wrong_sender"] = h.leader_wrong_sender;
  j["leader_losses"] = h.leader_losses;
  j["leader_loss_cause"] = h.leader_loss_cause;
  j["missions_rejected"] = h.missions_rejected;
  j["qos_incompatible"] = h.qos_incompatible;
  j["last_error"] = h.last_error;
  j["safety"] = {{"active_steps", h.safety_active_steps},
                 {"infeasible_steps", h.safety_infeasible_steps},
                 {"episodes", h.safety_episodes},
                 {"max_correction_m_s2", h.safety_max_correction_m_s2},
                 {"closest_m", h.safety_closest_m >= 0.0 ? nlohmann::json(h.safety_closest_m) : nlohmann::json()},
                 {"neighbors", h.neighbors},
                 {"geofence_limited", h.geofence_limited}};
  j["clock_state"] = ToString(h.clock_state);
  // Offset in ms, null without an estimate (docs/agents.md "Clocks").
  if (h.clock_error_ns >= 0) {
    j["clock_offset_ms"] = static_cast<double>(h.clock_offset_ns) * 1e-6;
    j["clock_error_ms"] = static_cast<double>(h.clock_error_ns) * 1e-6;
  } else {
    j["clock_offset_ms"] = nullptr;
    j["clock_error_ms"] = nullptr;
  }
}

}  // namespace swarm::dds
