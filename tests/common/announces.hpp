// Announces that tests write themselves (on the DDS topic or into a MissionService): an
// agent that says it flies a mission.
#pragma once

#include <cstdint>
#include <string>

#include "swarm/dds/health.hpp"

namespace swarm::testannounce {

/// Agent `agent_id` in `role`, status flying, mission `mission_id` (named `mission_name`).
inline dds::AgentHealth Flying(int agent_id, core::AgentRole role, std::uint64_t mission_id,
                               const std::string& mission_name = "") {
  dds::AgentHealth h;
  h.agent_id = agent_id;
  h.host = "test";
  h.role = role;
  h.status = core::AgentStatus::kFlying;
  h.mission_id = mission_id;
  h.mission_name = mission_name;
  return h;
}

}  // namespace swarm::testannounce
