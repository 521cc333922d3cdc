// In-memory bus with the same delivery model as the DDS state topic: publish period,
// latency and loss (ARCHITECTURE.md "One agent step, two transports").
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/rng.hpp"

namespace swarm::sim {

struct DeliveryModel {
  double publish_period_s = 0.001;  ///< ideal: every control step (MATH.md §7)
  double latency_s = 0.0;           ///< a sample is visible no earlier than one tick later
  double loss_probability = 0.0;
  std::uint64_t seed = 1;
  /// How long after its last delivered sample a killed agent's peers see it gone (its DDS
  /// participant's lease, dds/src/participant.cpp): promotion skips it from then on.
  double participant_lease_s = 3.0;
  /// How often every live agent announces itself (swarm_agent --announce-period-s).
  double announce_period_s = 1.0;
};

/// Validates a delivery model against the control period; throws std::invalid_argument.
void Validate(const DeliveryModel& d, double dt_s);

class InMemoryBus {
 public:
  InMemoryBus(const DeliveryModel& model, double dt_s, int max_agent_id);
  /// Offers agent `id`'s sample produced at tick k; kept if k is a publish tick and not lost.
  void Publish(std::uint64_t tick, const core::AgentSample& s);
  /// Makes every sample due by `tick` visible.
  void Deliver(std::uint64_t tick);
  /// The latest delivered sample of agent id, or nullptr.
  [[nodiscard]] const core::AgentSample* Latest(int id) const;
  /// The tick at which agent id's latest sample was delivered (only valid with Latest(id)).
  [[nodiscard]] std::uint64_t DeliveredAt(int id) const;
  [[nodiscard]] std::uint64_t period_ticks() const { return period_ticks_; }
  [[nodiscard]] std::uint64_t latency_ticks() const { return latency_ticks_; }
  [[nodiscard]] std::uint64_t lost() const { return lost_; }

 private:
  struct InFlight {
    std::uint64_t due_tick;
    core::AgentSample sample;
  };
  std::uint64_t period_ticks_, latency_ticks_;
  double loss_;
  core::Rng rng_;
  std::deque<InFlight> in_flight_;  // due ticks are non-decreasing: FIFO
  std::vector<core::AgentSample> latest_;
  std::vector<bool> has_;
  std::vector<std::uint64_t> delivered_at_;
  std::uint64_t lost_ = 0;
};

}  // namespace swarm::sim
