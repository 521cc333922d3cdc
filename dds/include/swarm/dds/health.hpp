// What an agent says about itself on swarm/announce: identity plus health counters.
// A plain C++ struct so that tools and the mission server never touch generated IDL types.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "swarm/core/agent_sample.hpp"

namespace swarm::dds {

enum class Mode : std::uint8_t { kRealtime, kLockstep };

std::string_view ToString(Mode m);

/// An agent's clock against the clock of its mission's issuer (docs/agents.md "Clocks").
enum class ClockState : std::uint8_t {
  kUnused,   ///< no mission, a lockstep mission, or a mission that names no issuer
  kSynced,   ///< the mission runs on the issuer's time (offset corrected)
  kWaiting,  ///< no estimate of the offset yet: the mission waits, the agent holds where it is
  kRefused,  ///< offset above the agent's --max-clock-offset-ms: the mission is not flown
};
inline constexpr std::array<std::string_view, 4> kClockStateNames = {"unused", "synced", "waiting", "refused"};
std::string_view ToString(ClockState s);

struct AgentHealth {
  int agent_id = 0;
  std::string host;
  int pid = 0;
  std::string version;
  std::string controller;  ///< e.g. "ntstsmc/sat/tuned"; empty without a mission
  Mode mode = Mode::kRealtime;
  core::AgentRole role = core::AgentRole::kIdle;
  core::AgentStatus status = core::AgentStatus::kIdle;
  int leader_id = -1;
  std::uint64_t mission_id = 0;  ///< 0: no mission
  std::string mission_name;
  std::uint32_t mission_revision = 0;  ///< the revision of mission_id it flies (0: as submitted)
  double mission_time_s = 0.0;
  std::int64_t stamp_ns = 0;         ///< CLOCK_REALTIME when written
  bool ready = false;                ///< lockstep: holds the mission and waits for frames
  std::uint64_t lockstep_frame = 0;  ///< frames completed

  std::uint64_t steps = 0;
  std::uint64_t loop_overruns = 0;        ///< wakes later than one publish period
  std::uint64_t deadline_misses = 0;      ///< wakes whose leader sample was older than the deadline
  std::uint64_t dds_deadline_missed = 0;  ///< requested-deadline-missed total of the leader reader
  std::uint64_t leader_samples_received = 0;
  std::uint32_t leader_accepted = 0;
  std::uint32_t leader_non_finite = 0;
  std::uint32_t leader_out_of_order = 0;
  std::uint32_t leader_implausible = 0;
  std::uint32_t leader_wrong_sender = 0;
  std::uint32_t leader_losses = 0;
  std::string leader_loss_cause;  ///< "", "timeout", "deadline", "liveliness"
  std::uint32_t missions_rejected = 0;
  std::uint32_t qos_incompatible = 0;
  std::string last_error;

  // Collision avoidance (docs/MATH.md §11; zero when it is off): core's SafetyStats.
  std::uint64_t safety_active_steps = 0;
  std::uint32_t safety_infeasible_steps = 0;  ///< steps that braked: the rows could not all be met
  std::uint32_t safety_episodes = 0;
  double safety_max_correction_m_s2 = 0.0;
  double safety_closest_m = -1.0;  ///< nearest neighbour sample seen (-1: none)
  std::uint32_t neighbors = 0;     ///< neighbours constrained against at the last step
  bool geofence_limited = false;

  ClockState clock_state = ClockState::kUnused;
  std::int64_t clock_offset_ns = 0;  ///< the issuer's clock minus the agent's (0: no estimate)
  std::int64_t clock_error_ns = -1;  ///< bound of the estimate's error (-1: no estimate)

  bool operator==(const AgentHealth&) const = default;
};

}  // namespace swarm::dds
