// The closest approach of a running mission's agents, live (docs/server.md "Separation"):
// core::SeparationMonitor fed with each agent's newest state sample. It is evaluated once per
// publish period of mission time (the agents' 100 Hz): when the first sample of a later period
// arrives, on the newest position of every agent whose newest sample is at most `stale_s`
// older than the newest one (a silent agent drops out, as a killed one does in swarm_sim), so
// the positions compared are those of one period (the leader and its followers, which publish
// half a period later, alike). Only samples within the mission (0 <= t_s < duration) count. Roles do not enter: a
// promoted leader and re-slotted followers are watched as before.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/separation_monitor.hpp"

namespace swarm::server {

class SeparationWatch {
 public:
  /// An evaluation stands for the time since the previous one, at most this many periods
  /// (a longer gap in the samples is not counted as time below the minimum).
  static constexpr int kMaxStepsPerEvaluation = 3;

  SeparationWatch(const core::Mission& mission, double period_s = 0.01, double stale_s = 0.5);

  /// A sample the metrics accepted (newer than its agent's last one). With quiet, the
  /// episodes it starts or ends are not reported (a flight log being resumed).
  void Add(const core::AgentSample& s, bool quiet = false);
  /// The episodes that started or ended since the last call, in order.
  void TakeEpisodes(std::vector<core::SeparationEpisode>& out);

  [[nodiscard]] const core::SeparationSummary& Result() const { return mon_.Result(); }
  [[nodiscard]] std::vector<core::SeparationEpisode> Active() const { return mon_.Active(); }
  [[nodiscard]] std::uint64_t evaluations() const { return evaluations_; }

 private:
  void Evaluate(std::int64_t steps, bool quiet);

  std::vector<int> ids_;
  std::map<int, std::size_t> index_;
  std::vector<core::Vec3> p_;
  std::vector<double> t_;
  std::vector<bool> have_, alive_;
  core::SeparationMonitor mon_;
  double period_s_, stale_s_, duration_s_;
  bool dirty_ = false;     ///< samples since the last evaluation
  std::int64_t step_ = 0;  ///< the period of the newest sample
  std::uint64_t evaluations_ = 0;
  std::vector<core::SeparationEpisode> pending_, scratch_;
};

}  // namespace swarm::server
