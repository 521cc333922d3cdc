#include "swarm/sim/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "swarm/core/formation.hpp"

namespace swarm::sim {

void Validate(const SimOptions& o, const core::Mission& m) {
  Validate(o.delivery, o.agent.dt_s);
  if (!std::isfinite(o.log_period_s) || o.log_period_s < o.agent.dt_s * 0.999 || o.log_period_s > 10.0) {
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
  for (std::size_t r = 0; r < o.restarts.size(); ++r) {
    const RestartEvent& e = o.restarts[r];
    const std::string who = "restart of agent " + std::to_string(e.agent_id);
    if (!std::isfinite(e.t_s)) throw std::invalid_argument(who + ": time must be finite");
    for (std::size_t q = 0; q < r; ++q) {
      if (o.restarts[q].agent_id == e.agent_id) throw std::invalid_argument(who + ": at most one restart per agent");
    }
    double killed = INFINITY;
    for (const KillEvent& k : o.kills) {
      if (k.agent_id == e.agent_id) killed = std::min(killed, k.t_s);
    }
    if (!(killed < e.t_s)) {
      std::ostringstream t;
      t << e.t_s;
      throw std::invalid_argument(who + " at " + t.str() + " s: it must be killed before (--kill " +
                                  std::to_string(e.agent_id) + "@T with T < " + t.str() + ")");
    }
  }
}

namespace {

/// The transport's signals to every live agent at tick k, as the DDS agent's runner feeds them
/// (ARCHITECTURE.md "Faults the design expects"; LeaderSupervisor owns the rule):
///   * a sample of its leader delivered at this tick: received;
///   * no sample of its leader delivered for the lease: liveliness lost (MANUAL_BY_TOPIC,
///     asserted by every write; lease 0: no liveliness, DDS's infinite lease);
///   * every announce period, each live agent announces itself to the others;
///   * a killed agent is gone for the others one participant lease after the kill.
class Signals {
 public:
  Signals(const SimOptions& o, double dt) : o_(o), dt_(dt) {
    announce_ticks_ =
        std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(o.delivery.announce_period_s / dt)));
  }
  void Feed(std::uint64_t k, std::vector<core::AgentCore>& agents, const std::vector<bool>& alive,
            const std::vector<double>& kill_t, const InMemoryBus& bus) {
    const double t = static_cast<double>(k) * dt_;
    const double lease = o_.agent.supervision.lease_s;
    for (std::size_t i = 0; i < agents.size(); ++i) {
      if (!alive[i]) continue;
      core::AgentCore& a = agents[i];
      if (a.role() == core::AgentRole::kFollower) {
        const int j = a.leader_id();
        if (const core::AgentSample* s = bus.Latest(j)) {
          const double delivered_t = static_cast<double>(bus.DeliveredAt(j)) * dt_;
          if (bus.DeliveredAt(j) == k) a.OnLeaderSampleReceived(j, s->t_s, t);
          if (lease > 0.0 && t >= delivered_t + lease - 1e-9) a.OnLeaderLivelinessLost(j, delivered_t + lease);
        }
      }
      if (k % announce_ticks_ == 0) {
        for (std::size_t m = 0; m < agents.size(); ++m) {
          if (m == i || !alive[m]) continue;
          const core::AgentCore& b = agents[m];
          const bool leads = b.role() == core::AgentRole::kLeader && b.status() == core::AgentStatus::kFlying;
          a.OnAgentAnnounced(b.id(), 0, leads, t);
        }
      }
      for (std::size_t m = 0; m < agents.size() && !o_.kills.empty(); ++m) {
        if (!alive[m] && t >= kill_t[m] + o_.delivery.participant_lease_s - 1e-9) a.MarkAgentLost(agents[m].id());
      }
    }
  }

 private:
  const SimOptions& o_;
  double dt_;
  std::uint64_t announce_ticks_ = 1;
};

}  // namespace

Simulation::Simulation(const core::Mission& mission, const SimOptions& options) : mission_(mission), opt_(options) {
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
  core::SeparationMetrics separation(ids, mission_.safety.min_separation_m, dt);
  std::vector<Vec3> positions(n, Vec3::Zero());
  std::vector<double> kill_t(n, INFINITY);
  std::vector<double> restart_t(n, INFINITY);
  std::vector<int> index_of(static_cast<std::size_t>(max_id + 1), -1);
  // The agents are told the bus's publish period (swarm_agent derives it from --rate-hz).
  core::AgentConfig cfg = opt_.agent;
  cfg.supervision.publish_period_s = opt_.delivery.publish_period_s;
  for (std::size_t i = 0; i < n; ++i) {
    agents.emplace_back(ids[i], mission_.StartOf(ids[i]), cfg);
    agents.back().SetMission(mission_, true);
    metrics.emplace_back(ids[i], agents.back().role(), mission_.steady_from_s);
    index_of[static_cast<std::size_t>(ids[i])] = static_cast<int>(i);
    for (const KillEvent& k : opt_.kills) {
      if (k.agent_id == ids[i]) kill_t[i] = std::min(kill_t[i], k.t_s);
    }
    for (const RestartEvent& e : opt_.restarts) {
      if (e.agent_id == ids[i]) restart_t[i] = e.t_s;
    }
  }

  InMemoryBus bus(opt_.delivery, dt, max_id);
  const auto steps = static_cast<std::uint64_t>(std::llround(mission_.duration_s / dt));
  const auto log_every = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(opt_.log_period_s / dt)));
  const std::uint64_t progress_every = std::max<std::uint64_t>(1, steps / 100);

  SimResult result;
  result.recording.mission = mission_;
  result.recording.dt_s = dt;
  result.recording.log_period_s = static_cast<double>(log_every) * dt;
  result.recording.agent_ids = ids;
  if (opt_.record) result.recording.records.reserve((steps / log_every + 1) * n);

  std::vector<const core::AgentSample*> out(n, nullptr);
  std::vector<bool> alive(n, true);
  // The neighbour samples the safety filter sees (MATH.md §11): every live agent's latest
  // delivered sample, with the same delay and loss as the leader's.
  const bool avoidance = mission_.safety.avoidance.enabled;
  std::vector<const core::AgentSample*> neighbors(avoidance ? n : 0, nullptr);
  Signals signals(opt_, dt);
  std::uint64_t agent_steps = 0;
  const auto wall0 = std::chrono::steady_clock::now();

  for (std::uint64_t k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    bus.Deliver(k);
    for (std::size_t i = 0; i < n; ++i) {
      if (alive[i] && t >= kill_t[i] && t < restart_t[i]) alive[i] = false;
      if (!alive[i] && t >= restart_t[i]) {
        // A new process: on the ground at its start, joining the mission now. Like swarm_agent
        // it first catches up from mission time 0 with no samples (it holds its start), then
        // flies to its slot (AgentCore::SetMission "join").
        agents[i] = core::AgentCore(ids[i], mission_.StartOf(ids[i]), cfg);
        agents[i].SetMission(mission_, true, core::MissionJoin{0, t, 0});
        for (std::uint64_t j = 0; j < k; ++j) agents[i].Step(nullptr);
        alive[i] = true;
        kill_t[i] = INFINITY;  // one kill and one restart per agent (Validate)
        restart_t[i] = INFINITY;
        for (std::size_t m = 0; m < n; ++m) {
          if (m != i && alive[m]) agents[m].OnAgentDiscovered(ids[i]);
        }
      }
    }
    signals.Feed(k, agents, alive, kill_t, bus);
    for (std::size_t i = 0; i < neighbors.size(); ++i) neighbors[i] = alive[i] ? bus.Latest(ids[i]) : nullptr;
    for (std::size_t i = 0; i < n; ++i) {
      if (!alive[i]) continue;
      core::AgentCore& a = agents[i];
      const core::AgentSample* leader = a.role() == core::AgentRole::kFollower ? bus.Latest(a.leader_id()) : nullptr;
      const std::uint32_t losses = a.leader_losses();
      out[i] = &a.Step(leader, neighbors);
      ++agent_steps;
      if (a.leader_losses() != losses) {
        result.leader_losses.push_back({a.id(), a.leader_loss(), a.role(), a.status(),
                                        a.role() == core::AgentRole::kLeader ? a.id() : a.leader_id()});
      }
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
        const int li =
            a.leader_id() >= 0 && a.leader_id() <= max_id ? index_of[static_cast<std::size_t>(a.leader_id())] : -1;
        if (li >= 0 && out[static_cast<std::size_t>(li)] != nullptr) {
          const core::AgentSample& L = *out[static_cast<std::size_t>(li)];
          core::LeaderEstimate truth{L.p_W, L.v_W, L.a_ref_W, L.euler_rad.z(), L.yaw_rate_rad_s};
          const core::SlotKinematics slot = core::SlotKinematicsOf(truth, a.FormationFrameAt(truth, t),
                                                                   a.formation().offset_m(), a.formation().dz_m());
          e = s.p_W - slot.p_W;
        }
      }
      if (k < steps) {
        metrics[i].Add(t, e, s.u, s.rotor_saturated,
                       core::Vec2(s.euler_rad.x() - s.euler_cmd_rad.x(), s.euler_rad.y() - s.euler_cmd_rad.y()));
      }
      if (log_now) result.recording.records.push_back({s, e});
    }
    if (k < steps) {  // the same samples as the error metrics
      for (std::size_t i = 0; i < n; ++i) {
        if (out[i] != nullptr) positions[i] = out[i]->p_W;
      }
      separation.Add(t, positions, alive);
    }
    if (progress && k % progress_every == 0) progress(static_cast<double>(k) / static_cast<double>(steps));
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  core::RunMetrics& rm = result.metrics;
  rm.mission = mission_.name;
  rm.duration_s = mission_.duration_s;
  rm.dt_s = dt;
  rm.integrator = "rk4";
  rm.steady_from_s = mission_.steady_from_s;
  rm.wall_time_s = wall;
  rm.agent_steps_per_s = wall > 0.0 ? static_cast<double>(agent_steps) / wall : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    rm.agents.push_back(metrics[i].Result());
    if (mission_.safety.filter_on()) {
      const bool held = out[i] != nullptr && out[i]->geofence_limited;
      rm.agents.back().safety_filter = core::SafetyFilterMetricsOf(agents[i].safety_stats(), dt, held);
    }
  }
  rm.separation = separation.Result();
  for (std::size_t i = 0; i < n; ++i) rm.agents[i].min_separation_m = rm.separation->agent_min_m[i];
  result.bus_samples_lost = bus.lost();
  if (progress) progress(1.0);
  return result;
}

}  // namespace swarm::sim
