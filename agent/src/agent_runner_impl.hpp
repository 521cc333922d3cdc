// The agent runner's state, shared by the files that implement it (private to agent/src):
//   agent_runner.cpp     options check, core's configuration, the public facade
//   agent_endpoints.cpp  the participant and its endpoints, the io thread that makes leader readers
//   agent_inbox.cpp      what the DDS threads received, applied on the control thread
//   agent_realtime.cpp   the real-time loop: wake on the mission grid, step core to now
//   agent_lockstep.cpp   the lockstep loop: one frame of the clock topic at a time
//   agent_publish.cpp    what the agent writes: its state, its announce (health), its stats file
#pragma once

#include <spdlog/spdlog.h>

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

#include "swarm/core/agent_core.hpp"
#include "swarm/dds/agent_runner.hpp"
#include "swarm/dds/clock.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/record.hpp"
#include "swarm/dds/state_publisher.hpp"

namespace swarm::dds {
namespace detail {

using core::AgentSample;

/// CPU time of this process (user + system), seconds.
double CpuSeconds();

/// Log at most once per period per limiter (STYLE.md: logging rate-limited in the loop).
class RateLimit {
 public:
  explicit RateLimit(double period_s) : period_ns_(static_cast<std::int64_t>(period_s * 1e9)) {}
  bool operator()() {
    const std::int64_t now = MonoNs();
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
  bool leads = false;  ///< role leader, status flying
};

struct LeaderMsg {
  AgentSample s{};
  std::uint64_t mission_id = 0;
  std::int64_t stamp_ns = 0;
};

constexpr std::size_t kMaxPendingLeaderSamples = 64;

}  // namespace detail

struct AgentRunner::Impl {
  using AgentSample = core::AgentSample;
  using Announced = detail::Announced;
  using LeaderMsg = detail::LeaderMsg;
  using RateLimit = detail::RateLimit;

  explicit Impl(const AgentOptions& o);
  ~Impl();

  int Run(const std::atomic<bool>& stop);
  int RunRealtime(const std::atomic<bool>& stop);
  int RunLockstep(const std::atomic<bool>& stop);

  // Inbox handling (control thread).
  void Drain();
  void ApplyMission(const idl::MissionSpec& spec);
  void ApplyCommand(const CommandMessage& c);
  void UpdateLeaderReader();
  void IoLoop();
  void CreateLeaderReader(int agent_id);  // io thread
  void ReportLeaderLoss();
  [[nodiscard]] double MissionTime(std::int64_t mono_ns) const {
    return static_cast<double>(mono_ns - mono0_ns_) * 1e-9;
  }
  [[nodiscard]] std::uint64_t DeadlineMisses() const {
    return deadline_misses_before_ + core_->leader_stale_episodes();
  }
  // Real-time stepping.
  void StepTo(double t_target_s);
  const AgentSample* NextLeaderSample(double t_s, double t_target_s);
  void Publish(const AgentSample& s);
  void WaitForLeaderCatchUp(double t_target_s);
  bool FrameDueLocked() const;  // in_.mu held
  void Announce();
  AgentHealth Health() const;
  void WriteStats();
  core::AgentConfig ConfigFor(const core::Mission* m) const;

  AgentOptions opt_;
  StateTiming timing_;
  std::int64_t period_ns_;
  std::int64_t boot_mono_ns_;
  std::int64_t boot_real_ns_;
  double boot_cpu_s_;

  // ---- inbox: written by DDS listener threads, read by the control thread ----
  /// Something a DDS thread saw, logged by the control thread.
  struct Event {
    spdlog::level::level_enum level;
    std::string text;
  };
  static Event Info(std::string t) { return {spdlog::level::info, std::move(t)}; }
  static Event Warn(std::string t) { return {spdlog::level::warn, std::move(t)}; }
  struct Inbox {
    std::mutex mu;
    std::condition_variable cv;
    std::optional<idl::MissionSpec> mission;
    std::deque<CommandMessage> commands;
    std::deque<LeaderMsg> leader;
    std::map<std::uint64_t, LeaderMsg> lockstep_samples;  // by seq (lockstep mode)
    std::optional<idl::ClockFrame> clock;
    std::uint64_t leader_received = 0;
    std::uint64_t leader_malformed = 0;
    std::uint64_t leader_overflow = 0;
    std::uint32_t dds_deadline_missed = 0;
    std::vector<int> lost_agents;
    std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> announce_ids;
    /// Other agents' newest announce (replayed to the core of a new mission) and the announces
    /// received since the last Drain (forwarded to core: AgentCore::OnAgentAnnounced).
    std::map<int, Announced> announced;
    std::vector<std::pair<int, Announced>> announces;
    std::uint32_t qos_incompatible = 0;
    std::vector<Event> events;  ///< logged by the loop thread
    std::vector<std::int64_t> latency_ns;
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
  std::optional<MissionMessage> mission_;
  std::uint64_t mission_id_ = 0;
  std::int64_t mono0_ns_ = 0;          ///< monotonic time of mission time 0 (idle: boot)
  std::int64_t phase_ns_ = 0;          ///< wake offset (followers wake half a period after the leader)
  std::uint32_t losses_reported_ = 0;  ///< core's committed leader losses already reported
  int yield_reported_ = -1;            ///< core's yielded_to() already reported
  std::deque<LeaderMsg> pending_;      // leader samples not offered yet, arrival order
  std::set<std::pair<std::uint64_t, int>> reported_lost_;  // (mission, agent) marked lost
  LeaderMsg offer_{};
  bool announce_now_ = true;
  bool ready_ = false;
  std::uint64_t frame_ = 0;  // next lockstep frame
  std::int64_t last_announce_ns_ = 0;
  std::optional<SampleRecorder> recorder_;
  idl::AgentState out_state_{};

  // Health.
  std::uint64_t steps_ = 0, wakes_ = 0, overruns_ = 0;
  std::uint64_t deadline_misses_before_ = 0;  ///< holds of earlier missions (core counts this one's)
  std::uint64_t leader_received_ = 0, leader_malformed_ = 0, leader_other_mission_ = 0;
  std::uint32_t dds_deadline_missed_ = 0;
  std::uint32_t leader_losses_ = 0, missions_rejected_ = 0, qos_incompatible_ = 0;
  std::string leader_loss_cause_, last_error_;
  nlohmann::json loss_events_ = nlohmann::json::array();
  std::uint64_t verdicts_total_[6] = {};  // of earlier missions (core resets its counts)
  std::atomic<bool> count_dds_deadline_{false};
  RateLimit log_other_mission_{5.0}, log_late_{5.0}, log_write_fail_{5.0}, log_slow_{5.0}, log_waiting_{5.0};
  std::int64_t write_ns_ = 0;     ///< time spent handing the state over (lockstep: writing it) this wake
  std::int64_t work_max_ns_ = 0;  ///< longest loop iteration (wake to sleep)
  std::int64_t work_sum_ns_ = 0, write_sum_ns_ = 0;

  // ---- DDS (declared last: destroyed first, participant after its endpoints) ----
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<Writer<idl::AgentState>> state_writer_;
  std::unique_ptr<Writer<idl::AgentAnnounce>> announce_writer_;
  std::unique_ptr<Writer<idl::ClockAck>> ack_writer_;
  std::unique_ptr<Reader<idl::MissionSpec>> mission_reader_;
  std::unique_ptr<Reader<idl::AgentAnnounce>> announce_reader_;
  std::unique_ptr<Reader<idl::Command>> command_reader_;
  std::unique_ptr<Reader<idl::ClockFrame>> clock_reader_;
  /// Leader state readers by agent id. Kept until shutdown (a promotion adds one) so that no
  /// listener is deleted while it may run; listeners drop samples of a non-current leader.
  std::map<int, std::unique_ptr<Reader<idl::AgentState>>> leader_readers_;  // io thread only
  /// Real-time mode: writes the state and the announce off the control thread (lockstep
  /// writes them on it). After the writers: destroyed (stopped and joined) before them.
  std::unique_ptr<StatePublisher> publisher_;

  // ---- the io thread: creates leader readers (may block, see UpdateLeaderReader) ----
  std::mutex io_mu_;
  std::condition_variable io_cv_;
  std::optional<int> io_want_;
  bool io_stop_ = false;
  std::atomic<int> reader_for_{-1};  ///< the leader id whose reader exists (lockstep readiness)
  std::thread io_thread_;
};

}  // namespace swarm::dds
