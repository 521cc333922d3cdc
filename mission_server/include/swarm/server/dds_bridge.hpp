// The server's DDS side: one participant; subscribes swarm/announce and the state topic of
// every agent it hears of; publishes missions and commands, and answers the agents' clock
// offset requests on swarm/timesync (swarm::dds topics and QoS, docs/agents.md). Listeners
// only convert and hand over to the MissionService's inbox.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/timesync.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

/// XML profile names the server looks up (fallback: the code defaults below).
inline constexpr std::string_view kProfileServerStateReader = "server_state_reader";
/// The server participant's receive buffers (ParticipantOptions): its shared-memory port
/// queue in messages, and its UDP sockets' receive buffer in bytes.
inline constexpr std::uint32_t kStatePortQueue = 16384;
inline constexpr std::uint32_t kStateUdpReceiveBuffer = 4U << 20;

class DdsBridge : public Transport {
 public:
  /// Creates the participant and the fixed endpoints; throws dds::DdsError.
  /// `bind_announces`: believe an announce of agent N only from a participant that writes N's
  /// state topic (see Binding below; docs/security.md "Announces").
  DdsBridge(const dds::ParticipantOptions& options, MissionService& sink, bool bind_announces = false);
  ~DdsBridge() override;
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  void PublishMission(const dds::MissionMessage& m) override;
  void PublishCommand(dds::CommandKind kind, int target_id) override;
  void WatchAgent(int agent_id) override;

  /// Best-effort, volatile, keep-last 8, no deadline, automatic liveliness: compatible with
  /// the agents' state writers in real-time and lockstep mode, whatever their rate.
  static dds::ReaderQos ServerStateReaderQos();

 private:
  MissionService& sink_;
  // The participant is declared first: destroyed after every endpoint.
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<idl::MissionSpec>> mission_writer_;
  std::unique_ptr<dds::Writer<idl::Command>> command_writer_;
  std::unique_ptr<dds::TimesyncServer> timesync_;  ///< answers the agents' clock offset requests
  std::unique_ptr<dds::Reader<idl::AgentAnnounce>> announce_reader_;
  std::mutex mu_;
  std::map<int, std::unique_ptr<dds::Reader<idl::AgentState>>> state_readers_;
  using Prefix = eprosima::fastrtps::rtps::GuidPrefix_t;
  /// Announce binding of one agent id. swarm/announce is one topic for all agents, and DDS
  /// Security grants topics, not keys: any certified participant may write an announce that
  /// names any agent. The state topic swarm/agent/N/state is granted to agent N alone (the
  /// server's participant matches only writers whose signed permissions allow it), so the
  /// participants (GUID prefixes) of the state writers matched on N's topic are agent N: an
  /// announce of N is delivered only when it comes from one of them. Until one has matched, the
  /// latest announce of each announcing participant waits here and the state topic is
  /// subscribed (OnAgentHeard); a mismatch is counted and dropped.
  struct Binding {
    std::set<Prefix> writers;                 ///< participants with a matched N state writer
    std::map<Prefix, dds::AgentHealth> held;  ///< latest announce of not yet bound participants
    bool heard = false;                       ///< OnAgentHeard sent
  };
  void OnAnnounceSample(const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info);
  void OnStateWriterMatched(int agent_id, const eprosima::fastrtps::rtps::GUID_t& writer, bool matched);
  void Reject(int agent_id, const Prefix& from, const char* why);

  static constexpr std::size_t kMaxBindings = 4096;  ///< agent ids tracked (65536 possible)
  const bool bind_announces_;
  std::mutex ids_mu_;  // guards announce_ids_, bindings_, last_reject_log_ns_
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> announce_ids_;
  std::map<int, Binding> bindings_;
  std::int64_t last_reject_log_ns_ = 0;
  std::atomic<std::uint64_t> command_seq_{0};
};

}  // namespace swarm::server
