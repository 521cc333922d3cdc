// The HTTP layer: SSE telemetry streams (live, or a finished mission's flight log replayed).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "http_internal.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/replay.hpp"
#include "swarm/server/time_util.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace http_detail;

// ---- SSE -------------------------------------------------------------------------------

namespace {

class SseSession {
 public:
  SseSession(const HttpOptions& opt, const std::atomic<bool>& stopping, std::size_t queue, std::string first,
             std::string mission_id)
      : opt_(opt), stopping_(stopping), queue_(queue), first_(std::move(first)), mission_id_(std::move(mission_id)) {}

  std::shared_ptr<Subscription> live;
  std::unique_ptr<LogReplayer> replay;
  double speed = 1.0;
  std::string end_reason = "end";

  /// One step of the chunked provider: false ends the response (client gone).
  bool Step(httplib::DataSink& sink) {
    try {
      return StepImpl(sink);
    } catch (const std::exception& e) {
      spdlog::warn("SSE: {}", e.what());
      const std::string t = ": error: " + std::string(e.what()) + "\n\n";
      sink.write(t.data(), t.size());
      sink.done();
      return true;
    }
  }

  void Cancel() {
    if (live) live->Cancel();
  }

 private:
  bool Write(httplib::DataSink& sink, const std::string& s) {
    if (!sink.write(s.data(), s.size())) return false;
    last_write_ = MonoNs();
    return true;
  }
  bool End(httplib::DataSink& sink) {
    const json d = {{"mission_id", mission_id_.empty() ? json(nullptr) : json(mission_id_)}, {"reason", end_reason}};
    if (!Write(sink, "event: end\ndata: " + d.dump() + "\n\n")) return false;
    sink.done();
    return true;
  }
  std::chrono::milliseconds WaitSlice() const {
    const auto hb = static_cast<std::int64_t>(opt_.heartbeat_s * 1e9);
    const std::int64_t left = std::max<std::int64_t>(0, last_write_ + hb - MonoNs());
    return std::chrono::milliseconds(std::clamp<std::int64_t>(left / 1'000'000, 1, 250));
  }
  bool MaybeHeartbeat(httplib::DataSink& sink) {
    if (MonoNs() - last_write_ >= static_cast<std::int64_t>(opt_.heartbeat_s * 1e9)) {
      return Write(sink, ": heartbeat\n\n");
    }
    return true;
  }

  bool StepImpl(httplib::DataSink& sink) {
    if (stopping_.load()) {
      end_reason = "server_stopping";
      return End(sink);
    }
    if (!sent_first_) {
      sent_first_ = true;
      return Write(sink, "retry: 2000\n: swarm_server telemetry\n\n" + first_);
    }
    if (live) {
      SseEvent e;
      switch (live->Next(e, WaitSlice())) {
        case Subscription::Pop::kEvent:
          return Write(sink, *e.text);
        case Subscription::Pop::kTimeout:
          return MaybeHeartbeat(sink);
        case Subscription::Pop::kClosed:
          end_reason = "mission_finished";
          return End(sink);
        case Subscription::Pop::kDropped:
          spdlog::warn("SSE: a client fell behind by {} batches and was dropped", queue_);
          return false;
      }
      return false;
    }
    if (replay) {
      if (!pending_) {
        SseEvent e;
        double t = 0.0;
        if (!replay->Next(e, t)) {
          end_reason = replay->truncated() ? "log_truncated" : "replay_finished";
          return End(sink);
        }
        pending_ = std::make_pair(std::move(e), t);
      }
      if (speed > 0.0) {
        const std::int64_t now = MonoNs();
        if (std::isnan(t0_s_)) {
          t0_s_ = pending_->second;
          t0_mono_ = now;
        }
        const auto due = t0_mono_ + static_cast<std::int64_t>((pending_->second - t0_s_) / speed * 1e9);
        if (now < due) {
          const auto slice = std::min<std::int64_t>(due - now, WaitSlice().count() * 1'000'000);
          std::this_thread::sleep_for(std::chrono::nanoseconds(slice));
          return MaybeHeartbeat(sink);
        }
      }
      const bool ok = Write(sink, *pending_->first.text);
      pending_.reset();
      return ok;
    }
    end_reason = "no_flight_log";
    return End(sink);
  }

  const HttpOptions& opt_;
  const std::atomic<bool>& stopping_;
  std::size_t queue_;
  std::string first_;
  std::string mission_id_;
  bool sent_first_ = false;
  std::int64_t last_write_ = MonoNs();
  double t0_s_ = std::nan("");
  std::int64_t t0_mono_ = 0;
  std::optional<std::pair<SseEvent, double>> pending_;
};

}  // namespace

void HttpApi::Impl::ServeTelemetry(Ctx& c, bool mission) {
  AllowParams(c.req, mission ? std::initializer_list<std::string_view>{"speed", "last_event_id"}
                             : std::initializer_list<std::string_view>{"last_event_id"});
  const std::optional<std::uint64_t> last = LastEventId(c.req);
  const double speed = mission ? NumParam(c.req, "speed", 1.0, 0.0, 1000.0) : 1.0;
  std::shared_ptr<SseSession> s;
  if (mission) {
    const std::string id = c.m[1].str();
    MissionService::MissionTelemetry t = svc.OpenMissionTelemetry(id, last);
    s = std::make_shared<SseSession>(opt, stopping, svc.options().sse_client_queue, t.status_event, id);
    if (t.live) {
      s->live = t.live;
    } else if (!t.log.empty()) {
      ReplayOptions ro;
      ro.period_s = svc.batch_period_s();
      ro.after_id = last.value_or(0);
      ro.mission_id = id;
      ro.stale_s = svc.options().stale_s;
      try {
        s->replay = std::make_unique<LogReplayer>(t.log, ro);
      } catch (const flightlog::FlightLogError& e) {
        throw ApiError(500, "corrupt_flight_log", std::string("cannot replay the flight log: ") + e.what(), "url.id");
      }
      s->speed = speed;
    }
  } else {
    std::string first;
    std::shared_ptr<Subscription> live = svc.OpenLiveTelemetry(last, &first);
    s = std::make_shared<SseSession>(opt, stopping, svc.options().sse_client_queue, first, "");
    s->live = live;
  }
  if (sse_clients.fetch_add(1) >= opt.max_sse_clients) {
    sse_clients.fetch_sub(1);
    s->Cancel();
    throw ApiError(503, "too_many_clients",
                   "too many telemetry clients (" + std::to_string(opt.max_sse_clients) + "); try again later", "url");
  }
  sse_sessions.fetch_add(1);
  c.res.set_header("Cache-Control", "no-cache");
  c.res.set_header("X-Accel-Buffering", "no");
  c.res.status = 200;
  c.res.set_chunked_content_provider(
      "text/event-stream", [s](std::size_t, httplib::DataSink& sink) { return s->Step(sink); },
      [this, s](bool) {
        s->Cancel();
        sse_clients.fetch_sub(1);
      });
}

}  // namespace swarm::server
