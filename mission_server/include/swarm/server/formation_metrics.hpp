// Live flight metrics of one mission from the state samples the server receives (MATH.md §9),
// in the schema of swarm_sim's metrics.json (core::RunMetrics). The leader's error is its
// tracking error p - p_ref; a follower's is its formation error against the *actual* leader:
// p_F - p_slot, with p_slot = core::SlotKinematicsOf(leader state at the follower's sample time, the
// mission's formation frame at that time (core::MissionFrameYaw), slot) and the leader state
// interpolated between the leader's samples that bracket that time (followers publish half a
// period after the leader). A follower sample therefore waits until the leader's next sample
// arrives, or until `horizon_s` has passed without one (then the leader state is extrapolated,
// or, with no leader sample near, the follower's own estimate error_m is used). The closest
// approach between the agents (`separation`, per agent `min_separation_m`) comes from a
// SeparationWatch fed with every accepted sample.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/metrics.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/trajectory.hpp"
#include "swarm/server/separation_watch.hpp"

namespace swarm::server {

/// Check's verdicts: kAccepted, kUnknownAgent, kNonFinite, kDuplicate (not newer than the
/// agent's last sample).
using core::SampleVerdict;

struct ProcessedSample {
  core::AgentSample s{};
  core::Vec3 error_m = core::Vec3::Zero();  ///< leader: p - p_ref; follower: against the actual leader
  bool against_leader = false;              ///< follower error computed from the leader's samples
  std::int64_t stamp_ns = 0;                ///< the agent's publish time, passed through
};

class FormationMetrics {
 public:
  /// horizon_s: how long a follower sample waits for the leader's next sample.
  explicit FormationMetrics(const core::Mission& mission, double horizon_s = 0.25);

  /// Checks a received sample (known agent, finite state, seq newer than the last). Only an
  /// accepted sample may be passed to Add.
  SampleVerdict Check(const core::AgentSample& s) const;
  /// Adds an accepted sample; appends every sample whose error became known to `out`, each
  /// agent's in order.
  void Add(const core::AgentSample& s, std::int64_t stamp_ns, std::vector<ProcessedSample>& out);
  /// Completes follower samples that waited longer than the horizon behind the newest
  /// sample time seen (or all of them with force).
  void Flush(bool force, std::vector<ProcessedSample>& out);
  /// A later revision of the mission (its events appended, core::IsRevisionOf): the slot
  /// schedules follow the new events from now on.
  void ApplyRevision(const core::Mission& revised);
  /// Also feeds a sample whose error is already known (a recorded log being resumed).
  void AddProcessed(const ProcessedSample& p);

  /// The separation episodes that started or ended since the last call (SeparationWatch).
  void TakeSeparationEpisodes(std::vector<core::SeparationEpisode>& out) { separation_.TakeEpisodes(out); }
  [[nodiscard]] const SeparationWatch& separation() const { return separation_; }

  /// Metrics so far. wall_time_s: mission wall time; agent_steps_per_s from the samples' seq.
  [[nodiscard]] core::RunMetrics Result(double wall_time_s) const;
  /// Mission time of the newest processed sample of each agent (absent: none yet).
  [[nodiscard]] const std::map<int, double>& progress() const { return progress_; }
  [[nodiscard]] std::uint64_t processed() const { return processed_; }

 private:
  struct Agent {
    int id = 0;
    std::size_t index = 0;  ///< into metrics_
    const core::SlotSpec* slot = nullptr;
    core::SlotSchedule schedule;  ///< the slot over the mission's events (docs/missions.md "events")
    std::int64_t last_seq = -1;
    std::deque<core::LeaderPoint> history;  ///< the last ~2 s, for followers of this agent
    std::deque<std::pair<core::AgentSample, std::int64_t>>
        waiting;  ///< follower samples (and stamps) waiting for their leader
  };

  void Drain(Agent& follower, bool force, std::vector<ProcessedSample>& out);
  void Record(const ProcessedSample& p);

  core::Mission mission_;
  core::Trajectory traj_;  ///< the mission's reference (the "reference" formation frame)
  double horizon_s_;
  std::map<int, Agent> agents_;
  std::vector<core::ErrorMetrics> metrics_;
  SeparationWatch separation_;
  std::map<int, double> progress_;
  double newest_t_s_ = -1e300;
  std::uint64_t processed_ = 0;
};

}  // namespace swarm::server
