// The agent step shared by the DDS agent process and the in-process simulator
// (ARCHITECTURE.md "One agent step, two transports"): own plant + flight controller +
// formation law + the latest leader sample. No I/O, no clocks, no allocation in Step().
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/controller.hpp"
#include "swarm/core/formation.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/core/trajectory.hpp"

namespace swarm::core {

struct AgentConfig {
  double dt_s = 0.001;            ///< control period (= RK4 step h, MATH.md §5 numerics)
  int plant_substeps = 1;         ///< RK4 steps per control period
  double leader_timeout_s = 0.1;  ///< leader declared lost after this age without a sample
  /// Deadline of the leader estimate (ARCHITECTURE.md "Faults": a follower never flies a stale
  /// estimate for longer than the deadline). Older than this, a flying follower holds where it
  /// is instead of following the extrapolated estimate; a fresh sample resumes the formation
  /// law from where the vehicle is. The loss is committed (policy applied) only at
  /// leader_timeout_s or by NotifyLeaderLost. Equal to leader_timeout_s: no hold stage.
  double leader_stale_s = 0.1;
  /// Before the first sample of a (new) leader: how long a follower holds its position while
  /// discovery completes (DDS endpoint discovery can take seconds) before declaring it lost.
  double first_sample_timeout_s = 5.0;
  double land_speed_m_s = 0.5;
  LeaderEstimatorParams estimator{};
  QuadrotorParams nominal{};  ///< what the controller believes
  CommandLimits limits{};
};

/// Why the leader was declared lost (for health reporting).
enum class LeaderLossCause : std::uint8_t { kNone, kTimeout, kNotified };

class AgentCore {
 public:
  /// An idle agent hovering at `start_W` until it gets a mission.
  AgentCore(int agent_id, const Vec3& start_W, const AgentConfig& cfg = {});

  /// Takes a (validated) mission: role and slot come from it, mission time restarts at 0.
  /// With place_at_start the plant is reset to the mission's start position for this agent
  /// (simulated agents are "placed" like the paper's initial conditions, MATH.md §8).
  /// Throws std::invalid_argument if agent_id is not in the mission.
  void SetMission(const Mission& mission, bool place_at_start = true);
  /// Drops the mission and hovers where it is.
  void ClearMission();

  /// One control period at the current time t. `leader` is the latest sample received from
  /// the leader (nullptr if none); it is validated and extrapolated by its age.
  /// Returns the sample of the state at t (with the command computed at t), then advances
  /// the plant to t + dt.
  const AgentSample& Step(const AgentSample* leader);

  /// Transport-level loss detection (DDS liveliness/deadline); applies the mission policy.
  void NotifyLeaderLost();
  /// Marks another agent as gone, so that promotion skips it.
  void MarkAgentLost(int agent_id);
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
  [[nodiscard]] bool has_mission() const { return mission_.has_value(); }
  [[nodiscard]] const std::optional<Mission>& mission() const { return mission_; }
  [[nodiscard]] const PlantVector& plant_state() const { return x_; }
  [[nodiscard]] const QuadrotorParams& true_params() const { return true_prm_; }
  [[nodiscard]] const FlightController& controller() const { return ctrl_; }
  [[nodiscard]] const FormationLaw& formation() const { return formation_; }
  [[nodiscard]] const LeaderEstimator& leader_estimator() const { return estimator_; }
  [[nodiscard]] const FlightReference& reference() const { return ref_; }
  [[nodiscard]] LeaderLossCause leader_loss_cause() const { return loss_cause_; }
  /// True while a flying follower holds because its leader estimate is older than
  /// AgentConfig::leader_stale_s.
  [[nodiscard]] bool leader_stale() const { return leader_stale_; }
  /// Times the leader estimate went stale (each a hold, resumed or committed as a loss).
  [[nodiscard]] std::uint32_t leader_stale_episodes() const { return stale_episodes_; }
  [[nodiscard]] std::uint32_t leader_samples_rejected() const { return estimator_.rejected(); }
  /// Counts of samples rejected by verdict (index = SampleVerdict).
  [[nodiscard]] const std::array<std::uint32_t, 6>& verdict_counts() const { return verdicts_; }

 private:
  void ApplyLeaderLoss(LeaderLossCause cause);
  void HoldHere(AgentStatus status);
  FlightReference ComputeReference(const AgentSample* leader);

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
  LeaderEstimator estimator_;
  AgentRole role_ = AgentRole::kIdle;
  AgentStatus status_ = AgentStatus::kIdle;
  int leader_id_ = -1;
  std::vector<int> lost_ids_;  ///< agents known to be gone (skipped by promotion)
  Vec3 hold_W_ = Vec3::Zero();
  double land_start_t_ = 0.0;
  double hold_yaw_ = 0.0;
  double t_ = 0.0;
  double waiting_since_t_ = 0.0;
  std::uint64_t step_ = 0;
  FlightReference ref_{};
  AgentSample sample_{};
  LeaderLossCause loss_cause_ = LeaderLossCause::kNone;
  bool leader_stale_ = false;
  std::uint32_t stale_episodes_ = 0;
  std::array<std::uint32_t, 6> verdicts_{};
};

}  // namespace swarm::core
