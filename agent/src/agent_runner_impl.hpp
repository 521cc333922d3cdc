// The agent runner's state, shared by the files that implement it (private to agent/src).
// A runner is a host of one or more agents (docs/agents.md "Agent hosts"): the host
// (AgentRunner::Impl) owns the participant, the endpoints every agent shares and the loop;
// each HostedAgent owns its AgentCore, its state writer, its inbox and its counters.
//   agent_runner.cpp     options check, core's configuration, the public facade
//   agent_endpoints.cpp  the host's participant and shared endpoints, fanned out to its agents;
//                        the io thread that makes leader readers; each agent's state writer
//   agent_inbox.cpp      what the DDS threads received, applied on the control thread
//   agent_realtime.cpp   the real-time loop: wake on the mission grid, step core to now
//   agent_lockstep.cpp   the lockstep loop: one frame of the clock topic at a time
//   agent_publish.cpp    what an agent writes: its state, its announce (health), its stats file
//   agent_neighbors.cpp  the neighbour exchange of collision avoidance (swarm/host_states)
#pragma once

#include <spdlog/spdlog.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "ros2_publisher.hpp"
#include "swarm/agent/agent_runner.hpp"
#include "swarm/agent/record.hpp"
#include "swarm/agent/state_publisher.hpp"
#include "swarm/core/agent_core.hpp"
#include "swarm/dds/clock.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/timesync.hpp"
#include "swarm/util/log_histogram.hpp"

namespace swarm::agent {
namespace detail {

using core::AgentSample;

/// Log at most once per period per limiter (docs/STYLE.md 16).
class RateLimit {
 public:
  explicit RateLimit(double period_s) : period_ns_(static_cast<std::int64_t>(period_s * 1e9)) {}
  bool operator()() {
    const std::int64_t now = dds::MonoNs();
    if (now - last_ns_ < period_ns_) {
      ++suppressed_;
      return false;
    }
    last_ns_ = now;
    suppressed_ = 0;
    return true;
  }
  [[nodiscard]] std::uint64_t suppressed() const { return suppressed_; }

 private:
  std::int64_t period_ns_;
  std::int64_t last_ns_ = std::numeric_limits<std::int64_t>::min() / 2;
  std::uint64_t suppressed_ = 0;
};

/// What an agent's announce tells a peer's leader supervision.
struct Announced {
  std::int64_t mono_ns = 0;  ///< when it was received
  std::uint64_t mission_id = 0;
  bool leads = false;         ///< role leader, status flying
  std::uint64_t process = 0;  ///< its participant's GUID prefix, hashed (AgentCore::OnAgentProcess)
};

struct LeaderMsg {
  AgentSample s{};
  std::uint64_t mission_id = 0;
  std::int64_t stamp_ns = 0;
};

constexpr std::size_t kMaxPendingLeaderSamples = 64;

/// A participant as a number (FNV-1a of its GUID prefix): the key of a process's announces'
/// process and of its neighbour batches.
inline std::uint64_t ProcessKeyOf(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  std::uint64_t h = 1469598103934665603ULL;
  for (auto b : prefix.value) {
    h ^= static_cast<std::uint64_t>(b);
    h *= 1099511628211ULL;
  }
  return h;
}

}  // namespace detail

/// One agent of a host: its AgentCore and everything that is its own. Runs on the host's
/// control thread, except the On*Locked fan-out targets (DDS threads, host mutex held).
struct HostedAgent {
  using AgentSample = core::AgentSample;
  using Announced = detail::Announced;
  using LeaderMsg = detail::LeaderMsg;
  using RateLimit = detail::RateLimit;
  using Host = AgentRunner::Impl;

  /// `o`: the host's options with this agent's id and its record/stats paths.
  HostedAgent(Host& host, const AgentOptions& o, std::size_t slot);

  // Fan-out targets of the host's shared endpoints (DDS threads; the host mutex held).
  void OnLeaderSampleLocked(const idl::AgentState& st, const std::optional<AgentSample>& s, std::int64_t recv_ns,
                            bool lockstep);
  void OnLeaderLiveliness(int alive);
  void OnLeaderDeadlineMissedLocked();

  // Inbox handling (control thread).
  void Drain();
  void ApplyMission(const idl::MissionSpec& spec);
  void ApplyRevision(const idl::MissionSpec& spec);
  /// The host's parse of `spec`; a mission core rejects is counted, announced and logged as
  /// `what` ("mission 12", "revision 2 of mission 12"), and nothing is returned.
  std::optional<dds::MissionMessage> ParseOrReject(const idl::MissionSpec& spec, const std::string& what);
  void ApplyCommand(const dds::CommandMessage& c);
  void UpdateLeaderReader();
  void ReportLeaderLoss();
  // The mission clock on the issuer's time (docs/agents.md "Clocks").
  /// Whether mission `m` may start now: sets clock_state_ and clock_ from the host's estimate
  /// of the issuer's clock, and logs a change of state.
  bool ClockReady(const dds::MissionMessage& m);
  /// Once a second in flight: moves mission time 0 towards the newest estimate, by at most
  /// kMaxSlewNs (a refreshed estimate never makes mission time jump).
  void SlewMissionClock(std::int64_t now_mono);
  /// A mission that waits for its clock (CLOCK_WAITING, CLOCK_REFUSED): tried again.
  void RetryAwaitingMission(std::int64_t now_mono);
  [[nodiscard]] double MissionTime(std::int64_t mono_ns) const {
    return static_cast<double>(mono_ns - mono0_ns_) * 1e-9;
  }
  [[nodiscard]] std::uint64_t DeadlineMisses() const {
    return deadline_misses_before_ + core_->leader_stale_episodes();
  }
  // Real-time stepping: one wake of this agent (due at `due`, woken at `now`); returns its next
  // wake. `may_wait`: it may wait for a leader's catch-up sample after an overrun (cleared if it did).
  std::int64_t RealtimeWake(std::int64_t due, std::int64_t now, bool& may_wait);
  void StepTo(double t_target_s);
  /// Collision avoidance: the host's other agents' latest samples and the remote hosts' ones
  /// within reach this wake (radius_m plus a margin) into neighbors_ (docs/agents.md "Neighbours").
  void CollectNeighbors();
  [[nodiscard]] bool FliesAvoidance() const { return mission_ && mission_->mission.safety.avoidance.enabled; }
  /// Lockstep with avoidance: every agent's sample of `step` (the frame before) into
  /// neighbors_; false while one is missing (`have` of `want` samples are there).
  bool CollectLockstepNeighbors(std::uint64_t step, std::size_t& have, std::size_t& want);
  const AgentSample* NextLeaderSample(double t_s, double t_target_s);
  void Publish(const AgentSample& s);
  bool WaitForLeaderCatchUp(double t_target_s);
  // Lockstep: poll the inbox, then run the due frame if its inputs are there.
  enum class Frame { kIdle, kRan, kWaiting, kFailed };
  bool LockstepWakeLocked() const;  // host mutex held
  void LockstepPoll();
  Frame LockstepFrame(std::int64_t& waiting_since_ns);
  bool FrameDueLocked() const;  // host mutex held
  void Announce();
  dds::AgentHealth Health() const;
  void Finish();  ///< logs the totals and writes the stats file
  void WriteStats();
  core::AgentConfig ConfigFor(const core::Mission* m) const;

  Host& host_;
  AgentOptions opt_;
  std::size_t slot_;  ///< index in the host (its publisher slot)
  dds::StateTiming timing_;
  std::int64_t period_ns_;

  // ---- inbox: written by DDS listener threads, read by the control thread ----
  /// Something a DDS thread saw, logged by the control thread.
  struct Event {
    spdlog::level::level_enum level;
    std::string text;
  };
  static Event Info(std::string t) { return {spdlog::level::info, std::move(t)}; }
  static Event Warn(std::string t) { return {spdlog::level::warn, std::move(t)}; }
  struct Inbox {
    Inbox(std::mutex& m, std::condition_variable& c) : mu(m), cv(c) {}
    std::mutex& mu;               ///< the host's: one lock for every hosted agent's inbox
    std::condition_variable& cv;  ///< the host's
    std::optional<idl::MissionSpec> mission;
    std::deque<dds::CommandMessage> commands;
    std::deque<LeaderMsg> leader;
    std::map<std::uint64_t, LeaderMsg> lockstep_samples;  // by seq (lockstep mode)
    std::optional<idl::ClockFrame> clock;
    std::uint64_t leader_received = 0;
    std::uint64_t leader_malformed = 0;
    std::uint64_t leader_overflow = 0;
    std::uint32_t dds_deadline_missed = 0;
    std::vector<int> lost_agents;
    /// Standalone agents whose participant was discovered (or is still alive after another
    /// one of the same id was dropped) since the last Drain (AgentCore::OnAgentDiscovered).
    std::vector<int> discovered_agents;
    /// Other agents' newest announce (replayed to the core of a new mission) and the announces
    /// received since the last Drain (forwarded to core: AgentCore::OnAgentAnnounced).
    std::map<int, Announced> announced;
    std::vector<std::pair<int, Announced>> announces;
    std::uint32_t qos_incompatible = 0;
    std::vector<Event> events;      ///< logged by the loop thread
    util::LogHistogram latency_ns;  ///< leader sample receive minus write stamp (fixed memory)
  } in_;
  std::atomic<int> current_leader_{-1};  // the leader whose samples the listeners keep
  /// Liveliness of the leader's state topic: the count of leader samples received when the
  /// last writer lost liveliness, or kNoLivelinessLoss. A sample received after that event
  /// proves life again (the "regained" event can lag behind the data).
  static constexpr std::uint64_t kNoLivelinessLoss = ~std::uint64_t{0};
  std::atomic<std::uint64_t> liveliness_lost_at_{kNoLivelinessLoss};
  std::atomic<std::int64_t> liveliness_lost_mono_{0};  ///< when it was lost
  std::atomic<std::uint64_t> leader_received_total_{0};

  // ---- control-thread state ----
  std::optional<core::AgentCore> core_;
  std::optional<dds::MissionMessage> mission_;
  std::uint64_t mission_id_ = 0;
  std::int64_t mono0_ns_ = 0;  ///< monotonic time of mission time 0 (idle: boot)
  // Clock (docs/agents.md "Clocks").
  static constexpr std::int64_t kMaxSlewNs = 2'000'000;       ///< per refresh (1 s): 0.2 %
  static constexpr std::int64_t kClockRetryNs = 100'000'000;  ///< a waiting mission's re-check
  static constexpr std::int64_t kClockRefreshNs = 1'000'000'000;
  /// A refreshed estimate is followed if its error bound is at most this, or twice the bound
  /// of the estimate in use.
  static constexpr std::int64_t kSlewTrustNs = 1'000'000;
  std::optional<idl::MissionSpec> awaiting_clock_;  ///< the mission that waits for its clock
  dds::ClockState clock_state_ = dds::ClockState::kUnused;
  std::optional<core::ClockOffsetEstimate> clock_;  ///< the estimate the mission clock is on
  std::int64_t next_clock_ns_ = 0;                  ///< next retry or refresh (monotonic)
  std::int64_t phase_ns_ = 0;                       ///< wake offset (followers wake half a period after the leader)
  std::uint32_t losses_reported_ = 0;               ///< core's committed leader losses already reported
  int yield_reported_ = -1;                         ///< core's yielded_to() already reported
  int adopted_reported_ = -1;                       ///< core's adopted_leader() already reported
  std::deque<LeaderMsg> pending_;                   // leader samples not offered yet, arrival order
  std::set<std::pair<std::uint64_t, int>> reported_lost_;  // (mission, agent) marked lost
  LeaderMsg offer_{};
  AgentSample last_{};  ///< its latest published sample (what its neighbours see)
  bool has_last_ = false;
  std::vector<const AgentSample*> neighbors_;  ///< this wake's candidates for core's selection
  std::vector<AgentSample> frame_neighbors_;   ///< lockstep: this frame's neighbour samples
  std::uint64_t neighbor_step_ = 0;            ///< lockstep: the step its next frame's neighbours are of
  bool announce_now_ = true;
  bool ready_ = false;
  std::uint64_t frame_ = 0;  // next lockstep frame
  std::int64_t last_announce_ns_ = 0;
  std::optional<SampleRecorder> recorder_;
  /// --ros2: the mission's time 0 on its issuer's clock (0: none), for the publisher thread's
  /// ROS 2 stamps (set where the sample is handed over).
  std::atomic<std::int64_t> ros2_origin_ns_{0};
  idl::AgentState out_state_{};

  // Health.
  std::uint64_t steps_ = 0, wakes_ = 0, overruns_ = 0;
  std::uint64_t deadline_misses_before_ = 0;  ///< holds of earlier missions (core counts this one's)
  std::uint64_t leader_received_ = 0, leader_malformed_ = 0, leader_other_mission_ = 0;
  std::uint32_t dds_deadline_missed_ = 0;
  std::uint32_t leader_losses_ = 0, missions_rejected_ = 0, qos_incompatible_ = 0;
  std::string leader_loss_cause_, last_error_;
  nlohmann::json loss_events_ = nlohmann::json::array();
  std::array<std::uint64_t, core::kEstimatorVerdictCount>
      verdicts_total_{};  // of earlier missions (core resets its counts)
  std::atomic<bool> count_dds_deadline_{false};
  RateLimit log_other_mission_{5.0}, log_late_{5.0}, log_write_fail_{5.0}, log_slow_{5.0}, log_waiting_{5.0},
      log_clock_{30.0};
  std::int64_t write_ns_ = 0;     ///< time spent handing the state over (lockstep: writing it) this wake
  std::int64_t work_max_ns_ = 0;  ///< longest loop iteration (wake to sleep)
  std::int64_t work_sum_ns_ = 0, write_sum_ns_ = 0;

  /// Its own state topic's writer (the host's participant; destroyed by the host after its
  /// publisher thread stopped).
  std::unique_ptr<dds::Writer<idl::AgentState>> state_writer_;
};

/// The host: the process's participant, the endpoints its agents share, one control loop.
struct AgentRunner::Impl {
  using Event = HostedAgent::Event;

  explicit Impl(const AgentOptions& o);
  ~Impl();

  int Run(const std::atomic<bool>& stop);
  int RunRealtime(const std::atomic<bool>& stop);
  int RunLockstep(const std::atomic<bool>& stop);

  // The neighbour exchange (docs/agents.md "Neighbours"; control thread).
  [[nodiscard]] bool Exchanging() const;  ///< some hosted agent flies a mission with avoidance
  void RefreshNeighbors();                ///< the remote hosts' latest batches into remote_
  void PublishBatch();                    ///< this host's agents' latest samples, one batch
  void CreateNeighborExchange();          ///< its writer and reader (a refusal is logged)
  /// A received batch into remote_hosts_ (lockstep: lockstep_remote_ under its step); false if
  /// it is not the writer's own (mu_ held).
  bool KeepBatch(const idl::HostStates& b, const eprosima::fastdds::dds::SampleInfo& info);
  /// Lockstep: agent sample `s` of a frame; once every agent of the host flying `mission_id`
  /// with avoidance has run the frame, their batch is written.
  void AddLockstepSample(std::uint64_t mission_id, const core::AgentSample& s);
  void ForgetLockstepSteps();  ///< lockstep: the steps no hosted agent waits for any more
  [[nodiscard]] std::size_t AgentsFlyingAvoidance(std::uint64_t mission_id) const;

  /// Asks the io thread for a reader of `agent_id`'s state topic (control thread).
  void WantLeaderReader(int agent_id);
  [[nodiscard]] bool HasLeaderReader(int agent_id) const;
  void IoLoop();
  void CreateLeaderReader(int agent_id);  // io thread
  void LogEvents();                       ///< the host's own events (control thread)
  /// The mission in `spec`, parsed and validated once for all hosted agents (control thread);
  /// throws core::MissionError as FromIdl does, every time it is asked for that spec.
  const dds::MissionMessage& ParsedMission(const idl::MissionSpec& spec);
  [[nodiscard]] std::string Label() const;  ///< "agent 3" or "host of agents 0-49"

  AgentOptions opt_;
  std::vector<int> ids_;  ///< hosted agent ids, ascending
  dds::StateTiming timing_;
  std::int64_t period_ns_;
  std::int64_t boot_mono_ns_;
  double boot_cpu_s_;
  std::int64_t host_work_max_ns_ = 0;  ///< longest loop iteration over all of its agents
  struct ParsedSpec {
    idl::MissionSpec spec;
    std::optional<dds::MissionMessage> mission;
    std::optional<core::MissionError> error;
  };
  std::optional<ParsedSpec> parsed_;  ///< the last spec ParsedMission parsed
  std::uint64_t host_wakes_ = 0;

  /// One lock and one condition for the inboxes of every hosted agent.
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Event> events_;                                               ///< the shared endpoints' events (mu_)
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> announce_ids_;  // (mu_)
  /// Live participants of standalone agents (named swarm_agent_<id>), by agent id: a restarted
  /// agent's new participant can be discovered before the killed one is dropped (mu_).
  std::map<int, int> participants_alive_;

  /// The neighbour exchange's inbox (mu_): each remote host's latest batch, by host key, and
  /// the host of each batch instance (a host whose writer is gone takes its agents along).
  struct RemoteHost {
    std::uint64_t mission_id = 0;
    std::vector<core::AgentSample> agents;
  };
  std::map<std::uint64_t, RemoteHost> remote_hosts_;
  /// Lockstep: the remote hosts' batches by (mission id, step), then host.
  using MissionStep = std::pair<std::uint64_t, std::uint64_t>;
  std::map<MissionStep, std::map<std::uint64_t, RemoteHost>> lockstep_remote_;
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, std::uint64_t> batch_hosts_;
  std::uint64_t batches_received_ = 0, batches_malformed_ = 0;
  // Control thread.
  std::uint64_t host_key_ = 0;             ///< this process's key on swarm/host_states
  std::string exchange_error_;             ///< why there is no exchange ("" while there is one)
  std::vector<core::AgentSample> remote_;  ///< this wake's remote agents (of the flown mission)
  /// Lockstep: this host's agents' samples by (mission id, step); their batch is written once
  /// all are in.
  std::map<MissionStep, std::vector<core::AgentSample>> lockstep_own_;
  idl::HostStates batch_out_;
  std::uint32_t batch_seq_ = 0;

  /// Fixed once constructed (the listeners iterate it). Destroyed after every reader.
  std::vector<std::unique_ptr<HostedAgent>> agents_;

  // ---- DDS (destroyed in ~Impl: readers, then the agents' writers, then the participant) ----
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<idl::AgentAnnounce>> announce_writer_;
  std::unique_ptr<dds::Writer<idl::ClockAck>> ack_writer_;
  std::unique_ptr<dds::Reader<idl::MissionSpec>> mission_reader_;
  std::unique_ptr<dds::Reader<idl::AgentAnnounce>> announce_reader_;
  std::unique_ptr<dds::Reader<idl::Command>> command_reader_;
  std::unique_ptr<dds::Reader<idl::ClockFrame>> clock_reader_;
  std::unique_ptr<dds::Writer<idl::HostStates>> host_states_writer_;
  std::unique_ptr<dds::Reader<idl::HostStates>> host_states_reader_;
  /// Leader state readers by agent id, one per leader for all of the host's followers. Kept
  /// until shutdown (a promotion adds one) so that no listener is deleted while it may run;
  /// listeners hand samples only to agents that follow that leader now.
  std::map<int, std::unique_ptr<dds::Reader<idl::AgentState>>> leader_readers_;  // io thread only
  /// Real-time mode: writes the states and announces off the control thread (lockstep writes
  /// them on it).
  std::unique_ptr<StatePublisher> publisher_;
  std::unique_ptr<Ros2Publisher> ros2_;  ///< --ros2 (real time): written by the publisher thread
  /// Real-time mode: the clock offset exchange with missions' issuers, for every agent of the
  /// host (docs/agents.md "Clocks").
  std::unique_ptr<dds::TimesyncClient> timesync_;

  // ---- the io thread: creates leader readers (may block, see HostedAgent::UpdateLeaderReader) ----
  mutable std::mutex io_mu_;
  std::condition_variable io_cv_;
  std::deque<int> io_want_;
  std::set<int> io_ready_;  ///< leader ids whose reader exists (lockstep readiness)
  bool io_stop_ = false;
  std::thread io_thread_;
};

}  // namespace swarm::agent
