// Leader supervision: when a follower stops flying its leader estimate, and when it commits
// the leader's loss (ARCHITECTURE.md "Faults the design expects"; docs/agents.md "Leader
// loss"). The rule lives here, once, for both transports: the DDS agent and the in-process
// simulator only feed it signals (a sample received, the leader's liveliness lost or
// regained, an agent announcing itself, an agent gone) and AgentCore asks it at every control
// step what to do. No I/O and no clocks: every time is an argument, in mission time seconds.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string_view>
#include <vector>

namespace swarm::core {

struct LeaderSupervisionParams {
  /// Deadline of the leader estimate: older than this, the follower holds where it is instead
  /// of flying the extrapolation (reversible, counted as a stale episode).
  double deadline_s = 0.1;
  /// Lease: the loss is committed when the estimate is older than deadline + lease, or when
  /// the transport reports the leader's liveliness lost (its lease expired) and no fresh sample
  /// is in hand. 0: no hold stage, the loss is committed at the deadline.
  double lease_s = 0.0;
  /// Before the first sample of a (new) leader: how long the follower holds its position
  /// before committing the loss, unless the leader announces itself (for this mission or none)
  /// within the grace.
  double first_sample_grace_s = 5.0;
  /// Past the grace, with neither a sample nor a fresh announce of the leader: how much longer
  /// the follower keeps waiting while the transport reports the leader's participant discovered
  /// and alive (its lease not expired). Discovery of participants does not depend on endpoint
  /// discovery, which under heavy loss can take seconds to repair for the leader's state and
  /// announce writers at once. 0: not at all (the simulator, which has no discovery).
  double discovered_wait_s = 0.0;
  /// The leader's publish period: with liveliness lost, a sample older than 1.5 periods is
  /// not fresh (the next one is overdue).
  double publish_period_s = 0.001;
  /// The mission's leader joining its mission later than this (a restart) yields to another
  /// agent that leads the same mission (promoted while this one was gone).
  double late_join_s = 1.0;
};

/// Why the leader was declared lost.
enum class LeaderLossCause : std::uint8_t {
  kNone,
  kDeadlineLease,  ///< the estimate is older than deadline + lease
  kLiveliness,     ///< the leader's liveliness is lost and no fresh sample is in hand
  kNoFirstSample,  ///< no sample within the first-sample grace, and the leader does not announce itself
};
/// "", "deadline+lease", "liveliness", "timeout" (the strings the agent's health reports).
std::string_view ToString(LeaderLossCause c);

/// A committed loss, for health and logs.
struct LeaderLossEvent {
  double t_s = 0.0;               ///< the control step that committed it
  double hold_t_s = 0.0;          ///< the first step that no longer flew the estimate (the hold), or t_s
  double last_sample_t_s = -1.0;  ///< the newest accepted leader sample (-1: none)
  int lost_leader = -1;
  LeaderLossCause cause = LeaderLossCause::kNone;
};

class LeaderSupervisor {
 public:
  /// What a flying follower does at one control step.
  enum class Decision : std::uint8_t {
    kFollow,      ///< fly the leader estimate (formation law)
    kAwaitFirst,  ///< no sample of this leader yet: hold position
    kHold,        ///< the estimate is older than the deadline: hold (reversible)
    kCommit,      ///< the loss is committed: apply the mission's policy (event() says why)
  };

  explicit LeaderSupervisor(const LeaderSupervisionParams& p = {});

  /// A new mission: this agent's mission id (0: none) and the mission time it joined at
  /// (0: at the start; later: a late join or restart). `leads` if it is the mission's leader;
  /// `mission_leader`: the leader the mission names (-1: not known).
  void StartMission(std::uint64_t mission_id, double joined_at_s, bool leads, int mission_leader = -1);
  /// A (new) leader is awaited from mission time t (the start, a late join, a promotion):
  /// its first sample is waited for up to the grace; what was known of the old one is dropped.
  void Await(int leader_id, double t_s);

  // ---- the transport's signals ----
  /// The transport has received a sample of the current leader stamped sample_t_s (at mission
  /// time t_s; it may be offered to the estimator only later). Proves the leader alive.
  void OnSampleReceived(double sample_t_s, double t_s);
  /// The leader's state topic lost liveliness at mission time t_s (no writer asserted it
  /// within the lease).
  void OnLivelinessLost(double t_s);
  void OnLivelinessRegained();
  /// What an announce asks of this agent (OnAnnounce).
  enum class AnnounceAction : std::uint8_t {
    kNone,
    kYield,   ///< this late-joined leader hovers: another agent leads its mission
    kFollow,  ///< this late-joined follower follows the announcer: a leader promoted meanwhile
  };
  /// Another agent announced itself (id, its mission id, whether it flies as a leader).
  /// kYield if this agent, a late-joined leader, must yield to it (then it no longer counts as
  /// late); kFollow if this agent, a late-joined follower, must follow it: it leads this
  /// mission and is neither the current leader nor the one the mission names, so it was
  /// promoted while this agent was gone (docs/reliability.md "A rejoining follower").
  AnnounceAction OnAnnounce(int agent_id, std::uint64_t mission_id, bool leads, double t_s);
  /// Another agent is gone (its participant left): it no longer announces itself.
  void OnAgentGone(int agent_id);
  /// Another agent's participant is discovered and alive (until OnAgentGone).
  void OnAgentDiscovered(int agent_id);

  /// The decision at control step t, after this step's sample was offered to the estimator.
  Decision Evaluate(double t_s, bool has_sample, double last_sample_t_s);

  [[nodiscard]] const LeaderSupervisionParams& params() const { return p_; }
  [[nodiscard]] int leader_id() const { return leader_id_; }
  /// True while the follower keeps waiting for a first sample past the grace because its
  /// leader announces itself (the transport may log it).
  [[nodiscard]] bool waiting_on_announced_leader() const { return waiting_announced_; }
  /// True while it keeps waiting past the grace, without announces, because the leader's
  /// participant is discovered (params().discovered_wait_s).
  [[nodiscard]] bool waiting_on_discovered_leader() const { return waiting_discovered_; }
  /// Times the estimate went older than the deadline (holds, resumed or committed).
  [[nodiscard]] std::uint32_t stale_episodes() const { return stale_episodes_; }
  [[nodiscard]] bool late_leader() const { return late_; }
  [[nodiscard]] bool late_follower() const { return late_follower_; }
  /// The latest committed loss, and how many there were in this mission.
  [[nodiscard]] const LeaderLossEvent& event() const { return event_; }
  [[nodiscard]] std::uint32_t losses() const { return losses_; }

 private:
  struct Announce {
    std::uint64_t mission_id;
    bool leads;
    double t_s;
  };
  [[nodiscard]] bool LeaderAnnounces(double t_s) const;
  [[nodiscard]] bool LeaderDiscovered(double t_s) const;

  LeaderSupervisionParams p_;
  std::uint64_t mission_id_ = 0;
  bool late_ = false;           ///< a leader that joined late
  bool late_follower_ = false;  ///< a follower that joined late
  int mission_leader_ = -1;
  int leader_id_ = -1;
  double waiting_since_t_ = 0.0;
  double newest_received_t_ = -1e300;  ///< newest stamp received of the current leader
  bool liveliness_lost_ = false;
  double liveliness_lost_t_ = 0.0;
  bool holding_ = false;
  double hold_since_t_ = 0.0;
  bool waiting_announced_ = false;
  bool waiting_discovered_ = false;
  std::uint32_t stale_episodes_ = 0;
  std::uint32_t losses_ = 0;
  LeaderLossEvent event_{};
  /// Other agents' newest announce, by id (changed outside Step only). A map: a host of K agents
  /// in a swarm of N applies about N announces per period to each of its K cores.
  std::map<int, Announce> roster_;
  /// Agents whose participant is discovered and alive (changed outside Step only).
  std::set<int> discovered_;
};

}  // namespace swarm::core
