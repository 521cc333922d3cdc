#include "swarm/server/formation_metrics.hpp"

#include <algorithm>
#include <cmath>

#include "swarm/core/agent_core.hpp"
#include "swarm/core/formation.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/mission_frame.hpp"

namespace swarm::server {

namespace {

constexpr double kHistory_s = 2.0;         // leader history kept for interpolation
constexpr double kMaxBracket_s = 0.25;     // interpolate across at most this gap (lost samples)
constexpr double kMaxExtrapolate_s = 0.1;  // extrapolate a leader state at most this far

bool Finite(const core::AgentSample& s) {
  return std::isfinite(s.t_s) && s.p_W.allFinite() && s.v_W.allFinite() && s.euler_rad.allFinite() && s.u.allFinite() &&
         s.p_ref_W.allFinite() && s.error_m.allFinite() && s.a_ref_W.allFinite() && std::isfinite(s.yaw_rate_rad_s) &&
         s.euler_cmd_rad.allFinite();
}

}  // namespace

FormationMetrics::FormationMetrics(const core::Mission& mission, double horizon_s)
    : mission_(mission), traj_(mission_.trajectory), horizon_s_(horizon_s), separation_(mission) {
  const std::vector<int> ids = mission_.AgentIds();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    Agent a;
    a.id = ids[i];
    a.index = i;
    a.slot = mission_.SlotOf(ids[i]);
    if (a.slot != nullptr) a.schedule = core::SlotSchedule(mission_, ids[i]);
    agents_.emplace(ids[i], std::move(a));
    const core::AgentRole role = ids[i] == mission_.leader_id ? core::AgentRole::kLeader : core::AgentRole::kFollower;
    metrics_.emplace_back(ids[i], role, mission_.steady_from_s);
  }
  // SlotOf returned pointers into mission_.slots, which does not move from here on.
}

void FormationMetrics::ApplyRevision(const core::Mission& revised) {
  mission_.events = revised.events;  // the slots (and the pointers into them) stay
  for (auto& [id, a] : agents_) {
    if (a.slot != nullptr) a.schedule = core::SlotSchedule(mission_, id);
  }
}

SampleVerdict FormationMetrics::Check(const core::AgentSample& s) const {
  const auto it = agents_.find(s.agent_id);
  if (it == agents_.end()) return SampleVerdict::kUnknownAgent;
  if (!Finite(s)) return SampleVerdict::kNonFinite;
  const auto last = progress_.find(s.agent_id);
  const auto* w = it->second.waiting.empty() ? nullptr : &it->second.waiting.back().first;
  const double last_t = std::max(last != progress_.end() ? last->second : -1e300, w != nullptr ? w->t_s : -1e300);
  // Mission time, not seq: a restarted agent that rejoins counts its steps from its join.
  if (s.t_s <= last_t) return SampleVerdict::kDuplicate;
  return SampleVerdict::kAccepted;
}

void FormationMetrics::Add(const core::AgentSample& s, std::int64_t stamp_ns, std::vector<ProcessedSample>& out) {
  Agent& a = agents_.at(s.agent_id);
  a.last_seq = std::max<std::int64_t>(a.last_seq, s.seq);
  newest_t_s_ = std::max(newest_t_s_, s.t_s);
  separation_.Add(s);  // positions need no leader: at once, not when the error is known
  a.history.push_back(core::PointOf(s));
  while (!a.history.empty() && a.history.front().t_s < s.t_s - kHistory_s) a.history.pop_front();

  const bool follows_mission_leader =
      s.role == core::AgentRole::kFollower && a.slot != nullptr && s.leader_id == mission_.leader_id;
  if (follows_mission_leader) {
    a.waiting.emplace_back(s, stamp_ns);
    Drain(a, false, out);
  } else {
    // The leader (p - p_ref), an idle agent, or a follower re-slotted on a promoted leader,
    // whose slot is not the mission's: its own error.
    ProcessedSample p{s, s.role == core::AgentRole::kFollower ? s.error_m : core::Vec3(s.p_W - s.p_ref_W), false,
                      stamp_ns};
    Record(p);
    out.push_back(p);
  }
  if (s.agent_id == mission_.leader_id) {
    for (auto& [id, f] : agents_) {
      if (!f.waiting.empty()) Drain(f, false, out);
    }
  }
}

void FormationMetrics::Flush(bool force, std::vector<ProcessedSample>& out) {
  for (auto& [id, f] : agents_) {
    if (!f.waiting.empty()) Drain(f, force, out);
  }
}

void FormationMetrics::Drain(Agent& f, bool force, std::vector<ProcessedSample>& out) {
  const auto lit = agents_.find(mission_.leader_id);
  const std::deque<core::LeaderPoint>* hist = lit != agents_.end() ? &lit->second.history : nullptr;
  while (!f.waiting.empty()) {
    const core::AgentSample& w = f.waiting.front().first;
    const double t = w.t_s;
    std::optional<core::LeaderEstimate> est;
    bool complete = false;
    if (hist != nullptr && !hist->empty()) {
      const auto b = std::lower_bound(hist->begin(), hist->end(), t,
                                      [](const core::LeaderPoint& p, double x) { return p.t_s < x; });
      if (b != hist->end()) {
        complete = true;  // the leader is past t: interpolate, or extrapolate back from b
        if (b != hist->begin() && b->t_s - std::prev(b)->t_s <= kMaxBracket_s) {
          est = core::Interpolate(*std::prev(b), *b, t);
        } else if (b->t_s - t <= kMaxExtrapolate_s) {
          est = core::Extrapolate(*b, t - b->t_s);  // back in time
        }
      } else if (force || newest_t_s_ - t > horizon_s_) {
        complete = true;  // the leader fell silent: extrapolate its last state, if recent
        const core::LeaderPoint& l = hist->back();
        if (t - l.t_s <= kMaxExtrapolate_s) est = core::Extrapolate(l, t - l.t_s);
      }
    } else if (force || newest_t_s_ - t > horizon_s_) {
      complete = true;
    }
    if (!complete) return;
    ProcessedSample p{w, w.error_m, false, f.waiting.front().second};
    if (est) {
      const core::Vec3 off = f.schedule.At(t).offset_m;  // the moving slot during an event
      const core::FrameYaw frame = core::MissionFrameYaw(mission_, traj_, *est, t);
      const core::SlotKinematics slot = core::SlotKinematicsOf(*est, frame, core::Vec2(off.x(), off.y()), off.z());
      p.error_m = w.p_W - slot.p_W;
      p.against_leader = true;
    }
    Record(p);
    out.push_back(p);
    f.waiting.pop_front();
  }
}

void FormationMetrics::AddProcessed(const ProcessedSample& p) {
  const auto it = agents_.find(p.s.agent_id);
  if (it == agents_.end()) return;
  it->second.last_seq = std::max<std::int64_t>(it->second.last_seq, p.s.seq);
  newest_t_s_ = std::max(newest_t_s_, p.s.t_s);
  separation_.Add(p.s, /*quiet=*/true);
  Record(p);
}

void FormationMetrics::Record(const ProcessedSample& p) {
  const Agent& a = agents_.at(p.s.agent_id);
  const core::AgentSample& s = p.s;
  if (s.t_s >= 0.0 && s.t_s < mission_.duration_s) {
    metrics_[a.index].Add(s.t_s, p.error_m, s.u, s.rotor_saturated,
                          core::Vec2(s.euler_rad.x() - s.euler_cmd_rad.x(), s.euler_rad.y() - s.euler_cmd_rad.y()));
  }
  const auto [it, inserted] = progress_.emplace(s.agent_id, s.t_s);
  if (!inserted) it->second = std::max(it->second, s.t_s);
  ++processed_;
}

core::RunMetrics FormationMetrics::Result(double wall_time_s) const {
  core::RunMetrics rm;
  rm.mission = mission_.name;
  rm.duration_s = mission_.duration_s;
  rm.dt_s = core::kControlPeriod_s;
  rm.integrator = "rk4";
  rm.steady_from_s = mission_.steady_from_s;
  rm.wall_time_s = wall_time_s;
  double steps = 0.0;
  for (const auto& [id, a] : agents_) steps += static_cast<double>(std::max<std::int64_t>(0, a.last_seq));
  rm.agent_steps_per_s = wall_time_s > 0.0 ? steps / wall_time_s : 0.0;
  for (const auto& m : metrics_) rm.agents.push_back(m.Result());
  rm.separation = separation_.Result();
  for (std::size_t i = 0; i < rm.agents.size() && i < rm.separation->agent_min_m.size(); ++i) {
    rm.agents[i].min_separation_m = rm.separation->agent_min_m[i];
  }
  return rm;
}

}  // namespace swarm::server
