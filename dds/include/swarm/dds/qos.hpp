// Topic names and QoS of the swarm (ARCHITECTURE.md "DDS"; the table is in docs/agents.md).
// These are the code defaults; an XML profile file (--profile) can replace any of them by
// defining a profile of the same name (kProfile* below).
#pragma once

#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <string>
#include <string_view>

#include "swarm/dds/health.hpp"

namespace swarm::dds {

/// swarm/agent/<id>/state: one keyless topic per agent.
std::string StateTopic(int agent_id);
inline constexpr std::string_view kAnnounceTopic = "swarm/announce";
inline constexpr std::string_view kMissionTopic = "swarm/mission";
inline constexpr std::string_view kCommandTopic = "swarm/command";
inline constexpr std::string_view kClockTopic = "swarm/clock";
inline constexpr std::string_view kClockAckTopic = "swarm/clock_ack";
inline constexpr std::string_view kTimesyncRequestTopic = "swarm/timesync/request";
inline constexpr std::string_view kTimesyncResponseTopic = "swarm/timesync/response";
inline constexpr std::string_view kHostStatesTopic = "swarm/host_states";

// XML profile names (dds/profiles/*.xml).
inline constexpr std::string_view kProfileParticipant = "swarm_participant";
inline constexpr std::string_view kProfileStateWriter = "state_writer";
inline constexpr std::string_view kProfileStateReader = "state_reader";
inline constexpr std::string_view kProfileStateWriterLockstep = "state_writer_lockstep";
inline constexpr std::string_view kProfileStateReaderLockstep = "state_reader_lockstep";
inline constexpr std::string_view kProfileAnnounceWriter = "announce_writer";
inline constexpr std::string_view kProfileAnnounceReader = "announce_reader";
inline constexpr std::string_view kProfileMissionWriter = "mission_writer";
inline constexpr std::string_view kProfileMissionReader = "mission_reader";
inline constexpr std::string_view kProfileCommandWriter = "command_writer";
inline constexpr std::string_view kProfileCommandReader = "command_reader";
inline constexpr std::string_view kProfileClockWriter = "clock_writer";
inline constexpr std::string_view kProfileClockReader = "clock_reader";
inline constexpr std::string_view kProfileClockAckWriter = "clock_ack_writer";
inline constexpr std::string_view kProfileClockAckReader = "clock_ack_reader";
inline constexpr std::string_view kProfileTimesyncWriter = "timesync_writer";
inline constexpr std::string_view kProfileTimesyncReader = "timesync_reader";
inline constexpr std::string_view kProfileHostStatesWriter = "host_states_writer";
inline constexpr std::string_view kProfileHostStatesReader = "host_states_reader";

/// Timing of the state topic, derived from the publish rate.
struct StateTiming {
  double publish_period_s = 0.01;
  int deadline_periods = 3;  ///< deadline = deadline_periods * publish period
  int lease_periods = 50;    ///< MANUAL_BY_TOPIC liveliness lease, asserted by every write
  [[nodiscard]] double deadline_s() const { return deadline_periods * publish_period_s; }
  [[nodiscard]] double lease_s() const { return lease_periods * publish_period_s; }
};

/// Depth of the lockstep state history: the clock lets no agent run more than a frame or
/// two ahead of another, so this never drops an unread sample.
inline constexpr int kLockstepStateDepth = 64;
/// Depth of a host's lockstep neighbour batches: a host writes frame n's batch only after the
/// clock issued frame n, which needs every agent's ack of frame n - 1, so a reader is at most
/// two batches behind.
inline constexpr int kLockstepHostStatesDepth = 8;
/// Instances a keyed reader (announce, clock_ack) keeps: one per agent, any agent id a
/// mission can name plus tools.
inline constexpr int kMaxKeyedInstances = 1024;

using WriterQos = eprosima::fastdds::dds::DataWriterQos;
using ReaderQos = eprosima::fastdds::dds::DataReaderQos;

/// Real time: best-effort, volatile, keep-last 1, deadline and MANUAL_BY_TOPIC liveliness.
/// Lockstep: reliable, transient-local, keep-last kLockstepStateDepth, no deadline.
WriterQos StateWriterQos(Mode mode, const StateTiming& t);
ReaderQos StateReaderQos(Mode mode, const StateTiming& t);
/// swarm/host_states (the neighbour exchange), keyed by host. Real time: best-effort, volatile,
/// keep-last 1 per host, asynchronous writes; no deadline or liveliness (a neighbour's age is
/// judged by core from its mission time, MATH.md §11 "Neighbours"). Lockstep: reliable,
/// transient-local, keep-last kLockstepHostStatesDepth per host (a frame waits for the batch
/// of the frame before).
WriterQos HostStatesWriterQos(Mode mode);
ReaderQos HostStatesReaderQos(Mode mode);
/// Keyed by agent id; reliable, transient-local, keep-last 1 per key.
WriterQos AnnounceWriterQos();
ReaderQos AnnounceReaderQos();
/// Reliable, transient-local, keep-last 1: a late joiner gets the current mission.
WriterQos MissionWriterQos();
ReaderQos MissionReaderQos();
/// Reliable, volatile, keep-last 32.
WriterQos CommandWriterQos();
ReaderQos CommandReaderQos();
/// Reliable, transient-local, keep-last 1 (the latest frame; a late match still gets it).
WriterQos ClockWriterQos();
ReaderQos ClockReaderQos();
/// Keyed by agent id; reliable, transient-local, keep-last 1 per key.
WriterQos ClockAckWriterQos();
ReaderQos ClockAckReaderQos();

/// Both timesync topics: best-effort, volatile, keep-last 16. A lost exchange is only one
/// less to choose from (docs/agents.md "Clocks"); a late one must not be delivered at all.
WriterQos TimesyncWriterQos();
ReaderQos TimesyncReaderQos();

/// Name of a QoS policy id (for incompatible-QoS logs).
std::string_view QosPolicyName(std::uint32_t policy_id);

}  // namespace swarm::dds
