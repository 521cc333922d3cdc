// MissionService: formation changes while a mission flies (docs/api.md "POST
// /api/v1/missions/{id}/formation", docs/missions.md "Revisions"): the change becomes the next
// revision of the running mission (core::ReviseFormation), stored, recorded in the flight log,
// and published on swarm/mission for the agents.
#include <spdlog/spdlog.h>

#include "service_internal.hpp"
#include "swarm/core/mission_revision.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace service_detail;

json MissionService::ChangeFormation(const std::string& id, std::string_view body) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  if (rec->pruned_ns != 0) ThrowPruned(*rec);
  json request;
  try {
    request = json::parse(body);
  } catch (const json::exception& e) {
    throw ApiError(422, "invalid_json", std::string("formation change (root): the body is not JSON: ") + e.what(), "");
  }
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = RealNs();
  if (!active_ || active_->rec.id != id || active_->phase != Tracker::Phase::kRunning) {
    const std::optional<MissionRecord> cur = registry_->Get(id);
    const std::string status(ToString(cur ? cur->status : rec->status));
    throw ApiError(409, "not_running",
                   "mission '" + id + "' is " + status + "; formations change only while a mission is running",
                   "url.id", json{{"status", status}});
  }
  Tracker& t = *active_;
  const double now_s = t.MissionTime(now);
  core::Mission revised;
  try {
    revised = core::ReviseFormation(t.mission, request, now_s);
  } catch (const core::RevisionConflict& e) {
    throw ApiError(409, e.rule(), e.what(), e.path(), json{{"mission_time_s", now_s}});
  } catch (const core::MissionError& e) {
    throw ApiError(422, e.rule(), e.what(), e.path());
  }
  const std::uint32_t revision = t.msg.revision + 1;
  const core::FormationEvent& ev = revised.events.back();
  json effective = core::ToJson(revised);
  json assignment = json::array();
  for (const core::SlotSpec& s : ev.slots) {
    assignment.push_back({{"id", s.id}, {"offset_m", json::array({s.offset_m.x(), s.offset_m.y(), s.dz_m})}});
  }
  // The new event's warnings (a conflict the safety filter resolves, docs/missions.md "Safety").
  const std::string event_path = "/events/" + std::to_string(revised.events.size() - 1);
  json warnings = json::array();
  for (const core::MissionWarning& w : revised.warnings) {
    if (w.path == event_path) warnings.push_back({{"path", w.path}, {"code", w.code}, {"message", w.message}});
  }
  json change = {{"mission_id", id},
                 {"revision", revision},
                 {"at_s", ev.at_s},
                 {"transition_s", ev.transition_s},
                 {"assign", core::ToString(ev.assign)},
                 {"formation", effective["events"].back()["formation"]},
                 {"assignment", assignment},
                 {"warnings", warnings}};
  if (const StorageStatus st = Storage(); !st.ok()) ThrowStorageError(st, "store the formation change");
  const std::string mission_json = effective.dump();
  try {
    registry_->AddRevision(id, revision, mission_json, now, change.dump());
  } catch (const RegistryError& e) {
    if (!e.storage()) throw ApiError(503, "storage_error", std::string("cannot store the change: ") + e.what(), "");
    NoteStorageFailure(e, "storing revision " + std::to_string(revision) + " of " + id);
    ThrowStorageError(Storage(), "store the formation change");
  }
  t.mission = revised;
  t.msg.mission = revised;
  t.msg.revision = revision;
  t.rec.mission_json = mission_json;
  t.rec.revision = revision;
  t.metrics->ApplyRevision(revised);
  json detail = change;
  detail["requested_at_s"] = now_s;
  if (t.recorder) t.recorder->Event(now_s, "mission_revision", detail.dump());
  if (t.stream) {
    SseEvent e;
    e.text = std::make_shared<const std::string>(SseText(0, "revision", detail.dump()));
    t.stream->Publish(e);
  }
  if (transport_ != nullptr) transport_->PublishMission(t.msg);
  t.revision_published_mono_ns = MonoNs();
  t.serve_again_mono_ns = 0;
  t.serve_again_interval_ns = 0;
  spdlog::info("mission {} revision {}: formation change at {:.3f} s over {:.3f} s (requested at {:.3f} s)", id,
               revision, ev.at_s, ev.transition_s, now_s);
  return change;
}

}  // namespace swarm::server
