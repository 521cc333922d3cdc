#include "swarm/server/replay.hpp"

#include <cmath>
#include <vector>

#include "swarm/server/time_util.hpp"

namespace swarm::server {

namespace {
constexpr double kReorder_s = 0.3;  // records may be out of time order by this much
}

LogReplayer::LogReplayer(const std::filesystem::path& log, ReplayOptions options)
    : opt_(std::move(options)), reader_(log) {
  header_ = reader_.ReadHeader();
  if (!(opt_.period_s > 0.0)) opt_.period_s = 0.04;
}

void LogReplayer::Fill() {
  const double window_end = static_cast<double>(k_ + 1) * opt_.period_s;
  flightlog::Record r;
  while (!eof_ && max_t_read_ <= window_end + kReorder_s) {
    if (!reader_.Next(r)) {
      eof_ = true;
      break;
    }
    const double t = r.kind == flightlog::Record::Kind::kState ? r.state.sample.t_s : r.event.t_s;
    if (!std::isfinite(t)) continue;
    max_t_read_ = std::max(max_t_read_, t);
    pending_.emplace(t, r);
  }
}

void LogReplayer::BuildNext() {
  ++k_;
  const double window_end = static_cast<double>(k_) * opt_.period_s;
  const bool emit = k_ > opt_.after_id;
  while (!pending_.empty() && pending_.begin()->first <= window_end + 1e-9) {
    const flightlog::Record& r = pending_.begin()->second;
    if (r.kind == flightlog::Record::Kind::kState) {
      const core::AgentSample& s = r.state.sample;
      auto it = latest_.find(s.agent_id);
      if (it == latest_.end() || it->second.s.t_s <= s.t_s) {
        BatchAgent a;
        a.s = s;
        a.error_m = r.state.true_error_m.value_or(s.error_m).norm();
        latest_[s.agent_id] = a;
      }
    } else if (emit &&
               (r.event.kind == "mission_status" || r.event.kind == "separation" || r.event.kind == "avoidance") &&
               !r.event.detail_json.empty()) {
      SseEvent e;
      const std::string name = r.event.kind == "mission_status" ? "status" : r.event.kind;
      e.text = std::make_shared<const std::string>(SseText(0, name, r.event.detail_json));
      out_.emplace_back(std::move(e), r.event.t_s);
    }
    pending_.erase(pending_.begin());
  }
  if (!emit) return;
  std::vector<BatchAgent> agents;
  agents.reserve(latest_.size());
  // Leader first, then the slots in order, as in the header.
  for (const int id : header_.agent_ids) {
    auto it = latest_.find(id);
    if (it == latest_.end()) continue;
    BatchAgent a = it->second;
    a.stale = window_end - a.s.t_s > opt_.stale_s;
    agents.push_back(a);
  }
  for (const auto& [id, a] : latest_) {
    bool listed = false;
    for (const int h : header_.agent_ids) listed = listed || h == id;
    if (!listed) agents.push_back(a);
  }
  SseEvent e;
  e.id = k_;
  e.built_real_ns = RealNs();
  e.text = std::make_shared<const std::string>(
      SseText(k_, "telemetry", TelemetryBatchJson(k_, window_end, opt_.mission_id, e.built_real_ns, agents)));
  out_.emplace_back(std::move(e), window_end);
}

bool LogReplayer::Next(SseEvent& out, double& t_s) {
  while (out_.empty()) {
    Fill();
    if (eof_ && pending_.empty()) return false;
    BuildNext();
  }
  out = std::move(out_.front().first);
  t_s = out_.front().second;
  out_.pop_front();
  return true;
}

}  // namespace swarm::server
