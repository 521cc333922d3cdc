// The agent runner: its options check, the configuration it gives core, the public facade.
#include <cmath>
#include <stdexcept>

#include "agent_runner_impl.hpp"

namespace swarm::dds {

void Validate(const AgentOptions& o) {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  if (o.agent_id < 0 || o.agent_id > core::kMaxAgentId) bad("--id must be in [0, 65535]");
  if (!std::isfinite(o.rate_hz) || o.rate_hz < 1.0 || o.rate_hz > 1000.0) bad("--rate-hz must be in [1, 1000]");
  if (o.deadline_periods < 1 || o.deadline_periods > 100) bad("--deadline-periods must be in [1, 100]");
  if (o.lease_periods < 1 || o.lease_periods > 100) bad("--lease-periods must be in [1, 100]");
  if (!o.start_m.allFinite()) bad("--start-m must be finite");
  if (o.dds.domain_id < 0 || o.dds.domain_id > 232) bad("--domain must be in [0, 232]");
}

core::AgentConfig AgentRunner::Impl::ConfigFor(const core::Mission* /*m*/) const {
  core::AgentConfig cfg;  // lockstep: exactly the in-process sim's defaults
  if (opt_.mode == Mode::kRealtime) {
    // core's LeaderSupervisor owns the rule (docs/agents.md "Leader loss"); it gets the state
    // topic's deadline and lease (the QoS the readers request) and this runner's signals.
    cfg.supervision.deadline_s = timing_.deadline_s();
    cfg.supervision.lease_s = timing_.lease_s();
    cfg.supervision.first_sample_grace_s = opt_.first_sample_grace_s;
    cfg.supervision.publish_period_s = timing_.publish_period_s;
  }
  return cfg;
}

int AgentRunner::Impl::Run(const std::atomic<bool>& stop) {
  const int rc = opt_.mode == Mode::kLockstep ? RunLockstep(stop) : RunRealtime(stop);
  spdlog::info("agent {}: stopping after {} steps ({} overruns, {} deadline misses, {} leader losses)", opt_.agent_id,
               steps_, overruns_, DeadlineMisses(), leader_losses_);
  // Tell watchers we are gone before the participant disappears.
  WriteStats();
  return rc;
}

AgentRunner::AgentRunner(const AgentOptions& options) : impl_(std::make_unique<Impl>(options)) {}
AgentRunner::~AgentRunner() = default;
int AgentRunner::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }

}  // namespace swarm::dds
