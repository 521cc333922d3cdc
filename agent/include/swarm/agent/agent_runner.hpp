// The agents of one process: one DDS participant and its endpoints around one core
// AgentCore per agent, paced in real time or driven by the lockstep clock (docs/agents.md).
// A process hosts one agent (--id) or many (--ids, docs/agents.md "Agent hosts"); on the wire
// a hosted agent is indistinguishable from a standalone one. swarm_agent's main only parses
// flags and calls this.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "swarm/core/types.hpp"
#include "swarm/dds/health.hpp"
#include "swarm/dds/participant.hpp"

namespace swarm::agent {

struct AgentOptions {
  int agent_id = 0;  ///< the agent of a one-agent process (agent_ids empty)
  /// The agents this process hosts, ascending and unique; empty: agent_id alone.
  std::vector<int> agent_ids;
  dds::Mode mode = dds::Mode::kRealtime;
  double rate_hz = 100.0;  ///< state publish rate = loop wake rate (real time)
  /// Leader deadline, in publish periods: a follower whose leader estimate is older holds where
  /// it is (docs/agents.md "Leader loss").
  int deadline_periods = 3;
  /// State liveliness lease, in publish periods: a leader silent for the deadline plus this
  /// long is lost and the mission's policy applies. 0.5 s at 100 Hz, like an autopilot's
  /// offboard-link timeout: long enough that a starved process or a lossy link costs a hold,
  /// not the mission.
  int lease_periods = 50;
  core::Vec3 start_m = core::Vec3::Zero();  ///< where an agent without mission hovers
  double announce_period_s = 1.0;
  /// Real time: state samples of one agent that may wait for the publisher thread; when more
  /// arrive the oldest is dropped (docs/agents.md "The real-time loop"). 4: a publisher thread
  /// delayed up to 3 periods by a busy CPU still writes every sample.
  int publish_queue = 4;
  /// A follower with no leader sample at all (mission start, after a promotion, late join)
  /// declares its leader lost after this long. Covers endpoint matching.
  double first_sample_grace_s = 3.0;
  /// Past that grace, with no announce of the leader either, how much longer it waits while
  /// the leader's participant is discovered and alive (endpoint discovery still repairing a
  /// loss; docs/agents.md "Leader loss"). A leader that died is dropped at its lease first.
  double discovered_wait_s = 10.0;
  double lockstep_timeout_s = 30.0;  ///< waiting for a frame or the leader's sample
  /// Real time: a mission whose issuer's clock is further off this host's than this is not
  /// flown (docs/agents.md "Clocks"); the agent holds where it is and reports it.
  double max_clock_offset_ms = 500.0;
  /// CSV of every published sample (record.hpp) and JSON written at exit (counters, latency,
  /// CPU). With several agents the path must hold "{id}", replaced by each agent's id.
  std::string record_path;
  std::string stats_path;
  /// Real time: also publish each agent's state as ROS 2 messages (docs/ros2.md): pose, odom
  /// and the host's tf, at ros2_rate_hz (at most rate_hz; samples are taken on mission time).
  bool ros2 = false;
  double ros2_rate_hz = 50.0;
  dds::ParticipantOptions dds{};
};

/// Exit codes of Run().
inline constexpr int kExitOk = 0;
inline constexpr int kExitLockstepTimeout = 3;

class AgentRunner {
 public:
  /// Creates the participant and the fixed endpoints; throws DdsError or std::runtime_error.
  explicit AgentRunner(const AgentOptions& options);
  ~AgentRunner();
  AgentRunner(const AgentRunner&) = delete;
  AgentRunner& operator=(const AgentRunner&) = delete;

  /// Runs the loop until `stop` becomes true (checked at least once per publish period).
  int Run(const std::atomic<bool>& stop);

  /// The host (private to agent/src: agent_runner_impl.hpp).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Validates options; throws std::invalid_argument naming the option.
void Validate(const AgentOptions& o);

/// The ids a runner with these options hosts: agent_ids, or agent_id alone.
std::vector<int> HostedIds(const AgentOptions& o);

/// `path` with every "{id}" replaced by `agent_id`.
std::string PathForAgent(const std::string& path, int agent_id);

}  // namespace swarm::agent
