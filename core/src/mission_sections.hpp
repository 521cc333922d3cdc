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

// How far apart slots must be (MATH.md §11): min_separation_m; with avoidance on, the safety
// filter's keep-out distance in its downwash-scaled metric (dz counts 1/E), so that the filter
// never holds a formation away from its own slots.
struct SlotSpacing {
  double min_m = kMinSeparation_m;
  double z_scale = 1.0;
  [[nodiscard]] Vec3 Point(const Vec2& offset_m, double dz_m) const {
    return {offset_m.x(), offset_m.y(), dz_m * z_scale};
  }
  [[nodiscard]] std::string Rule() const;  // "slots must be at least ... apart"
};
SlotSpacing SlotSpacingOf(const SafetySpec& s);

// Slots apart from each other and from the leader; all start points apart, and inside the
// geofence if there is one.
void CheckGeometry(Mission& m, const std::vector<std::string>& slot_paths);

}  // namespace swarm::core::mission_detail
