// The agent step shared by the DDS agent process and the in-process simulator
// (ARCHITECTURE.md "One agent step, two transports"): own plant + flight controller +
// formation law + the latest leader sample. No I/O, no clocks, no allocation in Step().
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/controller.hpp"
#include "swarm/core/formation.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/leader_supervisor.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/core/safety_filter.hpp"
#include "swarm/core/trajectory.hpp"

namespace swarm::core {

/// The control period every agent flies (= RK4 step h, MATH.md §5 numerics): the default of
/// AgentConfig::dt_s, which the DDS agents keep; the server writes it into metrics and logs.
inline constexpr double kControlPeriod_s = 0.001;

struct AgentConfig {
  double dt_s = kControlPeriod_s;  ///< control period
  int plant_substeps = 1;          ///< RK4 steps per control period
  /// Leader supervision (hold at the deadline, commit at deadline + lease or on lost
  /// liveliness, the first-sample grace; LeaderSupervisor). The defaults are the simulator's:
  /// no hold stage, the loss committed at 0.1 s; the DDS agent sets its deadline and lease.
  LeaderSupervisionParams supervision{};
  double land_speed_m_s = 0.5;
  LeaderEstimatorParams estimator{};
  QuadrotorParams nominal{};  ///< what the controller believes
  CommandLimits limits{};
  /// Feed a moving slot's rate and acceleration forward (MATH.md §7 "Formation changes"); off
  /// only to measure what they buy (docs/controllers.md "Transition tracking").
  bool slot_rate_terms = true;
};

/// A neighbour sample older than this is not extrapolated: it is an obstacle at its last
/// position that does not give way (MATH.md §11 "Neighbours").
inline constexpr double kNeighborMaxAge_s = 0.1;

/// How an agent joined its mission (the transport knows; the simulator starts every agent at 0).
struct MissionJoin {
  std::uint64_t mission_id = 0;  ///< the mission's id on the transport (0: none)
  double joined_at_s = 0.0;      ///< mission time at which it joined (> 0: late join, restart)
  std::uint32_t revision = 0;    ///< the revision of the mission it joined with (0: as submitted)
};

/// What ApplyRevision did with a revision.
enum class RevisionOutcome : std::uint8_t {
  kApplied,
  kStale,      ///< revision not higher than the one flown (ignored)
  kMismatch,   ///< not the flown mission with events appended (ignored)
  kNoMission,  ///< no mission flown (ignored)
};

class AgentCore {
 public:
  /// An idle agent hovering at `start_W` until it gets a mission.
  AgentCore(int agent_id, const Vec3& start_W, const AgentConfig& cfg = {});

  /// Takes a (validated) mission: role and slot come from it, mission time restarts at 0.
  /// With place_at_start the plant is reset to the mission's start position for this agent
  /// (simulated agents are "placed" like the paper's initial conditions, MATH.md §8).
  /// Throws std::invalid_argument if agent_id is not in the mission.
  /// `join`: a late joiner awaits its leader's first sample from the time it joined, and a
  /// leader that joined late yields to one promoted meanwhile (LeaderSupervisor).
  void SetMission(const Mission& mission, bool place_at_start = true, const MissionJoin& join = {});
  /// Takes a later revision of the mission it flies (ARCHITECTURE.md "Missions change in
  /// flight"): `m` must be the flown mission with events appended (IsRevisionOf) and `revision`
  /// higher than the flown one. Only the slot schedules change: mission time, plant state,
  /// leader supervision, role and leader stay. Anything else is ignored and counted
  /// (revisions_rejected). Not inside Step (it allocates).
  RevisionOutcome ApplyRevision(const Mission& m, std::uint32_t revision);
  /// Drops the mission and hovers where it is.
  void ClearMission();

  /// One control period at the current time t. `leader` is the latest sample received from
  /// the leader (nullptr if none); it is validated and extrapolated by its age.
  /// `neighbors`: the latest samples of other agents of the mission (any order, nullptr and
  /// this agent's own allowed), for the safety filter when the mission turns it on: the nearest
  /// safety.avoidance.max_neighbors within radius_m are kept, ties by id (MATH.md §11).
  /// Returns the sample of the state at t (with the command computed at t), then advances
  /// the plant to t + dt.
  const AgentSample& Step(const AgentSample* leader, std::span<const AgentSample* const> neighbors = {});

  // ---- the transport's signals (ARCHITECTURE.md "Faults the design expects"): the DDS agent
  // and the simulator feed the same ones; LeaderSupervisor owns the rule. t_s: mission time.
  /// A sample of the current leader, stamped sample_t_s, was received (it may be offered to
  /// Step only later). Ignored unless this agent follows `leader_id`.
  void OnLeaderSampleReceived(int leader_id, double sample_t_s, double t_s);
  /// The current leader's state topic lost liveliness at t_s, or regained it.
  void OnLeaderLivelinessLost(int leader_id, double t_s);
  void OnLeaderLivelinessRegained(int leader_id);
  /// Another agent announced itself: its mission id and whether it flies as a leader. A
  /// late-joined leader of the same mission hovers (yields) when another one leads it; a
  /// late-joined follower follows an agent that leads its mission in place of the leader the
  /// mission names (promoted while this one was gone).
  void OnAgentAnnounced(int agent_id, std::uint64_t mission_id, bool leads, double t_s);
  /// Marks another agent as gone, so that promotion skips it (and it no longer announces).
  void MarkAgentLost(int agent_id);
  /// Another agent's participant is discovered and alive (until MarkAgentLost): a leader not
  /// heard from yet is awaited longer (LeaderSupervisionParams::discovered_wait_s).
  void OnAgentDiscovered(int agent_id);
  /// Which process another agent runs in (any key that tells processes apart; the DDS agent
  /// uses its participant's GUID prefix). Agents of one process share its fate: a committed
  /// loss of the leader marks every mission agent of the leader's process lost too, before
  /// promotion picks the next follower (docs/agents.md "Agent hosts"). Without it every agent
  /// is its own process.
  void OnAgentProcess(int agent_id, std::uint64_t process);
  /// Makes `new_leader_id` the leader (promotion): if it is this agent, it takes over the
  /// trajectory from where it is; otherwise this agent re-slots on the new leader.
  void PromoteLeader(int new_leader_id);
  /// Aborts: hovers where it is (abort) or lands (land).
  void CommandHover();
  void CommandLand();

  [[nodiscard]] int id() const { return id_; }
  [[nodiscard]] double time_s() const { return t_; }
  [[nodiscard]] AgentRole role() const { return role_; }
  [[nodiscard]] AgentStatus status() const { return status_; }
  [[nodiscard]] int leader_id() const { return leader_id_; }
  /// The revision of the mission flown (0: as submitted).
  [[nodiscard]] std::uint32_t revision() const { return revision_; }
  [[nodiscard]] std::uint32_t revisions_rejected() const { return revisions_rejected_; }
  [[nodiscard]] bool has_mission() const { return mission_.has_value(); }
  [[nodiscard]] const std::optional<Mission>& mission() const { return mission_; }
  [[nodiscard]] const PlantVector& plant_state() const { return x_; }
  [[nodiscard]] const QuadrotorParams& true_params() const { return true_prm_; }
  [[nodiscard]] const FlightController& controller() const { return ctrl_; }
  [[nodiscard]] const FormationLaw& formation() const { return formation_; }
  [[nodiscard]] const LeaderEstimator& leader_estimator() const { return estimator_; }
  [[nodiscard]] const FlightReference& reference() const { return ref_; }
  /// The mission's reference trajectory at mission time t_s (held, at rest, from the end on;
  /// without the offset a promoted leader adds).
  [[nodiscard]] TrajectoryPoint ReferenceAt(double t_s) const;
  /// The frame of the slot offsets at mission time t_s for a leader in state `leader`
  /// (Mission::formation_frame, MATH.md §7 "The formation frame").
  [[nodiscard]] FrameYaw FormationFrameAt(const LeaderEstimate& leader, double t_s) const;
  [[nodiscard]] LeaderLossCause leader_loss_cause() const { return loss_cause_; }
  [[nodiscard]] const LeaderSupervisor& supervisor() const { return supervisor_; }
  /// The latest committed leader loss and how many were committed (LeaderSupervisor).
  [[nodiscard]] const LeaderLossEvent& leader_loss() const { return supervisor_.event(); }
  [[nodiscard]] std::uint32_t leader_losses() const { return supervisor_.losses(); }
  /// The agent this late-joined leader yielded to (hovering), or -1.
  [[nodiscard]] int yielded_to() const { return yielded_to_; }
  /// The promoted leader this late-joined follower adopted from the announces, or -1.
  [[nodiscard]] int adopted_leader() const { return adopted_leader_; }
  /// True while a flying follower holds because its leader estimate is older than the
  /// deadline (AgentConfig::supervision).
  [[nodiscard]] bool leader_stale() const { return leader_stale_; }
  /// Times the leader estimate went stale (each a hold, resumed or committed as a loss).
  [[nodiscard]] std::uint32_t leader_stale_episodes() const { return supervisor_.stale_episodes(); }
  [[nodiscard]] std::uint32_t leader_samples_rejected() const { return estimator_.rejected(); }
  /// Whether this agent runs the safety filter at this step (a mission with avoidance or a
  /// geofence, flying or done).
  [[nodiscard]] bool avoiding() const;
  [[nodiscard]] const SafetyStats& safety_stats() const { return safety_; }
  /// The neighbours the filter constrained against at the last step, nearest first.
  [[nodiscard]] std::span<const NeighborState> neighbors() const {
    return {nbr_.data(), static_cast<std::size_t>(safety_.neighbors)};
  }
  /// Counts of samples rejected by verdict (index = SampleVerdict).
  [[nodiscard]] const std::array<std::uint32_t, kEstimatorVerdictCount>& verdict_counts() const { return verdicts_; }

 private:
  void ApplyLeaderLoss(LeaderLossCause cause);
  void HoldHere(AgentStatus status);
  FlightReference ComputeReference(const AgentSample* leader);
  /// Fills nbr_ from `neighbors` (nearest first within the radius); returns how many.
  int SelectNeighbors(std::span<const AgentSample* const> neighbors);

  int id_;
  AgentConfig cfg_;
  QuadrotorParams true_prm_;
  PlantVector x_;
  WindField wind_;
  FlightController ctrl_;
  std::optional<Mission> mission_;
  Trajectory traj_;
  Vec3 traj_offset_W_ = Vec3::Zero();
  FormationLaw formation_;
  SlotSchedule my_slot_;      ///< this follower's slot over the mission's events
  SlotSchedule leader_slot_;  ///< the current leader's (zero unless promoted from a slot)
  LeaderEstimator estimator_;
  LeaderSupervisor supervisor_;
  AgentRole role_ = AgentRole::kIdle;
  AgentStatus status_ = AgentStatus::kIdle;
  int leader_id_ = -1;
  std::vector<int> lost_ids_;                ///< agents known to be gone (skipped by promotion)
  std::map<int, std::uint64_t> process_of_;  ///< OnAgentProcess (kept across missions)
  Vec3 hold_W_ = Vec3::Zero();
  double land_start_t_ = 0.0;
  double hold_yaw_ = 0.0;
  double t_ = 0.0;
  std::uint64_t step_ = 0;
  FlightReference ref_{};
  AgentSample sample_{};
  LeaderLossCause loss_cause_ = LeaderLossCause::kNone;
  bool leader_stale_ = false;
  int yielded_to_ = -1;
  int adopted_leader_ = -1;
  std::array<std::uint32_t, kEstimatorVerdictCount> verdicts_{};
  std::uint32_t revision_ = 0;
  std::uint32_t revisions_rejected_ = 0;
  Geofence fence_{};
  std::array<NeighborState, SafetyFilter::kMaxNeighbors> nbr_{};
  SafetyStats safety_{};
  bool safety_was_active_ = false;
};

}  // namespace swarm::core
