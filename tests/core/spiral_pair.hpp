// Test fixture: a leader on paper mission 1's spiral and one follower (agent 1) in the slot
// at offset (1.0, 1.7) m, for tests that drive AgentCore directly (test_agent_core.cpp,
// test_alloc.cpp).
#pragma once

#include <string>

#include "swarm/core/mission.hpp"

namespace swarm::core::fixtures {

inline Mission SpiralPairMission(const std::string& name) {
  Mission m;
  m.name = name;
  m.duration_s = 30;
  m.trajectory.type = TrajectoryType::kSpiral;
  SlotSpec s;
  s.id = 1;
  s.offset_m = Vec2(1.0, 1.7);
  m.slots.push_back(s);
  return m;
}

}  // namespace swarm::core::fixtures
