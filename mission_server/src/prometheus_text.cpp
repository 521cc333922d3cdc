// MissionService: the service's metrics as Prometheus text (GET /metrics; the HTTP layer
// appends its own).
#include <cmath>
#include <sstream>

#include "prometheus_writer.hpp"
#include "service_internal.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using namespace service_detail;

std::string MissionService::PrometheusText() {
  const auto counts = registry_->CountByStatus();
  const std::uint64_t data_dir_bytes = DataDirBytes();
  const std::int64_t tombstones = registry_->TombstoneCount();
  std::ostringstream o;
  prometheus::Writer w(o);
  w.Family("swarm_missions", "gauge", "Missions in the registry by status.");
  for (const auto& [st, n] : counts) w.Sample("swarm_missions", prometheus::Label("status", ToString(st)), n);
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  int alive = 0, lost = 0;
  std::uint64_t deadline = 0, dds_deadline = 0, overruns = 0, leader_losses = 0, safety_steps = 0, infeasible = 0;
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;
    (AliveLocked(*a, mono) ? alive : lost)++;
    if (a->health) {
      deadline += a->health->deadline_misses;
      dds_deadline += a->health->dds_deadline_missed;
      overruns += a->health->loop_overruns;
      leader_losses += a->health->leader_losses;
      safety_steps += a->health->safety_active_steps;
      infeasible += a->health->safety_infeasible_steps;
    }
  }
  w.Family("swarm_agents", "gauge", "Agents seen on swarm/announce, alive or lost.");
  w.Sample("swarm_agents", prometheus::Label("state", "alive"), alive);
  w.Sample("swarm_agents", prometheus::Label("state", "lost"), lost);
  w.Metric("swarm_agents_alive", "gauge", "Agents alive.", alive);
  w.Metric("swarm_agents_lost", "gauge", "Agents lost.", lost);
  w.Metric("swarm_samples_received_total", "counter", "State samples received over DDS.", samples_received_.load());
  std::map<std::string, std::uint64_t> rej = rejected_;
  rej["malformed"] += rejected_malformed_.load();
  rej["overflow"] += rejected_overflow_.load();
  for (const char* r : {"non_finite", "duplicate", "unknown_agent"}) rej[r] += 0;
  std::uint64_t rej_total = 0;
  w.Family("swarm_samples_rejected_total", "counter", "State samples rejected, by reason.");
  for (const auto& [r, n] : rej) {
    w.Sample("swarm_samples_rejected_total", prometheus::Label("reason", r), n);
    rej_total += n;
  }
  w.Metric("swarm_announces_rejected_total", "counter",
           "Announces dropped: not from the participant that writes that agent's state topic (--announce-binding).",
           announces_rejected_.load());
  w.Metric("swarm_samples_other_mission_total", "counter",
           "Samples of a mission the server does not track (not recorded).", samples_other_mission_);
  w.Metric("swarm_deadline_misses_total", "counter", "Leader-deadline misses reported by the agents (announce/health).",
           deadline);
  w.Metric("swarm_dds_deadline_missed_total", "counter", "Requested-deadline-missed events reported by the agents.",
           dds_deadline);
  w.Metric("swarm_sample_gaps_total", "counter", "Gaps of more than 3 publish periods in a mission agent's samples.",
           sample_gaps_);
  w.Metric("swarm_agent_loop_overruns_total", "counter", "Loop overruns reported by the agents.", overruns);
  w.Metric("swarm_leader_losses_total", "counter", "Leader losses reported by the agents.", leader_losses);
  w.Metric("swarm_safety_active_steps_total", "counter",
           "Control steps whose command the agents' safety filters changed (announce/health).", safety_steps);
  w.Metric("swarm_safety_infeasible_steps_total", "counter",
           "Control steps on which an agent's safety filter could not meet every row and braked (announce/health).",
           infeasible);
  // Per agent, those with an estimate (docs/agents.md "Clocks"): alive ones only, so that the
  // family stays as small as the swarm.
  w.Family("swarm_agent_clock_offset_seconds", "gauge",
           "The clock of an agent's mission issuer minus the agent's clock, as the agent estimates it.");
  for (const auto& [id, a] : agents_) {
    if (!a->health || a->health->clock_error_ns < 0 || !AliveLocked(*a, mono)) continue;
    const std::string labels =
        prometheus::Label("agent", id) + "," + prometheus::Label("state", dds::ToString(a->health->clock_state));
    w.Sample("swarm_agent_clock_offset_seconds", labels, static_cast<double>(a->health->clock_offset_ns) * 1e-9);
  }
  w.Metric("swarm_telemetry_batches_total", "counter", "Telemetry batches built (all streams).", batches_);
  std::uint64_t dropped = dropped_clients_closed_ + live_.dropped();
  for (const auto& [id, s] : streams_) dropped += s->dropped();
  w.Metric("swarm_sse_dropped_clients_total", "counter", "SSE clients dropped for falling behind.", dropped);
  w.Metric("swarm_dds_qos_incompatible_total", "counter", "Incompatible-QoS events on the server's endpoints.",
           qos_incompatible_.load());
  w.Metric("swarm_missions_dispatched_total", "counter", "Missions handed to the agents since the server started.",
           missions_started_);
  w.Metric("swarm_mission_served_again_total", "counter",
           "Times the active mission was published again because a live agent of it announced an older revision.",
           missions_served_again_);
  if (active_ && active_->recorder) {
    w.Metric("swarm_flightlog_bytes", "gauge", "Bytes written to the active mission's flight log.",
             active_->recorder->bytes_written());
  }
  if (active_) {
    const SeparationWatch& sep = active_->metrics->separation();
    if (std::isfinite(sep.Result().min_m)) {
      w.Metric("swarm_min_separation_m", "gauge",
               "The active mission's closest approach so far: the smallest distance between two of its agents.",
               sep.Result().min_m);
    }
    w.Metric("swarm_separation_pairs_below_min", "gauge",
             "Pairs of the active mission's agents closer than its safety.min_separation_m now.", sep.Active().size());
    w.Metric("swarm_avoidance_agents_engaged", "gauge",
             "Agents of the active mission whose safety filter is in an episode now (docs/server.md).",
             active_->avoidance.engaged());
    w.Metric("swarm_geofence_agents_limited", "gauge",
             "Agents of the active mission whose newest sample a geofence face held.",
             active_->avoidance.geofence_limited());
  }
  w.Metric("swarm_avoidance_episodes_total", "counter",
           "Episodes of an agent's safety filter seen in its samples (one per engagement, all missions).",
           avoidance_episodes_);
  w.Metric("swarm_separation_violations_total", "counter",
           "Episodes of two agents closer than their mission's safety.min_separation_m (one per approach of a pair).",
           separation_violations_);
  const StorageStatus st = Storage();
  std::uint64_t failures = 0;
  {
    std::lock_guard<std::mutex> slock(storage_mu_);
    failures = storage_failures_;
  }
  w.Metric("swarm_storage_ok", "gauge", "1 if the data directory takes writes (registry, flight logs), else 0.",
           st.ok() ? 1 : 0);
  w.Family("swarm_storage_state", "gauge", "The data directory's state (1 for the current one).");
  for (const auto s : {StorageStatus::State::kOk, StorageStatus::State::kFull, StorageStatus::State::kReadOnly,
                       StorageStatus::State::kError}) {
    w.Sample("swarm_storage_state", prometheus::Label("state", ToString(s)), st.state == s ? 1 : 0);
  }
  if (st.free_bytes) {
    w.Metric("swarm_storage_free_bytes", "gauge", "Bytes available in the data directory's filesystem.",
             *st.free_bytes);
  }
  w.Metric("swarm_storage_deferred_writes", "gauge", "Registry writes waiting for the data directory to be writable.",
           deferred_.size());
  w.Metric("swarm_storage_failures_total", "counter", "Times the data directory stopped taking writes.", failures);
  w.Metric("swarm_data_dir_bytes", "gauge", "Bytes of the files in the data directory (registry and flight logs).",
           data_dir_bytes);
  w.Metric("swarm_missions_pruned_total", "counter",
           "Finished missions pruned by the retention policy (--retain-missions, --retain-bytes) since the server "
           "started.",
           pruned_total_.load());
  w.Metric("swarm_missions_pruned", "gauge", "Pruned missions in the registry (tombstones, all runs of the server).",
           tombstones);
  (void)rej_total;
  return o.str();
}

}  // namespace swarm::server
