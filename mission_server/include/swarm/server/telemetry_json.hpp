// The SSE wire format of telemetry (docs/api.md "Telemetry events"): a batch is
//   id: <seq>\nevent: telemetry\ndata: {"seq":..,"t_s":..,"mission_id":..,"agents":[...]}\n\n
// with each agent's latest state, formation error and controller status. The same writer
// serves live batches and flight-log replays.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/agent_sample.hpp"

namespace swarm::server {

struct BatchAgent {
  core::AgentSample s{};
  double error_m = 0.0;       ///< |formation error| against the actual leader (leader: |p - p_ref|)
  std::int64_t stamp_ns = 0;  ///< CLOCK_REALTIME when the agent published the sample (0: unknown)
  bool stale = false;         ///< no newer sample for a while: shown with status "lost"
};

/// The data line of a telemetry batch. mission_id "" is written as null.
std::string TelemetryBatchJson(std::uint64_t seq, double t_s, std::string_view mission_id, std::int64_t built_real_ns,
                               const std::vector<BatchAgent>& agents);
/// "id: ..\nevent: ..\ndata: ..\n\n" (no id line for id 0). `data` must be one line.
std::string SseText(std::uint64_t id, std::string_view event, std::string_view data);

}  // namespace swarm::server
