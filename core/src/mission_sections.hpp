// Private to core/src: the parsers of the mission's larger sections (trajectory, formation)
// and the geometry checks, used by ParseMission (mission_parse.cpp).
#pragma once

#include <string>
#include <vector>

#include "mission_json_reader.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core::mission_detail {

TrajectorySpec ParseTrajectory(const json& j, const std::string& path, double duration_s);

struct FormationResult {
  std::vector<SlotSpec> slots;
  std::vector<std::string> slot_paths;  // where to point errors about each slot
};

FormationResult ParseFormation(const json& j, const std::string& path, int leader_id, Mission& m);

// Slots apart from each other and from the leader; all start points apart.
void CheckGeometry(Mission& m, const std::vector<std::string>& slot_paths);

}  // namespace swarm::core::mission_detail
