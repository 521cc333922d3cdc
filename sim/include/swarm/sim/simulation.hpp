// The in-process swarm: N AgentCore steps over an InMemoryBus. Deterministic: the same
// mission, options and seeds give identical results.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "swarm/core/agent_core.hpp"
#include "swarm/core/metrics.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/sim/bus.hpp"

namespace swarm::sim {

/// Stops an agent (as kill -9 would): it no longer steps or publishes from t_s on.
struct KillEvent {
  int agent_id = 0;
  double t_s = 0.0;
};

/// Starts a killed agent again at t_s (as its restarted process would, docs/reliability.md):
/// a new agent on the ground at its mission start, which joins the mission at t_s and flies to
/// its slot from there. It must follow a kill of the same agent.
using RestartEvent = KillEvent;

struct SimOptions {
  DeliveryModel delivery{};
  double log_period_s = 0.01;  ///< telemetry rate of the recording (100 Hz)
  core::AgentConfig agent{};
  std::vector<KillEvent> kills;
  std::vector<RestartEvent> restarts;  ///< at most one per agent, after its kill
  bool record = true;
};

void Validate(const SimOptions& o, const core::Mission& m);

/// One logged sample: what the agent published plus the error measured against the truth
/// (leader: p - p_ref; follower: formation error against the actual leader, MATH.md §7/§9).
struct TelemetryRecord {
  core::AgentSample s{};
  core::Vec3 true_error_m = core::Vec3::Zero();
};

struct FlightRecording {
  core::Mission mission{};
  double dt_s = 0.001;
  double log_period_s = 0.01;
  std::vector<int> agent_ids;            ///< leader first, then slots in order
  std::vector<TelemetryRecord> records;  ///< time-ordered; per tick in agent_ids order
  /// CLOCK_REALTIME of mission time 0 [ns] (the flight log's start_unix_ns); 0: unknown.
  std::int64_t start_unix_ns = 0;
};

/// A leader loss an agent committed (core's LeaderSupervisor), with what it did about it.
struct LeaderLossRecord {
  int agent_id = 0;
  core::LeaderLossEvent event{};
  core::AgentRole role = core::AgentRole::kIdle;  ///< after the policy was applied
  core::AgentStatus status = core::AgentStatus::kIdle;
  int new_leader = -1;  ///< the agent it follows now, or its own id if it was promoted
};

struct SimResult {
  core::RunMetrics metrics{};
  FlightRecording recording{};
  std::uint64_t bus_samples_lost = 0;
  std::vector<LeaderLossRecord> leader_losses;  ///< in the order they were committed
};

class Simulation {
 public:
  Simulation(const core::Mission& mission, const SimOptions& options);
  /// Runs the whole mission. `progress` (optional) is called with the fraction done.
  SimResult Run(const std::function<void(double)>& progress = {});

 private:
  core::Mission mission_;
  SimOptions opt_;
};

}  // namespace swarm::sim
