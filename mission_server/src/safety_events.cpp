// MissionService: the safety events of the running mission (docs/api.md "Telemetry (SSE)"),
// on the mission's stream and the live stream, and in the flight log (a replay sends them
// again): `separation`, each episode of a pair closer than the mission's
// safety.min_separation_m, when it starts and when it is cleared; `avoidance`, each episode
// of an agent's safety filter, for each neighbour (or the fence) it gives way to and when it
// lets go.
#include "service_internal.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace service_detail;

namespace {

std::string SeparationJson(const std::string& mission_id, const core::SeparationEpisode& e, double limit_m) {
  json d = {{"mission_id", mission_id},   {"a", e.id_a},        {"b", e.id_b},
            {"distance_m", e.distance_m}, {"limit_m", limit_m}, {"t_s", e.t_s}};
  if (e.cleared) d["cleared"] = true;
  return d.dump();
}

std::string AvoidanceJson(const std::string& mission_id, const AvoidanceEvent& e) {
  json d = {{"mission_id", mission_id}, {"agent", e.agent}, {"t_s", e.t_s}};
  if (e.released) {
    d["released"] = true;
    d["active_s"] = e.active_s;
  } else {
    d["with"] = e.with >= 0 ? json(e.with) : json(nullptr);
    d["fence"] = e.fence;
  }
  return d.dump();
}

}  // namespace

void MissionService::PublishSafetyEvent(Tracker& t, std::string_view name, double t_s, const std::string& data,
                                        std::int64_t real_ns) {
  if (t.recorder) t.recorder->Event(t_s, name, data);
  SseEvent ev;
  ev.text = std::make_shared<const std::string>(SseText(0, name, data));
  ev.built_real_ns = real_ns;
  if (t.stream) t.stream->Publish(ev);
  live_.Publish(ev);
}

void MissionService::PublishSeparation(Tracker& t, std::int64_t real_ns) {
  t.episodes.clear();
  t.metrics->TakeSeparationEpisodes(t.episodes);
  const double limit = t.mission.safety.min_separation_m;
  for (const core::SeparationEpisode& e : t.episodes) {
    if (!e.cleared) ++separation_violations_;
    PublishSafetyEvent(t, "separation", e.t_s, SeparationJson(t.rec.id, e, limit), real_ns);
  }
}

void MissionService::PublishAvoidance(Tracker& t, std::int64_t real_ns) {
  t.avoidance_events.clear();
  t.avoidance.TakeEvents(t.avoidance_events);
  for (const AvoidanceEvent& e : t.avoidance_events) {
    if (e.starts) ++avoidance_episodes_;
    PublishSafetyEvent(t, "avoidance", e.t_s, AvoidanceJson(t.rec.id, e), real_ns);
  }
}

std::string MissionService::SeparationEventsLocked(const std::string& mission_id) const {
  if (!active_ || (!mission_id.empty() && active_->rec.id != mission_id)) return "";
  std::string out;
  const double limit = active_->mission.safety.min_separation_m;
  for (const core::SeparationEpisode& e : active_->metrics->separation().Active()) {
    out += SseText(0, "separation", SeparationJson(active_->rec.id, e, limit));
  }
  return out;
}

}  // namespace swarm::server
