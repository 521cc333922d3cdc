// Lockstep against the in-process simulator: every sample the agents recorded compared with
// swarm_sim's sample of the same agent and seq, under the same delivery model (publish period
// 0.01 s, one-sample delay). Used by the lockstep tests and swarm_bench_dds_lockstep. No gtest.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>

#include "agent_harness.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::test {

struct AgentComparison {
  std::size_t rows = 0;      ///< samples the agent recorded
  std::size_t compared = 0;  ///< of those, samples the simulator has too (same agent, same seq)
  std::size_t time_mismatches = 0;
  double worst_m = 0.0;    ///< largest |p_dds - p_sim|
  double worst_t_s = NAN;  ///< at this mission time
};

/// The samples one lockstep agent publishes in `m` with frames of `period_steps` 1 ms steps.
inline std::size_t ExpectedLockstepSamples(const core::Mission& m, int period_steps = 10) {
  return static_cast<std::size_t>(std::llround(m.duration_s / 0.001)) / static_cast<std::size_t>(period_steps) + 1;
}

/// Runs swarm_sim's delivery model for lockstep and compares every agent's record in `swarm`.
inline std::map<int, AgentComparison> CompareLockstepWithSim(const core::Mission& m, const Swarm& swarm) {
  sim::SimOptions o;
  o.delivery.publish_period_s = 0.01;
  o.delivery.latency_s = 0.01;
  o.log_period_s = 0.01;
  const sim::SimResult ref = sim::Simulation(m, o).Run();
  std::map<std::pair<int, std::uint32_t>, const core::AgentSample*> by_key;
  for (const auto& r : ref.recording.records) by_key[{r.s.agent_id, r.s.seq}] = &r.s;
  std::map<int, AgentComparison> out;
  for (int id : m.AgentIds()) {
    AgentComparison& c = out[id];
    const auto rows = agent::ReadRecord(swarm.Record(id));
    c.rows = rows.size();
    for (const auto& row : rows) {
      auto it = by_key.find({id, row.s.seq});
      if (it == by_key.end()) continue;
      ++c.compared;
      if (row.s.t_s != it->second->t_s) ++c.time_mismatches;
      const double d = (row.s.p_W - it->second->p_W).norm();
      if (d > c.worst_m) {
        c.worst_m = d;
        c.worst_t_s = row.s.t_s;
      }
    }
  }
  return out;
}

}  // namespace swarm::test
