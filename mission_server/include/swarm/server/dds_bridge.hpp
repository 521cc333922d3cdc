// The server's DDS side: one participant; subscribes swarm/announce and the state topic of
// every agent it hears of; publishes missions and commands (swarm::dds topics and QoS,
// docs/agents.md). Listeners only convert and hand over to the MissionService's inbox.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>

#include "swarm/dds/participant.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

/// XML profile names the server looks up (fallback: the code defaults below).
inline constexpr std::string_view kProfileServerStateReader = "server_state_reader";

class DdsBridge : public Transport {
 public:
  /// Creates the participant and the fixed endpoints; throws dds::DdsError.
  DdsBridge(const dds::ParticipantOptions& options, MissionService& sink);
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
  std::unique_ptr<dds::Reader<idl::AgentAnnounce>> announce_reader_;
  std::mutex mu_;
  std::map<int, std::unique_ptr<dds::Reader<idl::AgentState>>> state_readers_;
  std::mutex ids_mu_;
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> announce_ids_;
  std::atomic<std::uint64_t> command_seq_{0};
};

}  // namespace swarm::server
