// MissionService: the mission lifecycle on the worker thread: recovery after a restart,
// dispatch, the state machine (Tick) and the end of a mission.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "service_internal.hpp"
#include "swarm/core/agent_core.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace service_detail;

namespace {

/// The flight-log header of a mission record: a new log and a resumed one alike.
flightlog::Header LogHeaderOf(const MissionRecord& rec, std::int64_t start_ns, const ServiceOptions& opt) {
  flightlog::Header h;
  h.mission_json = rec.mission_json;
  h.dt_s = core::kControlPeriod_s;
  h.log_period_s = opt.log_period_s;
  h.agent_ids = rec.agent_ids;
  h.producer = opt.producer + " " + kVersion;
  h.start_unix_ns = start_ns;
  return h;
}

bool InFlight(core::AgentStatus s) {
  return s == core::AgentStatus::kFlying || s == core::AgentStatus::kHovering || s == core::AgentStatus::kLanding;
}

}  // namespace

void MissionService::Recover() {
  const std::int64_t now = RealNs();
  std::vector<MissionRecord> unfinished = registry_->Unfinished();
  std::vector<MissionRecord> dispatched;
  for (auto& r : unfinished) {
    if (r.dds_mission_id != 0) {
      dispatched.push_back(r);
    } else {
      streams_[r.id] = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
    }
  }
  // At most one mission is dispatched at a time; an older one left over is interrupted.
  for (std::size_t i = 0; i + 1 < dispatched.size(); ++i) {
    const std::string id = dispatched[i].id;
    StoreOrDefer("status interrupted of " + id, [this, id, now] {
      registry_->SetStatus(id, MissionStatus::kInterrupted, now,
                           "server restarted; a later mission had been dispatched");
    });
  }
  if (dispatched.empty()) return;
  MissionRecord rec = dispatched.back();
  auto t = std::make_unique<Tracker>();
  try {
    t->mission = core::ParseMissionText(rec.mission_json);
  } catch (const core::MissionError& e) {
    const std::string why = std::string("stored mission unreadable: ") + e.what();
    StoreOrDefer("status interrupted of " + rec.id,
                 [this, id = rec.id, now, why] { registry_->SetStatus(id, MissionStatus::kInterrupted, now, why); });
    return;
  }
  t->rec = rec;
  t->msg.mission_id = rec.dds_mission_id;
  t->msg.start_time_ns = rec.start_ns;
  t->msg.mission = t->mission;
  t->msg.revision = rec.revision;  // the stored mission_json is the latest revision
  last_dds_id_ = std::max(last_dds_id_, rec.dds_mission_id);
  t->metrics = std::make_unique<FormationMetrics>(t->mission);
  t->stream = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
  const flightlog::Header h = LogHeaderOf(rec, rec.start_ns, opt_);
  Tracker* tp = t.get();
  try {
    t->recorder = MissionRecorder::Resume(
        LogPathOf(rec.id), h,
        [tp](const flightlog::Record& r) {
          if (r.kind != flightlog::Record::Kind::kState) return;
          ProcessedSample p;
          p.s = r.state.sample;
          p.error_m = r.state.true_error_m.value_or(r.state.sample.error_m);
          if (tp->metrics->Check(p.s) != SampleVerdict::kAccepted) return;
          tp->metrics->AddProcessed(p);
          BatchAgent a;
          a.s = p.s;
          a.error_m = p.error_m.norm();
          tp->latest[p.s.agent_id] = a;
          tp->last_status[p.s.agent_id] = p.s.status;
        },
        opt_.flush_period_s);
  } catch (const std::exception& e) {
    spdlog::error("recovery of {}: cannot resume its flight log: {}", rec.id, e.what());
  }
  const double t_now = Seconds(now - rec.start_ns);
  if (t_now > rec.duration_s + opt_.complete_grace_s) {
    active_ = std::move(t);
    Finish(MissionStatus::kInterrupted, "the server was down when the mission ended", now);
    return;
  }
  t->recover_deadline_real_ns = now + Ns(opt_.recover_timeout_s);
  t->last_batch = t_now > 0.0 ? static_cast<std::uint64_t>(std::floor(t_now * opt_.batch_rate_hz)) : 0;
  if (now < rec.start_ns) {
    // Not started yet: the agents may or may not hold it; the same id is harmless to repeat.
    t->phase = Tracker::Phase::kDispatched;
    if (transport_ != nullptr) transport_->PublishMission(t->msg);
  } else {
    t->phase = Tracker::Phase::kRecovering;
  }
  for (const int id : rec.agent_ids) Watch(id);
  if (t->recorder) t->recorder->Event(t_now, "server_restart", json{{"at", Iso8601(now)}}.dump());
  streams_[rec.id] = t->stream;
  spdlog::info("recovery: mission {} ({}) was {} at the restart, t = {:.1f} s; waiting up to {:.0f} s for its agents",
               rec.id, rec.name, ToString(rec.status), t_now, opt_.recover_timeout_s);
  active_ = std::move(t);
}

// ---- worker: state machine -------------------------------------------------------------

bool MissionService::AliveLocked(const AgentInfo& a, std::int64_t mono_ns) const {
  if (a.gone) return false;
  const std::int64_t timeout = Ns(opt_.agent_timeout_s);
  const bool announce_fresh = a.health && mono_ns - a.last_announce_mono <= timeout;
  const bool sample_fresh = a.latest && mono_ns - a.last_sample_mono <= std::min<std::int64_t>(timeout, kNsPerS);
  return announce_fresh || sample_fresh;
}

std::string MissionService::AgentStateLocked(const AgentInfo& a, std::int64_t mono_ns) const {
  if (!AliveLocked(a, mono_ns)) return "lost";
  core::AgentStatus st = core::AgentStatus::kIdle;
  std::uint64_t mission = 0;
  // The newer of the last sample and the last announce.
  if (a.latest && (!a.health || a.last_sample_mono >= a.last_announce_mono)) {
    st = a.latest->status;
    mission = a.latest_dds_mission;
  } else if (a.health) {
    st = a.health->status;
    mission = a.health->mission_id;
  }
  return mission != 0 && InFlight(st) ? "flying" : "idle";
}

std::vector<int> MissionService::MissingAgentsLocked(const std::vector<int>& ids, std::int64_t mono_ns) const {
  std::vector<int> missing;
  for (const int id : ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !AliveLocked(*it->second, mono_ns)) missing.push_back(id);
  }
  return missing;
}

std::shared_ptr<TelemetryStream> MissionService::StreamLocked(const std::string& mission_id) {
  auto& s = streams_[mission_id];
  if (!s) s = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
  return s;
}

void MissionService::PublishStatus(Tracker& t, MissionStatus st, const std::string& reason, std::int64_t real_ns) {
  const json d = StatusDetail(t.rec.id, st, reason, real_ns, t.MissionTime(real_ns));
  const std::string text = d.dump();
  if (t.recorder) t.recorder->Event(t.MissionTime(real_ns), "mission_status", text);
  if (t.stream) {
    SseEvent e;
    e.text = std::make_shared<const std::string>(SseText(0, "status", text));
    e.built_real_ns = real_ns;
    t.stream->Publish(e);
  }
}

void MissionService::DispatchNext(std::int64_t real_ns) {
  const std::int64_t mono = MonoNs();
  // A mission that cannot be recorded waits in the queue until the storage is back.
  if (!deferred_.empty() || !Storage().ok()) return;
  // The head of the queue only (not every queued mission: at 20 submissions/s the queue
  // holds thousands); one that fails is marked so and the next one is looked at.
  for (std::optional<MissionRecord> next = registry_->NextPending(); next && deferred_.empty();
       next = registry_->NextPending()) {
    const MissionRecord& rec = *next;
    core::Mission mission;
    try {
      mission = core::ParseMissionText(rec.mission_json);
    } catch (const core::MissionError& e) {
      const std::string why = std::string("stored mission unreadable: ") + e.what();
      StoreOrDefer("status failed of " + rec.id, [this, id = rec.id, real_ns, why] {
        registry_->SetStatus(id, MissionStatus::kFailed, real_ns, why);
      });
      continue;
    }
    const std::vector<int> missing = MissingAgentsLocked(rec.agent_ids, mono);
    if (!missing.empty()) {
      const std::string why = "agents not available when the mission's turn came: " + IdList(missing);
      StoreOrDefer("status failed of " + rec.id, [this, id = rec.id, real_ns, why] {
        registry_->SetStatus(id, MissionStatus::kFailed, real_ns, why);
      });
      if (auto it = streams_.find(rec.id); it != streams_.end()) {
        SseEvent e;
        e.text = std::make_shared<const std::string>(
            SseText(0, "status", StatusDetail(rec.id, MissionStatus::kFailed, why, real_ns, 0.0).dump()));
        it->second->Publish(e);
        it->second->Close();
        streams_.erase(it);
      }
      spdlog::warn("mission {} failed: {}", rec.id, why);
      continue;
    }
    auto t = std::make_unique<Tracker>();
    t->rec = rec;
    t->mission = mission;
    t->metrics = std::make_unique<FormationMetrics>(mission);
    t->stream = StreamLocked(rec.id);
    // The DDS mission id must differ from any earlier one the agents may still hold, also
    // across server restarts with a fresh data directory: the dispatch time in ns.
    const std::uint64_t dds_id = std::max<std::uint64_t>(static_cast<std::uint64_t>(real_ns), last_dds_id_ + 1);
    last_dds_id_ = dds_id;
    const std::int64_t start_ns = real_ns + Ns(opt_.start_delay_s);
    try {
      registry_->SetDispatched(rec.id, dds_id, start_ns);
    } catch (const RegistryError& e) {
      if (!e.storage()) throw;
      NoteStorageFailure(e, "dispatching " + rec.id);
      return;  // still pending; dispatched when the storage is back
    }
    t->rec.dds_mission_id = dds_id;
    t->rec.start_ns = start_ns;
    t->msg.mission_id = dds_id;
    t->msg.start_time_ns = start_ns;
    t->msg.mission = mission;
    const flightlog::Header h = LogHeaderOf(rec, start_ns, opt_);
    try {
      t->recorder = std::make_unique<MissionRecorder>(LogPathOf(rec.id), h, opt_.flush_period_s);
    } catch (const std::exception& e) {
      spdlog::error("mission {}: cannot create its flight log: {} (flying it unrecorded)", rec.id, e.what());
    }
    t->phase = Tracker::Phase::kDispatched;
    t->last_sample_real_ns = start_ns;
    for (const int id : rec.agent_ids) Watch(id);
    PublishStatus(*t, MissionStatus::kPending, "dispatched to the agents; starts at " + Iso8601(start_ns), real_ns);
    if (transport_ != nullptr) transport_->PublishMission(t->msg);
    ++missions_started_;
    spdlog::info("mission {} ({}) dispatched as DDS mission {}, {} agents, start in {:.1f} s", rec.id, rec.name, dds_id,
                 rec.agent_ids.size(), opt_.start_delay_s);
    active_ = std::move(t);
    return;
  }
}

void MissionService::Finish(MissionStatus st, const std::string& reason, std::int64_t real_ns) {
  if (!active_) return;
  Tracker& t = *active_;
  t.scratch.clear();
  t.metrics->Flush(true, t.scratch);
  for (const ProcessedSample& p : t.scratch) {
    if (t.recorder) t.recorder->Write(p.s, p.error_m);
  }
  const double wall = std::max(0.0, std::min(Seconds(real_ns - t.rec.start_ns), t.mission.duration_s));
  const std::string metrics = core::ToJson(t.metrics->Result(wall)).dump();
  try {
    StoreOrDefer("final status " + std::string(ToString(st)) + " of " + t.rec.id,
                 [this, id = t.rec.id, st, real_ns, reason, metrics] {
                   registry_->SetStatus(id, st, real_ns, reason, metrics);
                 });
  } catch (const std::exception& e) {
    spdlog::error("mission {}: cannot store its final status {}: {}", t.rec.id, ToString(st), e.what());
  }
  t.avoidance.Finish();
  PublishAvoidance(t, real_ns);
  PublishStatus(t, st, reason, real_ns);
  if (t.recorder) t.recorder->Close();
  if (t.stream) t.stream->Close();
  if (auto it = streams_.find(t.rec.id); it != streams_.end()) {
    dropped_clients_closed_ += it->second->dropped();
    streams_.erase(it);
  }
  spdlog::info("mission {} ({}): {}{}{}", t.rec.id, t.rec.name, ToString(st), reason.empty() ? "" : ": ", reason);
  active_.reset();
  dispatch_dirty_ = true;
}

std::vector<int> MissionService::AnnouncingFlyingLocked(const Tracker& t, std::int64_t mono_ns) const {
  std::vector<int> flying;
  for (const int id : t.rec.agent_ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !it->second->health || !AliveLocked(*it->second, mono_ns)) continue;
    const dds::AgentHealth& h = *it->second->health;
    if (h.mission_id == t.msg.mission_id && h.status == core::AgentStatus::kFlying) flying.push_back(id);
  }
  return flying;
}

void MissionService::ServeBehindAgentsLocked(Tracker& t, std::int64_t mono_ns) {
  // swarm/mission is reliable and transient local, and yet once one host of two never received
  // a formation change's revision (ServerAvoidance, docs/testing.md): its agents flew the old
  // slots, and nothing said so. Agents announce the revision they fly; one that still announces
  // an older one a while after the revision went out is served it again, at growing intervals
  // (an agent that rejects the revision says why in its last_error: it is not served forever).
  if (t.msg.revision == 0 || transport_ == nullptr || mono_ns < t.serve_again_mono_ns) return;
  if (mono_ns - t.revision_published_mono_ns < kServeAgainAfterNs) return;
  std::vector<int> behind;
  for (const int id : t.rec.agent_ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !it->second->health || !AliveLocked(*it->second, mono_ns)) continue;
    const dds::AgentHealth& h = *it->second->health;
    // An announce written after the revision had time to arrive, that names an older one.
    if (h.mission_id == t.msg.mission_id && h.mission_revision < t.msg.revision &&
        it->second->last_announce_mono - t.revision_published_mono_ns >= kServeAgainAfterNs) {
      behind.push_back(id);
    }
  }
  if (behind.empty()) return;
  t.serve_again_interval_ns =
      std::min(2 * std::max(t.serve_again_interval_ns, kServeAgainAfterNs / 2), kServeAgainMaxIntervalNs);
  t.serve_again_mono_ns = mono_ns + t.serve_again_interval_ns;
  ++missions_served_again_;
  spdlog::warn("mission {}: agents {} announce an older revision than {}, published {:.1f} s ago: publishing it again",
               t.rec.id, IdList(behind), t.msg.revision,
               static_cast<double>(mono_ns - t.revision_published_mono_ns) * 1e-9);
  transport_->PublishMission(t.msg);
}

std::string MissionService::ClockNotesLocked(const Tracker& t) const {
  std::string notes;
  for (const int id : t.rec.agent_ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !it->second->health) continue;
    const dds::AgentHealth& h = *it->second->health;
    if (h.mission_id != t.msg.mission_id) continue;
    std::string why;
    if (h.clock_state == dds::ClockState::kRefused) {
      char off[64];
      std::snprintf(off, sizeof(off), "%+.1f ms", static_cast<double>(h.clock_offset_ns) * 1e-6);
      why = "its clock is " + std::string(off) + " off the server's, above its --max-clock-offset-ms";
    } else if (h.clock_state == dds::ClockState::kWaiting) {
      why = "it has no estimate of its clock's offset to the server's (swarm/timesync)";
    } else {
      continue;
    }
    notes += "; agent " + std::to_string(id) + " did not fly it: " + why;
  }
  return notes;
}

void MissionService::Tick(std::int64_t real_ns, std::int64_t mono_ns) {
  if (!active_ && (dispatch_dirty_ || mono_ns >= next_dispatch_check_mono_ns_)) {
    dispatch_dirty_ = false;
    next_dispatch_check_mono_ns_ = mono_ns + kNsPerS;
    DispatchNext(real_ns);
  }
  if (active_) {
    Tracker& t = *active_;
    const double t_now = t.MissionTime(real_ns);
    switch (t.phase) {
      case Tracker::Phase::kDispatched:
        if (real_ns >= t.rec.start_ns) {
          t.phase = Tracker::Phase::kRunning;
          t.last_sample_real_ns = std::max(t.last_sample_real_ns, real_ns);
          StoreOrDefer("status running of " + t.rec.id, [this, id = t.rec.id, real_ns] {
            registry_->SetStatus(id, MissionStatus::kRunning, real_ns, "started");
          });
          t.rec.status = MissionStatus::kRunning;
          PublishStatus(t, MissionStatus::kRunning, "started", real_ns);
        }
        break;
      case Tracker::Phase::kRecovering:
        if (t.got_sample) {
          t.phase = Tracker::Phase::kRunning;
          const std::string why = "tracking resumed after a server restart";
          StoreOrDefer("status running of " + t.rec.id, [this, id = t.rec.id, real_ns, why] {
            registry_->SetStatus(id, MissionStatus::kRunning, real_ns, why);
          });
          t.rec.status = MissionStatus::kRunning;
          PublishStatus(t, MissionStatus::kRunning, why, real_ns);
          // Serve it again on the transient-local topic for agents that join late.
          if (transport_ != nullptr) transport_->PublishMission(t.msg);
          spdlog::info("recovery: mission {} is still flown; tracking it again at t = {:.1f} s", t.rec.id, t_now);
        } else if (real_ns >= t.recover_deadline_real_ns) {
          // No state sample yet. If its agents announce that they fly it, the state readers
          // are still matching (slow discovery on a loaded host): keep waiting while they do,
          // up to the mission's end. Only a mission no agent announces is interrupted.
          const std::vector<int> flying = AnnouncingFlyingLocked(t, mono_ns);
          if (!flying.empty() && t_now < t.mission.duration_s + opt_.complete_grace_s) {
            t.recover_deadline_real_ns = real_ns + Ns(opt_.recover_timeout_s);
            std::uint64_t rejected = 0;
            for (const auto& [why, n] : rejected_) rejected += n;
            std::string ids;
            for (const int id : flying) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
            spdlog::warn(
                "recovery: mission {}: agents {} announce that they fly it but no state sample was accepted "
                "yet ({} rejected, {} of other missions); waiting another {:.0f} s",
                t.rec.id, ids, rejected, samples_other_mission_, opt_.recover_timeout_s);
            break;
          }
          Finish(MissionStatus::kInterrupted,
                 flying.empty() ? "server restarted and no agent was flying the mission within " +
                                      std::to_string(static_cast<int>(opt_.recover_timeout_s)) + " s"
                                : "server restarted; its agents announced the mission but no state sample arrived "
                                  "before its end",
                 real_ns);
          return;
        }
        break;
      case Tracker::Phase::kRunning: {
        const auto& prog = t.metrics->progress();
        // The last sample an agent publishes within the mission is at duration - period. An
        // agent whose newest is one period before that may have lost its last one (best
        // effort): it is not behind. Once the duration has passed, the last samples are
        // waited for up to kLastSampleWait_s (a late delivery, a receive thread held up on a
        // busy CPU); an agent that only lost its last sample costs that much.
        std::vector<int> behind;
        bool all_last = true;
        for (const int id : t.rec.agent_ids) {
          auto it = prog.find(id);
          const double newest = it == prog.end() ? -1e300 : it->second;
          if (newest < t.mission.duration_s - 2.0 * opt_.log_period_s) behind.push_back(id);
          if (newest < t.mission.duration_s - 1.5 * opt_.log_period_s) all_last = false;
        }
        if (t_now >= t.mission.duration_s && behind.empty() &&
            (all_last || t_now >= t.mission.duration_s + kLastSampleWait_s)) {
          // Every batch of the mission's duration goes out before the stream closes.
          EmitMissionBatches(std::max(real_ns, t.rec.start_ns + Ns(t.mission.duration_s + kBatchSlack_s)));
          Finish(MissionStatus::kCompleted, "", real_ns);
          return;
        }
        if (t_now >= t.mission.duration_s + opt_.complete_grace_s) {
          if (behind.size() == t.rec.agent_ids.size() && prog.empty()) {
            Finish(MissionStatus::kFailed, "no telemetry from any agent", real_ns);
          } else {
            Finish(MissionStatus::kCompleted,
                   "no samples up to the end from agents " + IdList(behind) + ClockNotesLocked(t), real_ns);
          }
          return;
        }
        if (Seconds(real_ns - t.last_sample_real_ns) > opt_.no_telemetry_fail_s) {
          // Live agents that announce that they fly it are not lost: the server's state
          // readers are not matched (yet, or again), e.g. a restarted server on a loaded host
          // whose endpoint discovery is slow. Wait while they announce it, up to its end.
          if (const std::vector<int> flying = AnnouncingFlyingLocked(t, mono_ns); !flying.empty()) {
            t.last_sample_real_ns = real_ns;  // re-armed: checked again in no_telemetry_fail_s
            spdlog::warn(
                "mission {}: no state sample for {:.0f} s, but agents {} announce that they fly it; "
                "waiting for their samples",
                t.rec.id, opt_.no_telemetry_fail_s, IdList(flying));
            break;
          }
          Finish(MissionStatus::kFailed,
                 "no telemetry from any agent for " + std::to_string(static_cast<int>(opt_.no_telemetry_fail_s)) +
                     " s (all agents lost)",
                 real_ns);
          return;
        }
        break;
      }
    }
    ServeBehindAgentsLocked(t, mono_ns);
    // Followers waiting for a leader that fell silent.
    t.scratch.clear();
    t.metrics->Flush(false, t.scratch);
    for (const ProcessedSample& p : t.scratch) {
      if (t.recorder) t.recorder->Write(p.s, p.error_m);
      BatchAgent b;
      b.s = p.s;
      b.error_m = p.error_m.norm();
      b.stamp_ns = p.stamp_ns;
      t.latest[p.s.agent_id] = b;
    }
    if (t.phase == Tracker::Phase::kRunning) EmitMissionBatches(real_ns);
    if (t.recorder) t.recorder->MaybeFlush(mono_ns);
  }
  EmitLiveBatch(real_ns, mono_ns);
}

}  // namespace swarm::server
