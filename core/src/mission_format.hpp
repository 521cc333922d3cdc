// Private to core/src: the limits, key tables and enum name tables of mission format
// version 1, shared by the parser and the serializer (ToJson).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "swarm/core/enum_names.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core::mission_detail {

using Keys = std::span<const std::string_view>;

inline constexpr int kMaxId = kMaxAgentId;
inline constexpr int kMaxDepth = 64;
inline constexpr std::size_t kMaxNameBytes = 64;
inline constexpr std::size_t kMaxDescriptionBytes = 4096;
inline constexpr double kMaxDuration_s = 3600.0;
inline constexpr double kMaxSpeed_m_s = 50.0;
inline constexpr double kMaxAngularRate_rad_s = 20.0;
inline constexpr double kMinWaypointGap_s = 1e-3;  // one control period
inline constexpr double kTwoPi = 2.0 * kPi;

// ---- key tables (names match the $defs of docs/mission.schema.json) -------------------------

inline constexpr std::string_view kMissionKeys[] = {
    "$schema",   "version",    "name", "description", "duration_s",     "steady_from_s", "leader", "trajectory",
    "formation", "controller", "wind", "uncertainty", "on_leader_loss", "safety",        "events"};
inline constexpr std::string_view kLeaderKeys[] = {"id", "start_m"};
inline constexpr std::string_view kSpiralKeys[] = {"type", "center_m", "radius_m", "angular_rate_rad_s",
                                                   "climb_rate_m_s"};
inline constexpr std::string_view kSPathKeys[] = {"type",           "center_m",        "radius_m", "angular_rate_rad_s",
                                                  "climb_rate_m_s", "forward_rate_m_s"};
inline constexpr std::string_view kLineKeys[] = {"type", "start_m", "velocity_m_s"};
inline constexpr std::string_view kCircleKeys[] = {"type", "center_m", "radius_m", "angular_rate_rad_s"};
inline constexpr std::string_view kHoverKeys[] = {"type", "center_m"};
inline constexpr std::string_view kWaypointsKeys[] = {"type", "waypoints"};
inline constexpr std::string_view kWaypointKeys[] = {"t_s", "p_m"};
inline constexpr std::string_view kFormationSlotsKeys[] = {"law", "frame", "gains", "slots"};
inline constexpr std::string_view kPresetKeys[] = {"law",       "frame",        "gains", "preset",
                                                   "spacing_m", "follower_ids", "count"};
inline constexpr std::string_view kPresetAngleKeys[] = {"law",       "frame",        "gains", "preset",
                                                        "spacing_m", "follower_ids", "count", "angle_rad"};
inline constexpr std::string_view kPresetColumnsKeys[] = {"law",       "frame",        "gains", "preset",
                                                          "spacing_m", "follower_ids", "count", "columns"};
inline constexpr std::string_view kSlotKeys[] = {"id", "distance_m", "angle_rad", "offset_m", "dz_m", "start_m"};
inline constexpr std::string_view kFormationGainsKeys[] = {"k_f_1_s", "L_m_s", "delta_f", "leader_filter_tau_s"};
inline constexpr std::string_view kControllerKeys[] = {"type", "switching", "gains", "gain_scale"};
inline constexpr std::string_view kWindKeys[] = {"model",     "amplitude_m_s", "frequency_rad_s",
                                                 "phase_rad", "rho_cd_a_kg_m", "gusts"};
inline constexpr std::string_view kGustsKeys[] = {"stddev_m_s", "tau_s", "seed"};
inline constexpr std::string_view kUncertaintyKeys[] = {"mass_fraction", "inertia_fraction", "seed"};
inline constexpr std::string_view kSafetyKeys[] = {"min_separation_m", "avoidance", "geofence"};
inline constexpr std::string_view kAvoidanceKeys[] = {"enabled", "radius_m", "max_neighbors"};
inline constexpr std::string_view kGeofenceKeys[] = {"min_m", "max_m"};
inline constexpr std::string_view kEventKeys[] = {"at_s", "formation", "transition_s", "assign"};

// ---- the formation presets (the other enums' name tables stand beside their enums) --------

enum class Preset : std::uint8_t { kTriangle, kLine, kV, kRing, kGrid, kRings };

inline constexpr EnumName<Preset> kPresets[] = {
    {"triangle", Preset::kTriangle}, {"line", Preset::kLine}, {"v", Preset::kV},
    {"ring", Preset::kRing},         {"grid", Preset::kGrid}, {"rings", Preset::kRings}};

// The keys of a trajectory object of type t.
Keys TrajectoryKeys(TrajectoryType t);

}  // namespace swarm::core::mission_detail
