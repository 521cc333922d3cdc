// The key tables of mission format version 1 by object name (MissionKeys, MissionObjectNames),
// and the keys of each trajectory type.
#include "mission_format.hpp"

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

#include "swarm/core/mission.hpp"

namespace swarm::core {

using namespace mission_detail;

namespace {

struct NamedKeys {
  std::string_view name;
  Keys keys;
};
const auto kObjects = std::to_array<NamedKeys>({
    {"mission", kMissionKeys},
    {"leader", kLeaderKeys},
    {"trajectory_spiral", kSpiralKeys},
    {"trajectory_s_path", kSPathKeys},
    {"trajectory_line", kLineKeys},
    {"trajectory_circle", kCircleKeys},
    {"trajectory_figure_eight", kCircleKeys},
    {"trajectory_hover", kHoverKeys},
    {"trajectory_waypoints", kWaypointsKeys},
    {"waypoint", kWaypointKeys},
    {"formation_slots", kFormationSlotsKeys},
    {"formation_preset_triangle", kPresetKeys},
    {"formation_preset_line", kPresetAngleKeys},
    {"formation_preset_v", kPresetAngleKeys},
    {"formation_preset_ring", kPresetKeys},
    {"formation_preset_grid", kPresetColumnsKeys},
    {"formation_preset_rings", kPresetKeys},
    {"slot", kSlotKeys},
    {"formation_gains", kFormationGainsKeys},
    {"controller", kControllerKeys},
    {"wind", kWindKeys},
    {"gusts", kGustsKeys},
    {"uncertainty", kUncertaintyKeys},
    {"safety", kSafetyKeys},
    {"avoidance", kAvoidanceKeys},
    {"geofence", kGeofenceKeys},
    {"event", kEventKeys},
});
const std::array<std::string_view, kObjects.size()> kObjectNames = [] {
  std::array<std::string_view, kObjects.size()> n{};
  for (std::size_t i = 0; i < kObjects.size(); ++i) n[i] = kObjects[i].name;
  return n;
}();

}  // namespace

namespace mission_detail {

Keys TrajectoryKeys(TrajectoryType t) {
  switch (t) {
    case TrajectoryType::kSpiral:
      return kSpiralKeys;
    case TrajectoryType::kSPath:
      return kSPathKeys;
    case TrajectoryType::kLine:
      return kLineKeys;
    case TrajectoryType::kCircle:
    case TrajectoryType::kFigureEight:
      return kCircleKeys;
    case TrajectoryType::kHover:
      return kHoverKeys;
    case TrajectoryType::kWaypoints:
      return kWaypointsKeys;
  }
  return kHoverKeys;
}

}  // namespace mission_detail

std::span<const std::string_view> MissionKeys(std::string_view object) {
  for (const auto& o : kObjects) {
    if (o.name == object) return o.keys;
  }
  return {};
}

std::span<const std::string_view> MissionObjectNames() { return kObjectNames; }

}  // namespace swarm::core
