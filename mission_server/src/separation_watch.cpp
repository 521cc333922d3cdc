// SeparationWatch (separation_watch.hpp): the running mission's closest approach.
#include "swarm/server/separation_watch.hpp"

#include <algorithm>
#include <cmath>

namespace swarm::server {

SeparationWatch::SeparationWatch(const core::Mission& mission, double period_s, double stale_s)
    : ids_(mission.AgentIds()),
      mon_(ids_, mission.safety.min_separation_m, period_s),
      period_s_(period_s),
      stale_s_(stale_s),
      duration_s_(mission.duration_s) {
  for (std::size_t i = 0; i < ids_.size(); ++i) index_.emplace(ids_[i], i);
  p_.assign(ids_.size(), core::Vec3::Zero());
  t_.assign(ids_.size(), -1e300);
  have_.assign(ids_.size(), false);
  alive_.assign(ids_.size(), false);
}

void SeparationWatch::Add(const core::AgentSample& s, bool quiet) {
  const auto it = index_.find(s.agent_id);
  if (it == index_.end() || !(s.t_s >= 0.0)) return;
  if (s.t_s >= duration_s_) {  // the mission is over: its last period is complete
    if (dirty_) Evaluate(1, quiet);
    return;
  }
  const std::size_t i = it->second;
  if (have_[i] && s.t_s <= t_[i]) return;
  const auto step = static_cast<std::int64_t>(std::floor(s.t_s / period_s_ + 1e-9));
  // A sample of a later period: the one before is complete, with every agent's newest sample.
  if (dirty_ && step > step_) Evaluate(std::min<std::int64_t>(step - step_, kMaxStepsPerEvaluation), quiet);
  p_[i] = s.p_W;
  t_[i] = s.t_s;
  have_[i] = true;
  step_ = dirty_ ? std::max(step_, step) : step;
  dirty_ = true;
}

void SeparationWatch::Evaluate(std::int64_t steps, bool quiet) {
  double t_eval = -1e300;
  for (std::size_t k = 0; k < ids_.size(); ++k) {
    if (have_[k]) t_eval = std::max(t_eval, t_[k]);
  }
  for (std::size_t k = 0; k < ids_.size(); ++k) alive_[k] = have_[k] && t_eval - t_[k] <= stale_s_;
  scratch_.clear();
  mon_.Add(t_eval, p_, alive_, &scratch_, static_cast<int>(steps));
  ++evaluations_;
  dirty_ = false;
  if (!quiet) pending_.insert(pending_.end(), scratch_.begin(), scratch_.end());
}

void SeparationWatch::TakeEpisodes(std::vector<core::SeparationEpisode>& out) {
  out.insert(out.end(), pending_.begin(), pending_.end());
  pending_.clear();
}

}  // namespace swarm::server
