// Conversions between the DDS wire types (idl/dds/swarm.idl) and the core types, as free
// functions at the edge (docs/STYLE.md 9). Round-trip tests: tests/agent/test_convert.cpp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/dds/health.hpp"
#include "swarm/idl/swarm.h"

namespace swarm::dds {

// Enums. Values received from the wire may be out of range (a malformed or hostile
// sample): the FromIdl overloads return nullopt for those.
idl::AgentRole ToIdl(core::AgentRole r);
std::optional<core::AgentRole> FromIdl(idl::AgentRole r);
idl::AgentStatus ToIdl(core::AgentStatus s);
std::optional<core::AgentStatus> FromIdl(idl::AgentStatus s);
idl::AgentMode ToIdl(Mode m);
std::optional<Mode> FromIdl(idl::AgentMode m);

/// A core sample on the wire. mission_id and stamp_ns belong to the transport, not to the
/// sample. Writes into `out` so that the loop does not allocate.
void ToIdl(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns, idl::AgentState& out);
idl::AgentState ToIdl(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns);
/// Wire -> core; nullopt if an enum field is out of range. Numbers are copied as they are:
/// non-finite or implausible values are for core's LeaderEstimator to reject and count.
std::optional<core::AgentSample> FromIdl(const idl::AgentState& in);
/// A neighbour's state in a host batch (swarm/host_states): only what the safety filter reads
/// (id, time, status, avoiding, position, velocity, reference acceleration). FromIdl: nullopt
/// for an unknown status or a non-finite value.
void ToIdl(const core::AgentSample& s, idl::NeighborState& out);
std::optional<core::AgentSample> FromIdl(const idl::NeighborState& in);

/// A mission as carried by swarm/mission: the document is core's effective JSON.
struct MissionMessage {
  std::uint64_t mission_id = 0;
  std::int64_t start_time_ns = 0;  ///< CLOCK_REALTIME of mission time 0
  core::Mission mission{};
  std::uint32_t revision = 0;  ///< 0: as submitted (docs/missions.md "Revisions")
  /// Whose clock start_time_ns is on: the issuer that answers swarm/timesync (TimesyncServer);
  /// "": the agents take it on their own clocks (docs/agents.md "Clocks").
  std::string issuer;
};
idl::MissionSpec ToIdl(const MissionMessage& m);
/// Validates the document exactly as core does (ParseMissionText); throws core::MissionError
/// naming the JSON path. A mission_id of 0 is rejected (path "", rule "missing").
MissionMessage FromIdl(const idl::MissionSpec& in);

enum class CommandKind : std::uint8_t { kAbort, kLand, kHover, kPromote };
std::string_view ToString(CommandKind k);
std::optional<CommandKind> ParseCommandKind(std::string_view s);

struct CommandMessage {
  std::uint64_t command_id = 0;
  CommandKind kind = CommandKind::kHover;
  int target_id = -1;  ///< executing agent, -1 all; kPromote: the new leader (all apply it)
  std::int64_t stamp_ns = 0;
  bool operator==(const CommandMessage&) const = default;
};
idl::Command ToIdl(const CommandMessage& c);
std::optional<CommandMessage> FromIdl(const idl::Command& in);

idl::AgentAnnounce ToIdl(const AgentHealth& h);
std::optional<AgentHealth> FromIdl(const idl::AgentAnnounce& in);

/// Exact equality of every AgentSample field (for round-trip tests and lockstep checks).
bool SameSample(const core::AgentSample& a, const core::AgentSample& b);

}  // namespace swarm::dds
