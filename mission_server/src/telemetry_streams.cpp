// MissionService: telemetry batches at the SSE rate (per mission and live), and opening a
// mission's telemetry (live stream or flight log) for the HTTP layer.
#include <cmath>

#include "service_internal.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using namespace service_detail;

void MissionService::EmitMissionBatches(std::int64_t real_ns) {
  Tracker& t = *active_;
  const double period = 1.0 / opt_.batch_rate_hz;
  const double t_now = t.MissionTime(real_ns) - kBatchSlack_s;
  if (t_now < period) return;
  const auto due = static_cast<std::uint64_t>(std::floor(t_now / period + 1e-9));
  if (due <= t.last_batch) return;
  std::vector<BatchAgent> agents;
  agents.reserve(t.rec.agent_ids.size());
  for (const int id : t.rec.agent_ids) {
    auto it = t.latest.find(id);
    if (it != t.latest.end()) agents.push_back(it->second);
  }
  for (std::uint64_t k = t.last_batch + 1; k <= due; ++k) {
    const double window_end = static_cast<double>(k) * period;
    for (BatchAgent& a : agents) a.stale = window_end - a.s.t_s > opt_.stale_s;
    SseEvent e;
    e.id = k;
    e.built_real_ns = RealNs();
    e.text = std::make_shared<const std::string>(
        SseText(k, "telemetry", TelemetryBatchJson(k, window_end, t.rec.id, e.built_real_ns, agents)));
    t.stream->Publish(e);
    ++batches_;
  }
  t.last_batch = due;
}

void MissionService::EmitLiveBatch(std::int64_t real_ns, std::int64_t mono_ns) {
  const std::int64_t period_ns = Ns(1.0 / opt_.batch_rate_hz);
  if (mono_ns < next_live_mono_ns_) return;
  next_live_mono_ns_ += period_ns;
  if (mono_ns - next_live_mono_ns_ > 5 * period_ns) next_live_mono_ns_ = mono_ns + period_ns;  // stalled: resync
  std::vector<BatchAgent> agents;
  agents.reserve(agents_.size());
  for (const auto& [id, a] : agents_) {
    if (!a->latest) continue;
    BatchAgent b;
    b.s = *a->latest;
    b.error_m = a->latest_error_m;
    b.stamp_ns = a->latest_stamp_ns;
    b.stale = Seconds(mono_ns - a->last_sample_mono) > opt_.stale_s;
    agents.push_back(b);
  }
  const std::uint64_t k = ++live_seq_;
  SseEvent e;
  e.id = k;
  e.built_real_ns = real_ns;
  e.text = std::make_shared<const std::string>(SseText(
      k, "telemetry",
      TelemetryBatchJson(k, Seconds(mono_ns - boot_mono_ns_), active_ ? active_->rec.id : "", real_ns, agents)));
  live_.Publish(e);
  ++batches_;
}

// ---- telemetry --------------------------------------------------------------------------

MissionService::MissionTelemetry MissionService::OpenMissionTelemetry(const std::string& id,
                                                                      std::optional<std::uint64_t> last_event_id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  if (rec->pruned_ns != 0) ThrowPruned(*rec);
  MissionTelemetry out;
  out.mission_id = id;
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = RealNs();
  auto it = streams_.find(id);
  if (it != streams_.end() && !it->second->closed()) {
    out.live = it->second->Subscribe(last_event_id);
    MissionStatus st = rec->status;
    std::string reason = rec->reason;
    if (active_ && active_->rec.id == id) st = active_->rec.status;
    out.status_event = SseText(
        0, "status", StatusDetail(id, st, reason, now, rec->start_ns != 0 ? Seconds(now - rec->start_ns) : 0.0).dump());
    out.status_event += SeparationEventsLocked(id);  // the pairs too close now
    return out;
  }
  // Finished (or about to be, with the stream already closed): replay the log.
  const std::optional<MissionRecord> cur = registry_->Get(id);
  const MissionRecord& r = cur ? *cur : *rec;
  out.status_event = SseText(0, "status", StatusDetail(id, r.status, r.reason, now, 0.0).dump());
  std::error_code ec;
  if (fs::exists(LogPathOf(id), ec)) out.log = LogPathOf(id);
  return out;
}

std::shared_ptr<Subscription> MissionService::OpenLiveTelemetry(std::optional<std::uint64_t> last_event_id,
                                                                std::string* first) {
  std::lock_guard<std::mutex> lock(mu_);  // no separation event between the two
  if (first != nullptr) *first = SeparationEventsLocked("");
  return live_.Subscribe(last_event_id);
}

fs::path MissionService::LogFile(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  if (rec->pruned_ns != 0) ThrowPruned(*rec);
  std::error_code ec;
  const fs::path p = LogPathOf(id);
  if (!fs::exists(p, ec)) {
    throw ApiError(404, "no_flight_log",
                   "mission '" + id + "' has no flight log yet (status " + std::string(ToString(rec->status)) + ")",
                   "url.id");
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (active_ && active_->rec.id == id && active_->recorder) active_->recorder->Flush();
  return p;
}

}  // namespace swarm::server
