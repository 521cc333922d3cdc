// What the agent writes: its state sample, its announce (health) and its stats file.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "agent_runner_impl.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/util/process.hpp"
#include "swarm/util/version.hpp"

namespace swarm::agent {

using core::AgentRole;

namespace {

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

}  // namespace

void HostedAgent::Publish(const AgentSample& s) {
  const std::int64_t stamp = dds::RealNs();
  dds::ToIdl(s, mission_id_, stamp, out_state_);
  const std::int64_t t0 = dds::MonoNs();
  // Real time: handed to the publisher thread (latest sample wins), `stamp` is the hand-off.
  // Lockstep writes synchronously on the loop thread: the frame's sample is written before
  // its ack, exactly as the lockstep equivalence with swarm_sim was established.
  if (host_.ros2_) ros2_origin_ns_.store(mission_ ? mission_->start_time_ns : 0, std::memory_order_relaxed);
  if (host_.publisher_) {
    host_.publisher_->OfferState(slot_, out_state_, /*wake=*/false);  // the host wakes it once per iteration
  } else if (!state_writer_->Write(out_state_) && log_write_fail_()) {
    spdlog::warn("agent {}: state write failed", opt_.agent_id);
  }
  write_ns_ += dds::MonoNs() - t0;
  if (recorder_) recorder_->Add(s, mission_id_, stamp);
}

dds::AgentHealth HostedAgent::Health() const {
  dds::AgentHealth h;
  h.agent_id = opt_.agent_id;
  h.host = HostName();
  h.pid = static_cast<int>(getpid());
  h.version = kVersion;
  if (mission_) {
    const auto& c = mission_->mission.controller;
    h.controller = std::string(core::ToString(c.type)) + "/" + std::string(core::ToString(c.switching)) + "/" +
                   std::string(core::ToString(c.gains));
    h.mission_name = mission_->mission.name;
  }
  h.mode = opt_.mode;
  h.role = core_->role();
  h.status = core_->status();
  h.leader_id = core_->role() == AgentRole::kFollower ? core_->leader_id() : -1;
  h.mission_id = awaiting_clock_ ? awaiting_clock_->mission_id() : mission_id_;
  h.mission_revision = awaiting_clock_ ? awaiting_clock_->revision() : core_->revision();
  h.mission_time_s = opt_.mode == dds::Mode::kRealtime && mission_
                         ? static_cast<double>(dds::MonoNs() - mono0_ns_) * 1e-9
                         : core_->time_s();
  h.stamp_ns = dds::RealNs();
  h.ready = ready_;
  h.lockstep_frame = frame_;
  h.steps = steps_;
  h.loop_overruns = overruns_;
  h.deadline_misses = DeadlineMisses();
  h.dds_deadline_missed = dds_deadline_missed_;
  h.leader_samples_received = leader_received_;
  const auto& v = core_->verdict_counts();
  auto total = [&](core::SampleVerdict x) {
    const auto i = static_cast<std::size_t>(x);
    return static_cast<std::uint32_t>(verdicts_total_[i] + v[i]);
  };
  const core::SafetyStats& sf = core_->safety_stats();
  h.safety_active_steps = sf.active_steps;
  h.safety_infeasible_steps = sf.infeasible_steps;
  h.safety_episodes = sf.episodes;
  h.safety_max_correction_m_s2 = sf.max_correction_m_s2;
  h.safety_closest_m = std::isfinite(sf.closest_m) ? sf.closest_m : -1.0;
  h.neighbors = static_cast<std::uint32_t>(sf.neighbors);
  h.geofence_limited = has_last_ && last_.geofence_limited;
  h.leader_accepted = total(core::SampleVerdict::kAccepted);
  h.leader_non_finite = total(core::SampleVerdict::kNonFinite);
  h.leader_out_of_order = total(core::SampleVerdict::kOutOfOrder);
  h.leader_implausible = total(core::SampleVerdict::kImplausible);
  h.leader_wrong_sender = total(core::SampleVerdict::kWrongSender);
  h.leader_losses = leader_losses_;
  h.leader_loss_cause = leader_loss_cause_;
  h.missions_rejected = missions_rejected_;
  h.qos_incompatible = qos_incompatible_;
  h.last_error = last_error_;
  h.clock_state = clock_state_;
  if (clock_) {
    h.clock_offset_ns = clock_->offset_ns;
    h.clock_error_ns = clock_->error_bound_ns;
  }
  return h;
}

void HostedAgent::Announce() {
  idl::AgentAnnounce a = dds::ToIdl(Health());
  if (host_.publisher_) {
    host_.publisher_->OfferAnnounce(slot_, a, /*wake=*/false);
  } else {
    host_.announce_writer_->Write(a);
  }
  last_announce_ns_ = dds::MonoNs();
  announce_now_ = false;
  if (recorder_) recorder_->Flush();
}

void HostedAgent::WriteStats() {
  if (opt_.stats_path.empty()) return;
  const dds::AgentHealth h = Health();
  util::LogHistogram lat;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    lat = in_.latency_ns;
  }
  auto pct = [&](double p) -> double { return lat.Quantile(p) * 1e-3; };
  const double wall = static_cast<double>(dds::MonoNs() - host_.boot_mono_ns_) * 1e-9;
  const StatePublisher::Stats p = host_.publisher_ ? host_.publisher_->stats(slot_) : StatePublisher::Stats{};
  const double host_cpu_s = util::ProcessCpuSeconds() - host_.boot_cpu_s_;
  const auto hosted = static_cast<double>(host_.agents_.size());
  nlohmann::json j = {
      {"agent_id", h.agent_id},
      {"mode", dds::ToString(h.mode)},
      {"role", core::ToString(h.role)},
      {"status", core::ToString(h.status)},
      {"leader_id", h.leader_id},
      {"mission_id", h.mission_id},
      {"mission_time_s", h.mission_time_s},
      {"wall_s", wall},
      // A host's CPU is shared evenly: cpu_s is this agent's share, host_cpu_s the process's.
      {"cpu_s", host_cpu_s / hosted},
      {"host_cpu_s", host_cpu_s},
      {"host_agents", host_.agents_.size()},
      {"host_wakes", host_.host_wakes_},
      {"host_loop_work_max_ms", static_cast<double>(host_.host_work_max_ns_) * 1e-6},
      {"wakes", wakes_},
      {"publish_period_ms", static_cast<double>(period_ns_) * 1e-6},
      {"loop_work_max_ms", static_cast<double>(work_max_ns_) * 1e-6},
      {"loop_work_mean_us", wakes_ ? static_cast<double>(work_sum_ns_) * 1e-3 / static_cast<double>(wakes_) : 0.0},
      {"state_handoff_mean_us", wakes_ ? static_cast<double>(write_sum_ns_) * 1e-3 / static_cast<double>(wakes_) : 0.0},
      {"state_writes", p.state_written},
      {"state_write_mean_us",
       p.state_written ? static_cast<double>(p.state_write_sum_ns) * 1e-3 / static_cast<double>(p.state_written) : 0.0},
      {"state_write_max_ms", static_cast<double>(p.state_write_max_ns) * 1e-6},
      {"state_write_slow", p.state_write_slow},
      {"state_write_failed", p.state_write_failed},
      {"state_samples_superseded", p.state_superseded},
      {"announce_write_max_ms", static_cast<double>(p.announce_write_max_ns) * 1e-6},
      {"announces_superseded", p.announce_superseded},
      {"leader_samples_malformed", leader_malformed_},
      {"leader_samples_other_mission", leader_other_mission_},
      {"leader_loss_events", loss_events_},
      {"mission_revision", core_ ? core_->revision() : 0u},
      {"lockstep_frames", h.lockstep_frame},
      {"latency_us",
       {{"samples", lat.count()},
        {"p50", pct(0.5)},
        {"p90", pct(0.9)},
        {"p99", pct(0.99)},
        {"max", static_cast<double>(lat.max()) * 1e-3}}},
  };
  {
    // The host's neighbour exchange (docs/agents.md "Neighbours").
    std::lock_guard<std::mutex> lock(host_.mu_);
    const StatePublisher::BatchStats b =
        host_.publisher_ ? host_.publisher_->batch_stats() : StatePublisher::BatchStats{};
    j["neighbor_exchange"] = {{"available", host_.host_states_writer_ != nullptr},
                              {"batches_written", b.written},
                              {"batches_superseded", b.superseded},
                              {"batches_write_failed", b.failed},
                              {"batches_received", host_.batches_received_},
                              {"batches_malformed", host_.batches_malformed_},
                              {"remote_hosts", host_.remote_hosts_.size()}};
  }
  dds::AddHealthCounters(j, h);
  std::ofstream out(opt_.stats_path);
  out << j.dump(2) << "\n";
  if (!out) spdlog::error("agent {}: cannot write stats '{}'", opt_.agent_id, opt_.stats_path);
}

}  // namespace swarm::agent
