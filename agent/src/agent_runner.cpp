// The agent runner: its options check, the configuration it gives core, the host's run and
// the public facade.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "agent_runner_impl.hpp"
#include "swarm/agent/id_list.hpp"

namespace swarm::agent {

std::vector<int> HostedIds(const AgentOptions& o) {
  return o.agent_ids.empty() ? std::vector<int>{o.agent_id} : o.agent_ids;
}

std::string PathForAgent(const std::string& path, int agent_id) {
  std::string out = path;
  const std::string id = std::to_string(agent_id);
  for (auto at = out.find("{id}"); at != std::string::npos; at = out.find("{id}", at + id.size())) {
    out.replace(at, 4, id);
  }
  return out;
}

void Validate(const AgentOptions& o) {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  const std::vector<int> ids = HostedIds(o);
  for (int id : ids) {
    if (id < 0 || id > core::kMaxAgentId) {
      bad("agent id " + std::to_string(id) + " is outside [0, " + std::to_string(core::kMaxAgentId) + "]");
    }
  }
  if (!std::is_sorted(ids.begin(), ids.end()) || std::adjacent_find(ids.begin(), ids.end()) != ids.end()) {
    bad("--ids must be ascending and unique");
  }
  if (ids.size() > static_cast<std::size_t>(core::kMaxAgents)) {
    bad("--ids names " + std::to_string(ids.size()) + " agents; a host holds at most " +
        std::to_string(core::kMaxAgents));
  }
  if (ids.size() > 1) {
    if (!o.record_path.empty() && o.record_path.find("{id}") == std::string::npos) {
      bad("--record must contain {id} when the process hosts several agents (e.g. agent{id}.csv)");
    }
    if (!o.stats_path.empty() && o.stats_path.find("{id}") == std::string::npos) {
      bad("--stats must contain {id} when the process hosts several agents (e.g. agent{id}.json)");
    }
  }
  if (!std::isfinite(o.rate_hz) || o.rate_hz < 1.0 || o.rate_hz > 1000.0) bad("--rate-hz must be in [1, 1000]");
  if (o.deadline_periods < 1 || o.deadline_periods > 100) bad("--deadline-periods must be in [1, 100]");
  if (o.lease_periods < 1 || o.lease_periods > 100) bad("--lease-periods must be in [1, 100]");
  if (!o.start_m.allFinite()) bad("--start-m must be finite");
  if (!std::isfinite(o.max_clock_offset_ms) || o.max_clock_offset_ms <= 0.0 || o.max_clock_offset_ms > 3.6e6) {
    bad("--max-clock-offset-ms must be in (0, 3600000]");
  }
  if (o.dds.domain_id < 0 || o.dds.domain_id > 232) bad("--domain must be in [0, 232]");
  if (o.ros2 && o.mode == dds::Mode::kLockstep) bad("--ros2 publishes in real time only: not with --mode lockstep");
  if (!std::isfinite(o.ros2_rate_hz) || o.ros2_rate_hz <= 0.0 || o.ros2_rate_hz > o.rate_hz) {
    bad("--ros2-rate-hz must be in (0, --rate-hz]");
  }
}

core::AgentConfig HostedAgent::ConfigFor(const core::Mission* /*m*/) const {
  core::AgentConfig cfg;  // lockstep: exactly the in-process sim's defaults
  if (opt_.mode == dds::Mode::kRealtime) {
    // core's LeaderSupervisor owns the rule (docs/agents.md "Leader loss"); it gets the state
    // topic's deadline and lease (the QoS the readers request) and this runner's signals.
    cfg.supervision.deadline_s = timing_.deadline_s();
    cfg.supervision.lease_s = timing_.lease_s();
    cfg.supervision.first_sample_grace_s = opt_.first_sample_grace_s;
    cfg.supervision.discovered_wait_s = opt_.discovered_wait_s;
    cfg.supervision.publish_period_s = timing_.publish_period_s;
  }
  return cfg;
}

void HostedAgent::Finish() {
  spdlog::info("agent {}: stopping after {} steps ({} overruns, {} deadline misses, {} leader losses)", opt_.agent_id,
               steps_, overruns_, DeadlineMisses(), leader_losses_);
  WriteStats();
}

std::string AgentRunner::Impl::Label() const {
  if (ids_.size() == 1) return "agent " + std::to_string(ids_.front());
  return "host of agents " + IdListText(ids_);
}

int AgentRunner::Impl::Run(const std::atomic<bool>& stop) {
  const int rc = opt_.mode == dds::Mode::kLockstep ? RunLockstep(stop) : RunRealtime(stop);
  if (ids_.size() > 1) {
    spdlog::info("{}: stopping after {} wakes, longest loop iteration {:.2f} ms", Label(), host_wakes_,
                 static_cast<double>(host_work_max_ns_) * 1e-6);
  }
  // Written before the participant disappears.
  for (auto& a : agents_) a->Finish();
  return rc;
}

AgentRunner::AgentRunner(const AgentOptions& options) : impl_(std::make_unique<Impl>(options)) {}
AgentRunner::~AgentRunner() = default;
int AgentRunner::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }

}  // namespace swarm::agent
