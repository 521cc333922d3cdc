// MissionService: the API's JSON views: missions (list, one), agents, health.
#include <algorithm>
#include <cmath>

#include "service_internal.hpp"
#include "swarm/core/metrics.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace service_detail;

json MissionService::MissionJsonLocked(const MissionRecord& r) {
  json j = {{"id", r.id},
            {"name", r.name},
            {"status", ToString(r.status)},
            {"reason", r.reason},
            {"agent_ids", r.agent_ids},
            {"duration_s", r.duration_s},
            {"created_at", Iso8601(r.created_ns)},
            {"start_at", r.start_ns != 0 ? json(Iso8601(r.start_ns)) : json(nullptr)},
            {"ended_at", r.ended_ns != 0 ? json(Iso8601(r.ended_ns)) : json(nullptr)},
            {"dds_mission_id", r.dds_mission_id != 0 ? json(std::to_string(r.dds_mission_id)) : json(nullptr)},
            {"revision", r.revision}};
  return j;
}

json MissionService::ListMissions(std::optional<MissionStatus> status, std::int64_t limit, std::int64_t offset) {
  const Registry::Page page = registry_->List(status, limit, offset);
  json items = json::array();
  std::lock_guard<std::mutex> lock(mu_);
  for (const MissionRecord& r : page.items) items.push_back(MissionJsonLocked(r));
  const std::int64_t next = offset + static_cast<std::int64_t>(page.items.size());
  return {{"items", items},
          {"total", page.total},
          {"limit", limit},
          {"offset", offset},
          {"next_offset", next < page.total ? json(next) : json(nullptr)}};
}

json MissionService::GetMission(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  if (rec->pruned_ns != 0) ThrowPruned(*rec);
  json j;
  json history = json::array();
  std::string started_at;
  for (const StatusChange& c : registry_->History(id)) {
    history.push_back({{"status", ToString(c.status)}, {"at", Iso8601(c.at_ns)}, {"reason", c.reason}});
    if (c.status == MissionStatus::kRunning && started_at.empty()) started_at = Iso8601(c.at_ns);
  }
  json revisions = json::array();  // the formation changes in flight (docs/missions.md "Revisions")
  for (const RevisionRecord& r : registry_->Revisions(id)) {
    json change = json::parse(r.change_json, nullptr, false);
    if (change.is_discarded()) change = json::object();
    change["revision"] = r.revision;
    change["requested_at"] = Iso8601(r.at_ns);
    change.erase("mission_id");
    revisions.push_back(std::move(change));
  }
  std::lock_guard<std::mutex> lock(mu_);
  j = MissionJsonLocked(*rec);
  j["started_at"] = started_at.empty() ? json(nullptr) : json(started_at);
  j["history"] = history;
  j["revisions"] = revisions;
  try {
    j["mission"] = json::parse(rec->mission_json);
  } catch (const json::exception&) {
    j["mission"] = nullptr;
  }
  const bool active = active_ && active_->rec.id == id;
  if (active) {
    const double wall = std::max(0.0, std::min(Seconds(RealNs() - active_->rec.start_ns), active_->mission.duration_s));
    j["metrics"] = core::ToJson(active_->metrics->Result(wall));
    j["metrics_final"] = false;
    j["mission_time_s"] = active_->MissionTime(RealNs());
  } else if (!rec->metrics_json.empty()) {
    try {
      j["metrics"] = json::parse(rec->metrics_json);
    } catch (const json::exception&) {
      j["metrics"] = nullptr;
    }
    j["metrics_final"] = true;
  } else {
    j["metrics"] = nullptr;
    j["metrics_final"] = IsFinal(rec->status);
  }
  std::error_code ec;
  const fs::path log = LogPathOf(id);
  const bool have_log = fs::exists(log, ec);
  j["log"] = {{"available", have_log},
              {"bytes", have_log ? json(fs::file_size(log, ec)) : json(0)},
              {"href", "/api/v1/missions/" + id + "/log"},
              {"csv_href", "/api/v1/missions/" + id + "/log?format=csv"},
              {"mcap_href", "/api/v1/missions/" + id + "/log?format=mcap"}};
  if (active && active_->recorder && !active_->recorder->error().empty())
    j["log"]["error"] = active_->recorder->error();
  j["telemetry_href"] = "/api/v1/missions/" + id + "/telemetry";
  return j;
}

json MissionService::Agents() {
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  json out = json::array();
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;  // watched for a mission but never heard
    json j = {{"id", id}, {"status", AgentStateLocked(*a, mono)}};
    const std::int64_t last_mono = std::max(a->last_announce_mono, a->last_sample_mono);
    j["last_seen"] = Iso8601(a->last_seen_real);
    j["last_seen_age_s"] = Seconds(mono - last_mono);
    if (a->health) {
      const dds::AgentHealth& h = *a->health;
      j["role"] = core::ToString(h.role);
      j["host"] = h.host;
      j["pid"] = h.pid;
      j["version"] = h.version;
      j["mode"] = dds::ToString(h.mode);
      j["controller"] = h.controller;
      j["health"] = {{"agent_status", core::ToString(h.status)},
                     {"leader_id", h.leader_id},
                     {"mission_id", h.mission_id != 0 ? json(std::to_string(h.mission_id)) : json(nullptr)},
                     {"mission_name", h.mission_name},
                     {"mission_revision", h.mission_revision},
                     {"mission_time_s", h.mission_time_s}};
      dds::AddHealthCounters(j["health"], h);
    } else {
      j["role"] = a->latest ? core::ToString(a->latest->role) : "idle";
      j["host"] = nullptr;
    }
    if (a->latest) {
      const core::AgentSample& s = *a->latest;
      j["state"] = {
          {"t_s", s.t_s},
          {"agent_status", core::ToString(s.status)},
          {"role", core::ToString(s.role)},
          {"leader_id", s.leader_id},
          {"p_m", {s.p_W.x(), s.p_W.y(), s.p_W.z()}},
          {"v_m_s", {s.v_W.x(), s.v_W.y(), s.v_W.z()}},
          {"euler_rad", {s.euler_rad.x(), s.euler_rad.y(), s.euler_rad.z()}},
          {"error_m", std::isfinite(a->latest_error_m) ? json(a->latest_error_m) : json(nullptr)},
          {"rotor_saturated", s.rotor_saturated},
          {"mission_id", a->latest_dds_mission != 0 ? json(std::to_string(a->latest_dds_mission)) : json(nullptr)}};
      std::string server_mission;
      if (active_ && a->latest_dds_mission == active_->rec.dds_mission_id) server_mission = active_->rec.id;
      j["mission"] = server_mission.empty() ? json(nullptr) : json(server_mission);
    } else {
      j["state"] = nullptr;
      j["mission"] = nullptr;
    }
    out.push_back(j);
  }
  return out;
}

json MissionService::Health() {
  const int schema = registry_->schema_version();
  const auto counts = registry_->CountByStatus();
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  int alive = 0, lost = 0;
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;
    (AliveLocked(*a, mono) ? alive : lost)++;
  }
  std::string status = "ok";
  json j = {{"version", kVersion},
            {"uptime_s", Seconds(mono - boot_mono_ns_)},
            {"dds",
             {{"domain_id", opt_.domain_id},
              {"transport", transport_ != nullptr},
              {"announce_binding", opt_.announce_binding},
              {"announces_rejected", announces_rejected_.load()}}},
            {"registry", {{"schema_version", schema}, {"file", registry_->file().string()}}},
            {"agents", {{"alive", alive}, {"lost", lost}}},
            {"queue", counts.at(MissionStatus::kPending)}};
  if (active_) {
    j["active_mission"] = {{"id", active_->rec.id},
                           {"name", active_->rec.name},
                           {"phase", active_->phase == Tracker::Phase::kDispatched   ? "dispatched"
                                     : active_->phase == Tracker::Phase::kRecovering ? "recovering"
                                                                                     : "running"},
                           {"mission_time_s", active_->MissionTime(RealNs())}};
    if (active_->recorder && !active_->recorder->error().empty()) {
      status = "degraded";
      j["active_mission"]["recording_error"] = active_->recorder->error();
    }
  } else {
    j["active_mission"] = nullptr;
  }
  const StorageStatus st = Storage();
  j["storage"] = {{"status", ToString(st.state)},
                  {"message", st.message},
                  {"data_dir", opt_.data_dir.string()},
                  {"free_bytes", st.free_bytes ? json(*st.free_bytes) : json(nullptr)},
                  {"min_free_bytes", opt_.min_free_bytes},
                  {"since", st.since_real_ns != 0 ? json(Iso8601(st.since_real_ns)) : json(nullptr)},
                  {"deferred_writes", deferred_.size()}};
  if (!st.ok()) status = "degraded";
  j["status"] = status;
  return j;
}

}  // namespace swarm::server
