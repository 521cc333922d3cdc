// MissionService: the service's metrics as Prometheus text (GET /metrics; the HTTP layer
// appends its own).
#include "swarm/server/service.hpp"

#include <sstream>

#include "service_internal.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace service_detail;

std::string MissionService::PrometheusText() {
  const auto counts = registry_->CountByStatus();
  std::ostringstream o;
  o << "# HELP swarm_missions Missions in the registry by status.\n# TYPE swarm_missions gauge\n";
  for (const auto& [st, n] : counts) o << "swarm_missions{status=\"" << ToString(st) << "\"} " << n << "\n";
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  int alive = 0, lost = 0;
  std::uint64_t deadline = 0, dds_deadline = 0, overruns = 0, leader_losses = 0;
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;
    (AliveLocked(*a, mono) ? alive : lost)++;
    if (a->health) {
      deadline += a->health->deadline_misses;
      dds_deadline += a->health->dds_deadline_missed;
      overruns += a->health->loop_overruns;
      leader_losses += a->health->leader_losses;
    }
  }
  o << "# HELP swarm_agents Agents seen on swarm/announce, alive or lost.\n# TYPE swarm_agents gauge\n"
    << "swarm_agents{state=\"alive\"} " << alive << "\nswarm_agents{state=\"lost\"} " << lost << "\n";
  o << "# HELP swarm_agents_alive Agents alive.\n# TYPE swarm_agents_alive gauge\nswarm_agents_alive " << alive << "\n";
  o << "# HELP swarm_agents_lost Agents lost.\n# TYPE swarm_agents_lost gauge\nswarm_agents_lost " << lost << "\n";
  o << "# HELP swarm_samples_received_total State samples received over DDS.\n"
       "# TYPE swarm_samples_received_total counter\nswarm_samples_received_total "
    << samples_received_.load() << "\n";
  std::map<std::string, std::uint64_t> rej = rejected_;
  rej["malformed"] += rejected_malformed_.load();
  rej["overflow"] += rejected_overflow_.load();
  for (const char* r : {"non_finite", "duplicate", "unknown_agent"}) rej[r] += 0;
  std::uint64_t rej_total = 0;
  o << "# HELP swarm_samples_rejected_total State samples rejected, by reason.\n"
       "# TYPE swarm_samples_rejected_total counter\n";
  for (const auto& [r, n] : rej) {
    o << "swarm_samples_rejected_total{reason=\"" << r << "\"} " << n << "\n";
    rej_total += n;
  }
  o << "# HELP swarm_announces_rejected_total Announces dropped: not from the participant that writes that "
       "agent's state topic (--announce-binding).\n"
       "# TYPE swarm_announces_rejected_total counter\nswarm_announces_rejected_total "
    << announces_rejected_.load() << "\n";
  o << "# HELP swarm_samples_other_mission_total Samples of a mission the server does not track (not recorded).\n"
       "# TYPE swarm_samples_other_mission_total counter\nswarm_samples_other_mission_total "
    << samples_other_mission_ << "\n";
  o << "# HELP swarm_deadline_misses_total Leader-deadline misses reported by the agents (announce/health).\n"
       "# TYPE swarm_deadline_misses_total counter\nswarm_deadline_misses_total "
    << deadline << "\n";
  o << "# HELP swarm_dds_deadline_missed_total Requested-deadline-missed events reported by the agents.\n"
       "# TYPE swarm_dds_deadline_missed_total counter\nswarm_dds_deadline_missed_total "
    << dds_deadline << "\n";
  o << "# HELP swarm_sample_gaps_total Gaps of more than 3 publish periods in a mission agent's samples.\n"
       "# TYPE swarm_sample_gaps_total counter\nswarm_sample_gaps_total "
    << sample_gaps_ << "\n";
  o << "# HELP swarm_agent_loop_overruns_total Loop overruns reported by the agents.\n"
       "# TYPE swarm_agent_loop_overruns_total counter\nswarm_agent_loop_overruns_total "
    << overruns << "\n";
  o << "# HELP swarm_leader_losses_total Leader losses reported by the agents.\n"
       "# TYPE swarm_leader_losses_total counter\nswarm_leader_losses_total "
    << leader_losses << "\n";
  o << "# HELP swarm_telemetry_batches_total Telemetry batches built (all streams).\n"
       "# TYPE swarm_telemetry_batches_total counter\nswarm_telemetry_batches_total "
    << batches_ << "\n";
  std::uint64_t dropped = dropped_clients_closed_ + live_.dropped();
  for (const auto& [id, s] : streams_) dropped += s->dropped();
  o << "# HELP swarm_sse_dropped_clients_total SSE clients dropped for falling behind.\n"
       "# TYPE swarm_sse_dropped_clients_total counter\nswarm_sse_dropped_clients_total "
    << dropped << "\n";
  o << "# HELP swarm_dds_qos_incompatible_total Incompatible-QoS events on the server's endpoints.\n"
       "# TYPE swarm_dds_qos_incompatible_total counter\nswarm_dds_qos_incompatible_total "
    << qos_incompatible_.load() << "\n";
  o << "# HELP swarm_missions_dispatched_total Missions handed to the agents since the server started.\n"
       "# TYPE swarm_missions_dispatched_total counter\nswarm_missions_dispatched_total "
    << missions_started_ << "\n";
  if (active_ && active_->recorder) {
    o << "# HELP swarm_flightlog_bytes Bytes written to the active mission's flight log.\n"
         "# TYPE swarm_flightlog_bytes gauge\nswarm_flightlog_bytes "
      << active_->recorder->bytes_written() << "\n";
  }
  const StorageStatus st = Storage();
  std::uint64_t failures = 0;
  {
    std::lock_guard<std::mutex> slock(storage_mu_);
    failures = storage_failures_;
  }
  o << "# HELP swarm_storage_ok 1 if the data directory takes writes (registry, flight logs), else 0.\n"
       "# TYPE swarm_storage_ok gauge\nswarm_storage_ok "
    << (st.ok() ? 1 : 0) << "\n";
  o << "# HELP swarm_storage_state The data directory's state (1 for the current one).\n# TYPE swarm_storage_state gauge\n";
  for (const auto s : {StorageStatus::State::kOk, StorageStatus::State::kFull, StorageStatus::State::kReadOnly,
                       StorageStatus::State::kError}) {
    o << "swarm_storage_state{state=\"" << ToString(s) << "\"} " << (st.state == s ? 1 : 0) << "\n";
  }
  if (st.free_bytes) {
    o << "# HELP swarm_storage_free_bytes Bytes available in the data directory's filesystem.\n"
         "# TYPE swarm_storage_free_bytes gauge\nswarm_storage_free_bytes "
      << *st.free_bytes << "\n";
  }
  o << "# HELP swarm_storage_deferred_writes Registry writes waiting for the data directory to be writable.\n"
       "# TYPE swarm_storage_deferred_writes gauge\nswarm_storage_deferred_writes "
    << deferred_.size() << "\n";
  o << "# HELP swarm_storage_failures_total Times the data directory stopped taking writes.\n"
       "# TYPE swarm_storage_failures_total counter\nswarm_storage_failures_total "
    << failures << "\n";
  (void)rej_total;
  return o.str();
}

}  // namespace swarm::server
