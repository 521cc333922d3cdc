#include "swarm/core/agent_core.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "swarm/core/mission_frame.hpp"
#include "swarm/core/mission_revision.hpp"

namespace swarm::core {

std::string_view ToString(AgentRole r) {
  switch (r) {
    case AgentRole::kIdle:
      return "idle";
    case AgentRole::kLeader:
      return "leader";
    case AgentRole::kFollower:
      return "follower";
  }
  return "?";
}

std::string_view ToString(AgentStatus s) {
  switch (s) {
    case AgentStatus::kIdle:
      return "idle";
    case AgentStatus::kFlying:
      return "flying";
    case AgentStatus::kHovering:
      return "hovering";
    case AgentStatus::kLanding:
      return "landing";
    case AgentStatus::kLanded:
      return "landed";
    case AgentStatus::kDone:
      return "done";
  }
  return "?";
}

namespace {

/// Plant parameters perturbed by the mission's uncertainty spec; seeded by (seed, id).
QuadrotorParams Perturbed(const QuadrotorParams& nominal, const UncertaintySpec& u, int id) {
  QuadrotorParams p = nominal;
  if (u.mass_fraction <= 0.0 && u.inertia_fraction <= 0.0) return p;
  const std::uint64_t mix = 0x9E3779B97F4A7C15ULL;
  Rng rng(u.seed * mix + static_cast<std::uint64_t>(id) + std::uint64_t{1});
  p.mass_kg *= 1.0 + rng.Uniform(-u.mass_fraction, u.mass_fraction);
  p.Ixx_kg_m2 *= 1.0 + rng.Uniform(-u.inertia_fraction, u.inertia_fraction);
  p.Iyy_kg_m2 *= 1.0 + rng.Uniform(-u.inertia_fraction, u.inertia_fraction);
  p.Izz_kg_m2 *= 1.0 + rng.Uniform(-u.inertia_fraction, u.inertia_fraction);
  return p;
}

double EulerYawRate(const PlantVector& x) {
  const double sf = std::sin(x[idx::kEuler]), cf = std::cos(x[idx::kEuler]);
  const double ct = std::cos(x[idx::kEuler + 1]);
  return (sf * x[idx::kOmega + 1] + cf * x[idx::kOmega + 2]) / ct;
}

}  // namespace

AgentCore::AgentCore(int agent_id, const Vec3& start_W, const AgentConfig& cfg)
    : id_(agent_id),
      cfg_(cfg),
      true_prm_(cfg.nominal),
      x_(HoverState(cfg.nominal, start_W)),
      wind_(WindParams{.mode = WindMode::kNone}),
      ctrl_(cfg.nominal, ControllerConfig{}, cfg.limits),
      estimator_(cfg.estimator),
      supervisor_(cfg.supervision) {
  if (cfg.dt_s <= 0.0 || cfg.plant_substeps < 1) {
    throw std::invalid_argument("AgentConfig: dt_s must be > 0 and plant_substeps >= 1");
  }
  ctrl_.Reset(x_);
  HoldHere(AgentStatus::kIdle);
}

void AgentCore::SetMission(const Mission& m, bool place_at_start, const MissionJoin& join) {
  const bool is_leader = m.leader_id == id_;
  const SlotSpec* slot = m.SlotOf(id_);
  if (!is_leader && slot == nullptr) {
    throw std::invalid_argument("agent " + std::to_string(id_) + " is not in mission '" + m.name + "'");
  }
  mission_ = m;
  true_prm_ = Perturbed(cfg_.nominal, m.uncertainty, id_);
  wind_ = WindField(m.wind);
  ctrl_ = FlightController(cfg_.nominal, m.controller, cfg_.limits);
  fence_ = {};
  if (m.safety.filter_on()) {
    SafetyFilterParams fp;
    fp.min_separation_m = m.safety.min_separation_m;
    ctrl_.EnableSafetyFilter(fp);
    fence_.enabled = m.safety.geofence.enabled;
    fence_.min_m = m.safety.geofence.min_m;
    fence_.max_m = m.safety.geofence.max_m;
  }
  safety_ = {};
  safety_was_active_ = false;
  traj_ = Trajectory(m.trajectory);
  traj_offset_W_.setZero();
  if (place_at_start) x_ = HoverState(true_prm_, m.StartOf(id_));
  ctrl_.Reset(x_);
  estimator_.Reset();
  leader_stale_ = false;
  lost_ids_.clear();
  lost_ids_.reserve(m.slots.size() + 1);  // MarkAgentLost must not allocate inside Step
  verdicts_.fill(0);
  loss_cause_ = LeaderLossCause::kNone;
  leader_id_ = m.leader_id;
  role_ = is_leader ? AgentRole::kLeader : AgentRole::kFollower;
  if (slot != nullptr) formation_ = FormationLaw(m.formation_law, m.formation_gains, slot->offset_m, slot->dz_m);
  my_slot_.Reserve(m.events.size());  // PromoteLeader must not allocate inside Step
  leader_slot_.Reserve(m.events.size());
  my_slot_.Assign(m, id_);
  leader_slot_.Assign(m, -1);
  status_ = AgentStatus::kFlying;
  t_ = 0.0;
  step_ = 0;
  yielded_to_ = -1;
  revision_ = join.revision;
  supervisor_.StartMission(join.mission_id, join.joined_at_s, is_leader, m.leader_id);
  adopted_leader_ = -1;
  supervisor_.Await(leader_id_, std::max(0.0, join.joined_at_s));
}

RevisionOutcome AgentCore::ApplyRevision(const Mission& m, std::uint32_t revision) {
  RevisionOutcome out = RevisionOutcome::kApplied;
  if (!mission_) {
    out = RevisionOutcome::kNoMission;
  } else if (revision <= revision_) {
    out = RevisionOutcome::kStale;
  } else if (!IsRevisionOf(m, *mission_)) {
    out = RevisionOutcome::kMismatch;
  }
  if (out != RevisionOutcome::kApplied) {
    ++revisions_rejected_;
    return out;
  }
  mission_ = m;
  revision_ = revision;
  // The schedules over the new events (the past ones are unchanged, so the slot at t_ is too);
  // a promoted follower keeps re-slotting on its current leader.
  my_slot_.Reserve(m.events.size());
  leader_slot_.Reserve(m.events.size());
  if (mission_->SlotOf(id_) != nullptr) my_slot_.Assign(*mission_, id_);
  const bool leader_has_slot = leader_id_ != mission_->leader_id && mission_->SlotOf(leader_id_) != nullptr;
  leader_slot_.Assign(*mission_, leader_has_slot ? leader_id_ : -1);
  return out;
}

void AgentCore::ClearMission() {
  mission_.reset();
  role_ = AgentRole::kIdle;
  leader_id_ = -1;
  HoldHere(AgentStatus::kIdle);
}

void AgentCore::HoldHere(AgentStatus status) {
  if (!leader_stale_) {  // a follower already holding for a stale leader keeps that point
    hold_W_ = x_.segment<3>(idx::kP);
    hold_yaw_ = x_[idx::kEuler + 2];
  }
  land_start_t_ = t_;
  status_ = status;
  leader_stale_ = false;
}

void AgentCore::CommandHover() { HoldHere(AgentStatus::kHovering); }
void AgentCore::CommandLand() { HoldHere(AgentStatus::kLanding); }

void AgentCore::MarkAgentLost(int agent_id) {
  if (std::find(lost_ids_.begin(), lost_ids_.end(), agent_id) == lost_ids_.end()) {
    lost_ids_.push_back(agent_id);
  }
  supervisor_.OnAgentGone(agent_id);
}

void AgentCore::OnAgentDiscovered(int agent_id) {
  if (agent_id != id_) supervisor_.OnAgentDiscovered(agent_id);
}

void AgentCore::OnLeaderSampleReceived(int leader_id, double sample_t_s, double t_s) {
  if (role_ == AgentRole::kFollower && leader_id == leader_id_) supervisor_.OnSampleReceived(sample_t_s, t_s);
}

void AgentCore::OnLeaderLivelinessLost(int leader_id, double t_s) {
  if (role_ == AgentRole::kFollower && leader_id == leader_id_) supervisor_.OnLivelinessLost(t_s);
}

void AgentCore::OnLeaderLivelinessRegained(int leader_id) {
  if (role_ == AgentRole::kFollower && leader_id == leader_id_) supervisor_.OnLivelinessRegained();
}

void AgentCore::OnAgentAnnounced(int agent_id, std::uint64_t mission_id, bool leads, double t_s) {
  if (agent_id == id_) return;
  const auto action = supervisor_.OnAnnounce(agent_id, mission_id, leads, t_s);
  if (action == LeaderSupervisor::AnnounceAction::kYield && role_ == AgentRole::kLeader &&
      status_ == AgentStatus::kFlying) {
    yielded_to_ = agent_id;
    CommandHover();
  }
  if (action == LeaderSupervisor::AnnounceAction::kFollow && role_ == AgentRole::kFollower &&
      status_ == AgentStatus::kFlying && mission_ && mission_->SlotOf(agent_id) != nullptr &&
      std::find(lost_ids_.begin(), lost_ids_.end(), agent_id) == lost_ids_.end()) {
    // The mission's leader is gone or hovering: it was replaced while this agent was away.
    MarkAgentLost(mission_->leader_id);
    PromoteLeader(agent_id);
    adopted_leader_ = agent_id;
  }
}

void AgentCore::OnAgentProcess(int agent_id, std::uint64_t process) {
  if (agent_id != id_) process_of_[agent_id] = process;
}

void AgentCore::ApplyLeaderLoss(LeaderLossCause cause) {
  loss_cause_ = cause;
  MarkAgentLost(leader_id_);
  // The leader's process is gone (or unreachable): so is every agent it hosts. Only mission
  // agents are marked (lost_ids_ holds at most the mission's agents: no allocation in Step).
  if (const auto it = process_of_.find(leader_id_); it != process_of_.end() && mission_) {
    for (const auto& [id, process] : process_of_) {
      if (process == it->second && id != id_ && mission_->SlotOf(id) != nullptr) MarkAgentLost(id);
    }
  }
  if (!mission_) return HoldHere(AgentStatus::kHovering);
  switch (mission_->on_leader_loss) {
    case LeaderLossPolicy::kHover:
      return HoldHere(AgentStatus::kHovering);
    case LeaderLossPolicy::kLand:
      return HoldHere(AgentStatus::kLanding);
    case LeaderLossPolicy::kPromote: {
      // The next follower by slot order that is not known to be lost takes over.
      for (const SlotSpec& s : mission_->slots) {
        if (std::find(lost_ids_.begin(), lost_ids_.end(), s.id) == lost_ids_.end()) {
          return PromoteLeader(s.id);
        }
      }
      return HoldHere(AgentStatus::kHovering);
    }
  }
}

void AgentCore::PromoteLeader(int new_leader_id) {
  if (!mission_ || new_leader_id == leader_id_) return;
  const SlotSpec* mine = mission_->SlotOf(id_);
  const SlotSpec* theirs = mission_->SlotOf(new_leader_id);
  leader_id_ = new_leader_id;
  estimator_.Reset();
  supervisor_.Await(new_leader_id, t_);
  status_ = AgentStatus::kFlying;
  if (new_leader_id == id_) {
    // Take over the trajectory from where this agent is now.
    role_ = AgentRole::kLeader;
    leader_stale_ = false;
    traj_offset_W_ = x_.segment<3>(idx::kP) - traj_.Sample(std::min(t_, mission_->duration_s)).p_W;
    return;
  }
  role_ = AgentRole::kFollower;
  // Re-slot on the new leader, keeping the formation's geometry (at this time, and through the
  // events still to come: the slot is mine(t) - theirs(t)).
  leader_slot_.Assign(*mission_, theirs != nullptr ? new_leader_id : -1);
  if (mine == nullptr) my_slot_.Assign(*mission_, -1);
  const Vec3 offset = my_slot_.At(t_).offset_m - leader_slot_.At(t_).offset_m;
  formation_.SetSlot(offset.head<2>(), offset.z());
}

FlightReference AgentCore::ComputeReference(const AgentSample* leader) {
  FlightReference ref;
  const Vec3 p = x_.segment<3>(idx::kP);
  const double dt = cfg_.dt_s;
  if (role_ == AgentRole::kFollower && status_ == AgentStatus::kFlying) {
    if (leader != nullptr) {
      const SampleVerdict v = estimator_.Offer(*leader, leader_id_, t_);
      ++verdicts_[static_cast<std::size_t>(v)];
    }
    // What to fly is LeaderSupervisor's call (ARCHITECTURE.md "Faults the design expects").
    switch (supervisor_.Evaluate(t_, estimator_.has_sample(), estimator_.last().t_s)) {
      case LeaderSupervisor::Decision::kCommit:
        ApplyLeaderLoss(supervisor_.event().cause);
        return ComputeReference(nullptr);  // now a hold, or the promoted role
      case LeaderSupervisor::Decision::kAwaitFirst:
        // No sample of this leader yet (no estimate to go stale): hold the position.
        ref.p_W = hold_W_ = p;
        ref.yaw_rad = x_[idx::kEuler + 2];
        sample_.error_m.setZero();
        return ref;
      case LeaderSupervisor::Decision::kHold:
        // The estimate is older than the deadline: hold where the vehicle is rather than fly
        // an extrapolation (reversible; the loss itself is committed by the supervisor).
        if (!leader_stale_) {
          leader_stale_ = true;
          hold_W_ = p;
          hold_yaw_ = x_[idx::kEuler + 2];
        }
        ref.p_W = hold_W_;
        ref.yaw_rad = hold_yaw_;
        return ref;
      case LeaderSupervisor::Decision::kFollow:
        break;
    }
    const LeaderEstimate L = estimator_.Estimate(t_, dt);
    const FrameYaw frame = FormationFrameAt(L, t_);
    if (!mission_->events.empty()) {
      // The slot moves along the events' minimum-jerk paths (MATH.md §7 "Formation changes").
      const MovingSlot mine = my_slot_.At(t_);
      const MovingSlot theirs = leader_slot_.At(t_);
      const double k = cfg_.slot_rate_terms ? 1.0 : 0.0;
      formation_.MoveSlot(mine.offset_m - theirs.offset_m, k * (mine.rate_m_s - theirs.rate_m_s),
                          k * (mine.accel_m_s2 - theirs.accel_m_s2));
    }
    if (!formation_.initialized() || leader_stale_) {
      // First sample, or samples back after a hold: the formation law (MATH.md §7) starts
      // again from where the vehicle is, as at the mission start.
      leader_stale_ = false;
      formation_.Reset(p, x_[idx::kEuler + 2], L, frame);
    }
    return formation_.Update(L, frame, dt);
  }
  if (role_ == AgentRole::kLeader && (status_ == AgentStatus::kFlying || status_ == AgentStatus::kDone)) {
    const double T = mission_->duration_s;
    if (t_ >= T) status_ = AgentStatus::kDone;
    ref = ReferenceAt(t_);  // MATH.md §4: psi_d = 0 for the leader (every trajectory type)
    ref.p_W += traj_offset_W_;
    return ref;
  }
  // Holding: idle, hovering, landing, landed.
  ref.p_W = hold_W_;
  ref.yaw_rad = hold_yaw_;
  if (status_ == AgentStatus::kLanding) {
    const double z = hold_W_.z() - cfg_.land_speed_m_s * (t_ - land_start_t_);
    if (z <= 0.0) {
      ref.p_W.z() = 0.0;
      if (p.z() < 0.05) status_ = AgentStatus::kLanded;
    } else {
      ref.p_W.z() = z;
      ref.v_W.z() = -cfg_.land_speed_m_s;
    }
  } else if (status_ == AgentStatus::kLanded) {
    ref.p_W.z() = 0.0;
  }
  return ref;
}

TrajectoryPoint AgentCore::ReferenceAt(double t_s) const {
  return mission_ ? MissionReferenceAt(*mission_, traj_, t_s) : TrajectoryPoint{};
}

FrameYaw AgentCore::FormationFrameAt(const LeaderEstimate& leader, double t_s) const {
  return mission_ ? MissionFrameYaw(*mission_, traj_, leader, t_s) : FrameYawOf(FormationFrame::kLeader, leader, {});
}

bool AgentCore::avoiding() const {
  return mission_ && mission_->safety.filter_on() && (status_ == AgentStatus::kFlying || status_ == AgentStatus::kDone);
}

int AgentCore::SelectNeighbors(std::span<const AgentSample* const> neighbors) {
  const AvoidanceSpec& av = mission_->safety.avoidance;
  if (!av.enabled) return 0;
  const int cap = std::min(av.max_neighbors, SafetyFilter::kMaxNeighbors);
  const Vec3 p = x_.segment<3>(idx::kP);
  std::array<double, SafetyFilter::kMaxNeighbors> dist{};
  int n = 0;
  for (const AgentSample* s : neighbors) {
    if (s == nullptr || s->agent_id == id_) continue;
    NeighborState nb;
    nb.id = s->agent_id;
    const double age = t_ - s->t_s;
    if (age <= kNeighborMaxAge_s) {
      // Extrapolated by its age at its sampled velocity (a sample "from the future" as it is).
      nb.p_W = s->p_W + s->v_W * std::max(age, 0.0);
      nb.v_W = s->v_W;
      nb.a_ref_W = s->a_ref_W;
      nb.cooperative = s->avoiding;
    } else {
      nb.p_W = s->p_W;  // an obstacle where it was last seen, which does not give way
      nb.cooperative = false;
    }
    const double d = (nb.p_W - p).norm();
    if (!(d <= av.radius_m)) continue;  // also drops non-finite samples
    safety_.closest_m = std::min(safety_.closest_m, d);
    // Insert in (distance, id) order; the farthest falls off a full list.
    auto before = [&](int k) {  // (d, nb.id) sorts before entry k
      const auto i = static_cast<std::size_t>(k);
      return d < dist[i] || (d == dist[i] && nb.id < nbr_[i].id);
    };
    int k = n;
    if (n < cap) {
      ++n;
    } else if (before(cap - 1)) {
      k = cap - 1;
    } else {
      continue;
    }
    for (; k > 0 && before(k - 1); --k) {
      dist[static_cast<std::size_t>(k)] = dist[static_cast<std::size_t>(k - 1)];
      nbr_[static_cast<std::size_t>(k)] = nbr_[static_cast<std::size_t>(k - 1)];
    }
    dist[static_cast<std::size_t>(k)] = d;
    nbr_[static_cast<std::size_t>(k)] = nb;
  }
  return n;
}

const AgentSample& AgentCore::Step(const AgentSample* leader, std::span<const AgentSample* const> neighbors) {
  ref_ = ComputeReference(leader);
  const bool avoid = avoiding();
  SafetyInput safety;
  if (avoid) {
    safety_.neighbors = SelectNeighbors(neighbors);
    safety.neighbors = {nbr_.data(), static_cast<std::size_t>(safety_.neighbors)};
    safety.fence = fence_;
  } else {
    safety_.neighbors = 0;
  }
  const FlightCommand& cmd = ctrl_.Update(x_, ref_, cfg_.dt_s, avoid ? &safety : nullptr);
  const SafetyFilterResult& sf = cmd.safety;
  if (sf.active) {
    ++safety_.active_steps;
    if (!safety_was_active_) ++safety_.episodes;
    if (sf.geofence_limited) ++safety_.geofence_steps;
    if (sf.infeasible) ++safety_.infeasible_steps;
    if (sf.deadlock_turn) ++safety_.deadlock_turns;
    safety_.max_correction_m_s2 = std::max(safety_.max_correction_m_s2, sf.correction_m_s2);
  }
  safety_was_active_ = sf.active;

  AgentSample& s = sample_;
  s.agent_id = static_cast<std::uint16_t>(id_);
  s.seq = static_cast<std::uint32_t>(step_);
  s.t_s = t_;
  s.role = role_;
  s.status = status_;
  s.leader_id = role_ == AgentRole::kFollower ? leader_id_ : -1;
  s.p_W = x_.segment<3>(idx::kP);
  s.v_W = x_.segment<3>(idx::kV);
  // While the safety filter holds it back, what it flies is the filtered command, not its
  // reference: followers feed that forward, and neighbours split pairs about it.
  s.a_ref_W = cmd.safety.active ? cmd.a_cmd_W : ref_.a_W;
  s.euler_rad = x_.segment<3>(idx::kEuler);
  s.yaw_rate_rad_s = EulerYawRate(x_);
  s.omega_B_rad_s = x_.segment<3>(idx::kOmega);
  s.rotor_rad_s = x_.segment<4>(idx::kRotor);
  s.u = cmd.u;
  s.euler_cmd_rad = cmd.euler_cmd_rad;
  for (std::size_t i = 0; i < s.surface.size(); ++i) s.surface[i] = ctrl_.debug().axes[i].s;
  s.p_ref_W = ref_.p_W;
  if (role_ == AgentRole::kFollower && status_ == AgentStatus::kFlying && estimator_.has_sample()) {
    s.error_m = s.p_W - formation_.slot().p_W;
  } else {
    s.error_m = s.p_W - ref_.p_W;
  }
  s.rotor_saturated = cmd.mix.saturated;
  s.u_saturated = cmd.u_saturated;
  s.leader_samples_rejected = estimator_.rejected();
  // An agent that cannot meet its rows brakes and no longer counts as giving way: its
  // neighbours take the whole of each pair's constraint until it can again.
  s.avoiding = avoid && !sf.infeasible;
  s.safety_active = sf.active;
  s.geofence_limited = sf.geofence_limited;
  s.safety_neighbor_id = sf.active ? sf.neighbor_id : -1;

  const double h = cfg_.dt_s / cfg_.plant_substeps;
  for (int i = 0; i < cfg_.plant_substeps; ++i) {
    x_ = Rk4Step(true_prm_, x_, cmd.mix.omega_ref_rad_s, wind_, t_ + i * h, h);
    wind_.Advance(h);
  }
  ++step_;
  t_ = static_cast<double>(step_) * cfg_.dt_s;
  return s;
}

}  // namespace swarm::core
