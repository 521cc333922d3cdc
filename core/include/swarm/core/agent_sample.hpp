// What an agent publishes after each step (DDS state topic, in-memory bus, flight log).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "swarm/core/types.hpp"

namespace swarm::core {

enum class AgentRole : std::uint8_t { kIdle, kLeader, kFollower };
enum class AgentStatus : std::uint8_t {
  kIdle,      ///< no mission: hovering where it is
  kFlying,    ///< flying its mission
  kHovering,  ///< leader lost, policy hover (or holding after the mission)
  kLanding,   ///< leader lost, policy land
  kLanded,
  kDone,  ///< mission time is over; holding the last reference
};

std::string_view ToString(AgentRole r);
std::string_view ToString(AgentStatus s);

struct AgentSample {
  std::uint16_t agent_id = 0;
  std::uint32_t seq = 0;
  double t_s = 0.0;  ///< mission time of the state below
  AgentRole role = AgentRole::kIdle;
  AgentStatus status = AgentStatus::kIdle;
  std::int32_t leader_id = -1;  ///< whom this agent follows (-1: nobody)
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 a_ref_W = Vec3::Zero();  ///< this agent's reference acceleration
  Vec3 euler_rad = Vec3::Zero();
  double yaw_rate_rad_s = 0.0;  ///< Euler yaw rate psi_dot
  Vec3 omega_B_rad_s = Vec3::Zero();
  Vec4 rotor_rad_s = Vec4::Zero();
  Vec4 u = Vec4::Zero();  ///< [U1 N, u2 N, u3 N, u4 N m]
  Vec3 euler_cmd_rad = Vec3::Zero();
  std::array<double, 6> surface{};  ///< sliding surfaces x, y, z, phi, theta, psi
  Vec3 p_ref_W = Vec3::Zero();
  /// Leader: p - p_ref (tracking error). Follower: p - p_slot against its leader estimate.
  Vec3 error_m = Vec3::Zero();
  bool rotor_saturated = false;
  bool u_saturated = false;
  std::uint32_t leader_samples_rejected = 0;
  /// It runs the safety filter at this step (MATH.md §11): its neighbours take half of a pair's
  /// constraint, not all of it.
  bool avoiding = false;
  bool safety_active = false;     ///< the filter changed its command at this step
  bool geofence_limited = false;  ///< a geofence face held it at this step
  /// The neighbour its filter gives way to most at this step (SafetyFilterResult::neighbor_id);
  /// -1: none (inactive, or the fence alone).
  std::int32_t safety_neighbor_id = -1;
};

}  // namespace swarm::core
