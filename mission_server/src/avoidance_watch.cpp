#include "swarm/server/avoidance_watch.hpp"

#include <algorithm>

namespace swarm::server {

void AvoidanceWatch::Add(const core::AgentSample& s) {
  Agent& a = agents_[s.agent_id];
  a.fence_now = s.geofence_limited;
  a.last_t_s = s.t_s;
  if (!s.safety_active) {
    if (a.active) {
      if (a.inactive_since_s < 0.0) a.inactive_since_s = s.t_s;
      if (s.t_s - a.inactive_since_s >= kRelease_s - 1e-9) Release(s.agent_id, a, a.inactive_since_s);
    }
    return;
  }
  a.inactive_since_s = -1.0;
  const bool starts = !a.active;
  if (starts) {
    a.active = true;
    a.since_s = s.t_s;
    a.fence_named = false;
    a.named.clear();
    ++episodes_;
  }
  bool told = false;
  const int with = s.safety_neighbor_id;
  if (with >= 0 && std::find(a.named.begin(), a.named.end(), with) == a.named.end()) {
    a.named.push_back(with);
    pending_.push_back({s.agent_id, with, false, s.t_s, starts && !told, false, 0.0});
    told = true;
  }
  if (s.geofence_limited && !a.fence_named) {
    a.fence_named = true;
    pending_.push_back({s.agent_id, -1, true, s.t_s, starts && !told, false, 0.0});
    told = true;
  }
  if (starts && !told) pending_.push_back({s.agent_id, -1, false, s.t_s, true, false, 0.0});
}

void AvoidanceWatch::Release(int id, Agent& a, double t_s) {
  pending_.push_back({id, -1, false, t_s, false, true, std::max(0.0, t_s - a.since_s)});
  a.active = false;
  a.inactive_since_s = -1.0;
}

void AvoidanceWatch::Finish() {
  for (auto& [id, a] : agents_) {
    if (a.active) Release(id, a, a.inactive_since_s >= 0.0 ? a.inactive_since_s : a.last_t_s);
  }
}

void AvoidanceWatch::TakeEvents(std::vector<AvoidanceEvent>& out) {
  out.insert(out.end(), pending_.begin(), pending_.end());
  pending_.clear();
}

int AvoidanceWatch::engaged() const {
  return static_cast<int>(std::count_if(agents_.begin(), agents_.end(), [](const auto& e) { return e.second.active; }));
}

int AvoidanceWatch::geofence_limited() const {
  return static_cast<int>(
      std::count_if(agents_.begin(), agents_.end(), [](const auto& e) { return e.second.fence_now; }));
}

}  // namespace swarm::server
