#include "swarm/sim/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "swarm/core/formation.hpp"

namespace swarm::sim {

void Validate(const SimOptions& o, const core::Mission& m) {
  Validate(o.delivery, o.agent.dt_s);
  if (!std::isfinite(o.log_period_s) || o.log_period_s < o.agent.dt_s * 0.999 ||
      o.log_period_s > 10.0) {
    throw std::invalid_argument("log period must be between the control period and 10 s");
  }
  const auto ids = m.AgentIds();
  for (const KillEvent& k : o.kills) {
    if (std::find(ids.begin(), ids.end(), k.agent_id) == ids.end()) {
      throw std::invalid_argument("kill event names agent " + std::to_string(k.agent_id) +
                                  ", which is not in the mission");
    }
    if (!std::isfinite(k.t_s) || k.t_s < 0.0) throw std::invalid_argument("kill time must be >= 0");
  }
}

Simulation::Simulation(const core::Mission& mission, const SimOptions& options)
    : mission_(mission), opt_(options) {
  Validate(opt_, mission_);
}

SimResult Simulation::Run(const std::function<void(double)>& progress) {
  using core::Vec3;
  const double dt = opt_.agent.dt_s;
  const std::vector<int> ids = mission_.AgentIds();
  const std::size_t n = ids.size();
  const int max_id = *std::max_element(ids.begin(), ids.end());

  std::vector<core::AgentCore> agents;
  agents.reserve(n);
  std::vector<core::ErrorMetrics> metrics;
  std::vector<double> kill_t(n, INFINITY);
  std::vector<int> index_of(static_cast<std::size_t>(max_id + 1), -1);
  for (std::size_t i = 0; i < n; ++i) {
    agents.emplace_back(ids[i], mission_.StartOf(ids[i]), opt_.agent);
    agents.back().SetMission(mission_, true);
    metrics.emplace_back(ids[i], agents.back().role(), mission_.steady_from_s);
    index_of[static_cast<std::size_t>(ids[i])] = static_cast<int>(i);
    for (const KillEvent& k : opt_.kills) {
      if (k.agent_id == ids[i]) kill_t[i] = std::min(kill_t[i], k.t_s);
    }
  }

  InMemoryBus bus(opt_.delivery, dt, max_id);
  const auto steps = static_cast<std::uint64_t>(std::llround(mission_.duration_s / dt));
  const auto log_every =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(opt_.log_period_s / dt)));
  const std::uint64_t progress_every = std::max<std::uint64_t>(1, steps / 100);

  SimResult result;
  result.recording.mission = mission_;
  result.recording.dt_s = dt;
  result.recording.log_period_s = static_cast<double>(log_every) * dt;
  result.recording.agent_ids = ids;
  if (opt_.record) result.recording.records.reserve((steps / log_every + 1) * n);

  std::vector<const core::AgentSample*> out(n, nullptr);
  std::vector<bool> alive(n, true);
  std::uint64_t agent_steps = 0;
  const auto wall0 = std::chrono::steady_clock::now();

  for (std::uint64_t k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    bus.Deliver(k);
    for (std::size_t i = 0; i < n; ++i) {
      if (alive[i] && t >= kill_t[i]) alive[i] = false;
      if (!alive[i]) continue;
      core::AgentCore& a = agents[i];
      const core::AgentSample* leader =
          a.role() == core::AgentRole::kFollower ? bus.Latest(a.leader_id()) : nullptr;
      out[i] = &a.Step(leader);
      ++agent_steps;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (alive[i]) bus.Publish(k, *out[i]);
    }
    // Truth errors against the actual leader state at this tick.
    const bool log_now = opt_.record && (k % log_every == 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (!alive[i] || out[i] == nullptr) continue;
      const core::AgentCore& a = agents[i];
      const core::AgentSample& s = *out[i];
      Vec3 e = s.p_W - s.p_ref_W;
      if (a.role() == core::AgentRole::kFollower) {
        const int li = a.leader_id() >= 0 && a.leader_id() <= max_id
                           ? index_of[static_cast<std::size_t>(a.leader_id())]
                           : -1;
        if (li >= 0 && out[static_cast<std::size_t>(li)] != nullptr) {
          const core::AgentSample& L = *out[static_cast<std::size_t>(li)];
          core::LeaderEstimate truth{L.p_W, L.v_W, L.a_ref_W, L.euler_rad.z(), L.yaw_rate_rad_s};
          const core::SlotKinematics slot =
              core::SlotOf(truth, a.formation().offset_m(), a.formation().dz_m());
          e = s.p_W - slot.p_W;
        }
      }
      if (k < steps) {
        metrics[i].Add(t, e, s.u, s.rotor_saturated,
                       core::Vec2(s.euler_rad.x() - s.euler_cmd_rad.x(),
                                  s.euler_rad.y() - s.euler_cmd_rad.y()));
      }
      if (log_now) result.recording.records.push_back({s, e});
    }
    if (progress && k % progress_every == 0)
      progress(static_cast<double>(k) / static_cast<double>(steps));
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  core::RunMetrics& rm = result.metrics;
  rm.mission = mission_.name;
  rm.duration_s = mission_.duration_s;
  rm.dt_s = dt;
  rm.integrator = "rk4";
  rm.steady_from_s = mission_.steady_from_s;
  rm.wall_time_s = wall;
  rm.agent_steps_per_s = wall > 0.0 ? static_cast<double>(agent_steps) / wall : 0.0;
  for (auto& m : metrics) rm.agents.push_back(m.Result());
  result.bus_samples_lost = bus.lost();
  if (progress) progress(1.0);
  return result;
}

}  // namespace swarm::sim
