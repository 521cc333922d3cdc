// MissionService: the API's requests that change missions: submit and abort.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "service_internal.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace service_detail;

// ---- API ---------------------------------------------------------------------------------

json MissionService::Submit(std::string_view body) {
  core::Mission m;
  // core's parser is linear and bounds the text while parsing (size, nesting, values, array
  // lengths: core::ParseMissionText), so the body goes to it as it is.
  try {
    m = core::ParseMissionText(body);
  } catch (const core::MissionError& e) {
    throw ApiError(400, e.rule(), e.what(), e.path());
  }
  const std::vector<int> ids = m.AgentIds();
  {
    std::lock_guard<std::mutex> lock(mu_);
    const std::vector<int> missing = MissingAgentsLocked(ids, MonoNs());
    if (!missing.empty()) {
      const bool leader = std::find(missing.begin(), missing.end(), m.leader_id) != missing.end();
      throw ApiError(409, "agents_unavailable",
                     "not enough live agents for the mission: missing agent id" +
                         std::string(missing.size() > 1 ? "s " : " ") + IdList(missing) +
                         " (no announce on swarm/announce within " +
                         std::to_string(static_cast<int>(opt_.agent_timeout_s)) + " s)",
                     leader ? "/leader/id" : "/formation", json{{"missing_ids", missing}});
    }
  }
  if (const StorageStatus st = Storage(); !st.ok()) ThrowStorageError(st, "store the mission");
  MissionRecord rec;
  try {
    rec = registry_->Insert(m.name, core::ToJson(m).dump(), ids, m.duration_s, RealNs());
  } catch (const RegistryError& e) {
    if (!e.storage()) throw ApiError(503, "storage_error", std::string("cannot store the mission: ") + e.what(), "");
    NoteStorageFailure(e, "storing a new mission");
    ThrowStorageError(Storage(), "store the mission");
  }
  std::size_t ahead = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    StreamLocked(rec.id);
    dispatch_dirty_ = true;
    for (const auto& [id, s] : streams_) {
      if (id < rec.id) ++ahead;  // ids sort in submission order (zero-padded)
    }
  }
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.wake = true;
    in_.cv.notify_one();
  }
  spdlog::info("mission {} ({}) accepted: {} agents, {:.1f} s{}", rec.id, rec.name, ids.size(), m.duration_s,
               m.warnings.empty() ? "" : ", " + std::to_string(m.warnings.size()) + " warning(s)");
  // What the parser accepted but says about (core::Mission::warnings: a transition conflict the
  // safety filter resolves, docs/missions.md "safety").
  json warnings = json::array();
  for (const core::MissionWarning& w : m.warnings) {
    warnings.push_back({{"path", w.path}, {"code", w.code}, {"message", w.message}});
  }
  return {{"id", rec.id},
          {"status", "pending"},
          {"name", rec.name},
          {"agent_ids", ids},
          {"duration_s", m.duration_s},
          {"created_at", Iso8601(rec.created_ns)},
          {"queue_position", ahead},
          {"href", "/api/v1/missions/" + rec.id},
          {"warnings", warnings}};
}

json MissionService::Abort(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  if (rec->pruned_ns != 0) ThrowPruned(*rec);
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = RealNs();
  if (active_ && active_->rec.id == id) {
    if (transport_ != nullptr) transport_->PublishCommand(dds::CommandKind::kAbort, -1);
    Finish(MissionStatus::kAborted, "aborted by request", now);
    return {{"id", id}, {"status", "aborted"}};
  }
  const std::optional<MissionRecord> cur = registry_->Get(id);  // may have finished meanwhile
  if (!cur || IsFinal(cur->status)) {
    throw ApiError(409, "not_abortable",
                   "mission '" + id + "' is already " + std::string(ToString(cur ? cur->status : rec->status)),
                   "url.id", json{{"status", ToString(cur ? cur->status : rec->status)}});
  }
  if (const StorageStatus st = Storage(); !st.ok()) ThrowStorageError(st, "abort the mission");
  try {
    registry_->SetStatus(id, MissionStatus::kAborted, now, "aborted before it started");
  } catch (const RegistryError& e) {
    if (!e.storage()) throw;
    NoteStorageFailure(e, "aborting " + id);
    ThrowStorageError(Storage(), "abort the mission");
  }
  if (auto it = streams_.find(id); it != streams_.end()) {
    SseEvent e;
    e.text = std::make_shared<const std::string>(
        SseText(0, "status", StatusDetail(id, MissionStatus::kAborted, "aborted before it started", now, 0.0).dump()));
    it->second->Publish(e);
    it->second->Close();
    streams_.erase(it);
  }
  return {{"id", id}, {"status", "aborted"}};
}

}  // namespace swarm::server
