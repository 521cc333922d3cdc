#include "swarm/sim/bus.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace swarm::sim {

void Validate(const DeliveryModel& d, double dt_s) {
  auto bad = [](const std::string& m) { throw std::invalid_argument("delivery model: " + m); };
  if (!std::isfinite(d.publish_period_s) || d.publish_period_s < dt_s * 0.999) {
    bad("publish_period_s must be >= the control period " + std::to_string(dt_s) + " s");
  }
  if (!std::isfinite(d.latency_s) || d.latency_s < 0.0 || d.latency_s > 10.0) {
    bad("latency_s must be in [0, 10] s");
  }
  if (!std::isfinite(d.loss_probability) || d.loss_probability < 0.0 || d.loss_probability >= 1.0) {
    bad("loss_probability must be in [0, 1)");
  }
  if (!std::isfinite(d.participant_lease_s) || d.participant_lease_s < 0.0) bad("participant_lease_s must be >= 0");
  if (!std::isfinite(d.announce_period_s) || d.announce_period_s < dt_s * 0.999) {
    bad("announce_period_s must be >= the control period");
  }
}

InMemoryBus::InMemoryBus(const DeliveryModel& model, double dt_s, int max_agent_id)
    : period_ticks_(static_cast<std::uint64_t>(std::llround(model.publish_period_s / dt_s))),
      latency_ticks_(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(model.latency_s / dt_s - 1e-9)))),
      loss_(model.loss_probability),
      rng_(model.seed),
      latest_(static_cast<std::size_t>(max_agent_id + 1)),
      has_(static_cast<std::size_t>(max_agent_id + 1), false),
      delivered_at_(static_cast<std::size_t>(max_agent_id + 1), 0) {
  Validate(model, dt_s);
  if (period_ticks_ == 0) period_ticks_ = 1;
}

void InMemoryBus::Publish(std::uint64_t tick, const core::AgentSample& s) {
  if (tick % period_ticks_ != 0) return;
  if (loss_ > 0.0 && rng_.Uniform() < loss_) {
    ++lost_;
    return;
  }
  in_flight_.push_back({tick + latency_ticks_, s});
}

void InMemoryBus::Deliver(std::uint64_t tick) {
  while (!in_flight_.empty() && in_flight_.front().due_tick <= tick) {
    const core::AgentSample& s = in_flight_.front().sample;
    const auto i = static_cast<std::size_t>(s.agent_id);
    if (i < latest_.size()) {
      latest_[i] = s;
      has_[i] = true;
      delivered_at_[i] = tick;
    }
    in_flight_.pop_front();
  }
}

const core::AgentSample* InMemoryBus::Latest(int id) const {
  if (id < 0 || static_cast<std::size_t>(id) >= latest_.size() || !has_[static_cast<std::size_t>(id)]) {
    return nullptr;
  }
  return &latest_[static_cast<std::size_t>(id)];
}

std::uint64_t InMemoryBus::DeliveredAt(int id) const {
  return Latest(id) != nullptr ? delivered_at_[static_cast<std::size_t>(id)] : 0;
}

}  // namespace swarm::sim
