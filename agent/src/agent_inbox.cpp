// What the DDS listener threads received, applied on the control thread: missions,
// commands, leader samples and the transport's signals for core's leader supervision.
#include <algorithm>
#include <cmath>

#include "agent_runner_impl.hpp"

namespace swarm::agent {

using core::AgentRole;
using detail::kMaxPendingLeaderSamples;

void HostedAgent::Drain() {
  std::optional<idl::MissionSpec> mission;
  std::deque<dds::CommandMessage> commands;
  std::vector<int> lost;
  std::vector<int> discovered;
  std::vector<Event> events;
  std::vector<std::pair<int, Announced>> announces;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    announces.swap(in_.announces);
    mission.swap(in_.mission);
    commands.swap(in_.commands);
    lost.swap(in_.lost_agents);
    discovered.swap(in_.discovered_agents);
    events.swap(in_.events);
    leader_received_ = in_.leader_received;
    leader_malformed_ = in_.leader_malformed;
    dds_deadline_missed_ = in_.dds_deadline_missed;
    qos_incompatible_ = in_.qos_incompatible;
    while (!in_.leader.empty()) {
      LeaderMsg& m = in_.leader.front();
      if (m.mission_id == mission_id_ && mission_id_ != 0) {
        if (pending_.size() >= kMaxPendingLeaderSamples) pending_.pop_front();
        pending_.push_back(m);
        // Received: proves the leader alive, also before core's step reaches its time.
        if (opt_.mode == dds::Mode::kRealtime)
          core_->OnLeaderSampleReceived(current_leader_.load(), m.s.t_s, MissionTime(dds::MonoNs()));
      } else {
        ++leader_other_mission_;
      }
      in_.leader.pop_front();
    }
  }
  for (const Event& e : events) spdlog::log(e.level, "agent {}: {}", opt_.agent_id, e.text);
  if (mission) ApplyMission(*mission);
  if (opt_.mode == dds::Mode::kRealtime) {
    const std::int64_t now_mono = dds::MonoNs();
    if (!mission) RetryAwaitingMission(now_mono);
    SlewMissionClock(now_mono);
  }
  for (const dds::CommandMessage& c : commands) ApplyCommand(c);
  for (int id : lost) {
    if (core_ && core_->has_mission() && reported_lost_.insert({mission_id_, id}).second) {
      spdlog::warn("agent {}: agent {} left (its participant is gone)", opt_.agent_id, id);
      core_->MarkAgentLost(id);
    }
  }
  for (int id : discovered) core_->OnAgentDiscovered(id);  // after the losses: still alive
  // The transport's signals for core's leader supervision (docs/agents.md "Leader loss").
  for (const auto& [id, a] : announces) {
    core_->OnAgentProcess(id, a.process);
    core_->OnAgentAnnounced(id, a.mission_id, a.leads, MissionTime(a.mono_ns));
  }
  if (opt_.mode == dds::Mode::kRealtime && current_leader_.load() >= 0) {
    // Liveliness of the leader's state topic, lost with no sample received since.
    const std::uint64_t lost_at = liveliness_lost_at_.load();
    if (lost_at == kNoLivelinessLoss) {
      core_->OnLeaderLivelinessRegained(current_leader_.load());
    } else if (lost_at == leader_received_total_.load()) {
      core_->OnLeaderLivelinessLost(current_leader_.load(), MissionTime(liveliness_lost_mono_.load()));
    }
  }
  if (core_->adopted_leader() >= 0 && core_->adopted_leader() != adopted_reported_) {
    adopted_reported_ = core_->adopted_leader();
    spdlog::warn(
        "agent {}: agent {} leads mission {} in place of agent {} (promoted while this agent was gone): "
        "following it",
        opt_.agent_id, adopted_reported_, mission_id_, mission_ ? mission_->mission.leader_id : -1);
    UpdateLeaderReader();
    announce_now_ = true;
  }
  if (core_->yielded_to() >= 0 && core_->yielded_to() != yield_reported_) {
    yield_reported_ = core_->yielded_to();
    spdlog::warn("agent {}: agent {} already leads mission {} (promoted while this agent was gone): hovering",
                 opt_.agent_id, yield_reported_, mission_id_);
    announce_now_ = true;
  }
}

std::optional<dds::MissionMessage> HostedAgent::ParseOrReject(const idl::MissionSpec& spec, const std::string& what) {
  try {
    const dds::MissionMessage& m = host_.ParsedMission(spec);
    if (m.mission.safety.avoidance.enabled && !host_.host_states_writer_) {
      throw core::MissionError("/safety/avoidance/enabled", "not_supported",
                               "collision avoidance needs the neighbour exchange on " +
                                   std::string(dds::kHostStatesTopic) +
                                   ", which this agent could not create: " + host_.exchange_error_);
    }
    return m;
  } catch (const core::MissionError& e) {
    ++missions_rejected_;
    last_error_ = e.what();
    announce_now_ = true;
    spdlog::error("agent {}: rejected {} (path '{}', rule {}): {}; keeping the current one", opt_.agent_id, what,
                  e.path(), e.rule(), e.what());
    return std::nullopt;
  }
}

void HostedAgent::ApplyMission(const idl::MissionSpec& spec) {
  if (spec.mission_id() == mission_id_ && mission_id_ != 0) return ApplyRevision(spec);
  std::optional<dds::MissionMessage> parsed = ParseOrReject(spec, "mission " + std::to_string(spec.mission_id()));
  if (!parsed) return;
  dds::MissionMessage& m = *parsed;
  const auto ids = m.mission.AgentIds();
  if (std::find(ids.begin(), ids.end(), opt_.agent_id) == ids.end()) {
    spdlog::info("agent {}: not in mission '{}' ({}); idle", opt_.agent_id, m.mission.name, m.mission_id);
    if (core_->has_mission()) core_->ClearMission();
    mission_.reset();
    mission_id_ = 0;
    awaiting_clock_.reset();
    clock_state_ = dds::ClockState::kUnused;
    clock_.reset();
    announce_now_ = true;
    UpdateLeaderReader();
    return;
  }
  if (!ClockReady(m)) {
    // Not flown on a clock it cannot place: it holds where it is, and says why (health
    // clock_state) until its estimate allows it (RetryAwaitingMission).
    if (!awaiting_clock_ || awaiting_clock_->mission_id() != spec.mission_id()) announce_now_ = true;
    awaiting_clock_ = spec;
    if (core_->has_mission()) core_->ClearMission();
    mission_.reset();
    mission_id_ = 0;
    UpdateLeaderReader();
    return;
  }
  awaiting_clock_.reset();
  for (std::size_t i = 0; i < verdicts_total_.size(); ++i) verdicts_total_[i] += core_->verdict_counts()[i];
  deadline_misses_before_ += core_->leader_stale_episodes();
  // Mission time 0 on the issuer's clock: start_time_ns is its CLOCK_REALTIME; the issuer's
  // clock reads this host's plus the estimated offset (0 when the mission names no issuer).
  // Both clocks at one instant: a preemption between two reads would move mission time 0.
  const dds::ClockPair now = dds::ReadClockPair();
  const std::int64_t now_mono = now.mono_ns;
  const std::int64_t issuer_now_ns = now.real_ns + (clock_ ? clock_->offset_ns : 0);
  mono0_ns_ = now_mono + (m.start_time_ns - issuer_now_ns);
  next_clock_ns_ = now_mono + kClockRefreshNs;
  const double t_now = MissionTime(now_mono);
  core_.emplace(opt_.agent_id, m.mission.StartOf(opt_.agent_id), ConfigFor(&m.mission));
  has_last_ = false;  // its neighbours see this mission's samples only
  // A real-time agent joins at the mission time it is now: a late joiner awaits its leader
  // from then, and a late leader yields to one promoted meanwhile (core's LeaderSupervisor).
  core_->SetMission(m.mission, /*place_at_start=*/true,
                    {m.mission_id, opt_.mode == dds::Mode::kRealtime ? std::max(0.0, t_now) : 0.0, m.revision});
  losses_reported_ = 0;
  yield_reported_ = -1;
  adopted_reported_ = -1;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    for (const auto& [id, a] : in_.announced) {
      core_->OnAgentProcess(id, a.process);
      core_->OnAgentAnnounced(id, a.mission_id, a.leads, MissionTime(a.mono_ns));
    }
    for (const auto& [id, n] : host_.participants_alive_) {
      if (id != opt_.agent_id) core_->OnAgentDiscovered(id);
    }
  }
  mission_id_ = m.mission_id;
  phase_ns_ = core_->role() == AgentRole::kFollower ? period_ns_ / 2 : 0;
  frame_ = 0;
  neighbor_step_ = 0;
  ready_ = false;
  mission_ = std::move(m);
  announce_now_ = true;
  spdlog::info("agent {}: mission '{}' ({}) as {}{}, start {}", opt_.agent_id, mission_->mission.name, mission_id_,
               core::ToString(core_->role()),
               core_->role() == AgentRole::kFollower ? " of agent " + std::to_string(core_->leader_id()) : "",
               opt_.mode == dds::Mode::kLockstep ? std::string("on the lockstep clock")
                                                 : (t_now < 0 ? "in " : "") + std::to_string(std::abs(t_now)) +
                                                       (t_now < 0 ? " s" : " s ago (late join)"));
  current_leader_.store(-2);  // force a reader update (and clear queued samples)
  UpdateLeaderReader();
}

void HostedAgent::ApplyRevision(const idl::MissionSpec& spec) {
  // The same mission again (a repeated sample) or a later revision of it: a formation change
  // in flight (docs/missions.md "Revisions"). Only a higher revision changes anything, but
  // the issuer may have changed (a restarted server serves it again): its clock is followed.
  if (mission_ && spec.issuer() != mission_->issuer) {
    spdlog::info("agent {}: mission {} is now served by '{}' (was '{}'): its clock is followed from now", opt_.agent_id,
                 mission_id_, spec.issuer(), mission_->issuer);
    mission_->issuer = spec.issuer();
    if (host_.timesync_ && !spec.issuer().empty()) host_.timesync_->Want(spec.issuer());
  }
  if (!core_ || spec.revision() <= core_->revision()) return;
  std::optional<dds::MissionMessage> parsed = ParseOrReject(
      spec, "revision " + std::to_string(spec.revision()) + " of mission " + std::to_string(spec.mission_id()));
  if (!parsed) return;
  dds::MissionMessage& m = *parsed;
  const core::RevisionOutcome r = core_->ApplyRevision(m.mission, m.revision);
  if (r != core::RevisionOutcome::kApplied) {
    ++missions_rejected_;
    last_error_ = "revision " + std::to_string(m.revision) + " of mission " + std::to_string(m.mission_id) +
                  " is not the flown mission with events appended";
    spdlog::error("agent {}: {}; keeping revision {}", opt_.agent_id, last_error_, core_->revision());
    return;
  }
  mission_ = std::move(m);
  announce_now_ = true;
  const core::FormationEvent& e = mission_->mission.events.back();
  spdlog::info("agent {}: mission {} revision {}: formation change at {:.3f} s over {:.3f} s (now {:.3f} s)",
               opt_.agent_id, mission_id_, core_->revision(), e.at_s, e.transition_s, core_->time_s());
}

bool HostedAgent::ClockReady(const dds::MissionMessage& m) {
  const dds::ClockState before = clock_state_;
  if (opt_.mode == dds::Mode::kLockstep || m.issuer.empty() || !host_.timesync_) {
    // Lockstep runs on the clock topic; a mission without issuer (written by a tool of its
    // own) starts on this host's clock, as it says.
    clock_state_ = dds::ClockState::kUnused;
    clock_.reset();
    return true;
  }
  host_.timesync_->Want(m.issuer);
  clock_ = host_.timesync_->Estimate(m.issuer);
  const double limit_ns = opt_.max_clock_offset_ms * 1e6;
  if (!clock_) {
    clock_state_ = dds::ClockState::kWaiting;
  } else if (std::abs(static_cast<double>(clock_->offset_ns)) > limit_ns) {
    clock_state_ = dds::ClockState::kRefused;
  } else {
    clock_state_ = dds::ClockState::kSynced;
  }
  if (clock_state_ != before) {
    announce_now_ = true;
    const double off_ms = clock_ ? static_cast<double>(clock_->offset_ns) * 1e-6 : 0.0;
    const double err_ms = clock_ ? static_cast<double>(clock_->error_bound_ns) * 1e-6 : 0.0;
    switch (clock_state_) {
      case dds::ClockState::kWaiting:
        spdlog::warn(
            "agent {}: mission {} waits for an estimate of the clock of its issuer '{}': holding here until it "
            "answers on {} (an issuer that never does is not running, or its DDS permissions lack the topic)",
            opt_.agent_id, m.mission_id, m.issuer, dds::kTimesyncResponseTopic);
        break;
      case dds::ClockState::kRefused:
        spdlog::error(
            "agent {}: refuses mission {}: the clock of its issuer '{}' is {:+.1f} ms (+-{:.1f}) off this host's, "
            "above --max-clock-offset-ms {:.0f}; holding here",
            opt_.agent_id, m.mission_id, m.issuer, off_ms, err_ms, opt_.max_clock_offset_ms);
        break;
      case dds::ClockState::kSynced:
        spdlog::info("agent {}: mission {} on the clock of '{}': offset {:+.3f} ms (+-{:.3f})", opt_.agent_id,
                     m.mission_id, m.issuer, off_ms, err_ms);
        break;
      case dds::ClockState::kUnused:
        break;
    }
  }
  return clock_state_ == dds::ClockState::kSynced;
}

void HostedAgent::RetryAwaitingMission(std::int64_t now_mono) {
  if (!awaiting_clock_ || now_mono < next_clock_ns_) return;
  next_clock_ns_ = now_mono + kClockRetryNs;
  const idl::MissionSpec spec = *awaiting_clock_;
  ApplyMission(spec);
}

void HostedAgent::SlewMissionClock(std::int64_t now_mono) {
  if (clock_state_ != dds::ClockState::kSynced || !mission_ || now_mono < next_clock_ns_) return;
  next_clock_ns_ = now_mono + kClockRefreshNs;
  const auto e = host_.timesync_->Estimate(mission_->issuer);
  if (!e) return;  // a new issuer not answered yet: stay on the last estimate
  // An estimate much less certain than the one in use (a burst of slow exchanges on a loaded
  // host: every exchange in the filter's window slow) does not move mission time: its error
  // bound allows more than the slew it would cause. ClockOffsets saw followers slewed 10-30 ms
  // off their leader so, at 2 ms/s, after a correct start.
  if (clock_ && e->error_bound_ns > std::max<std::int64_t>(2 * clock_->error_bound_ns, kSlewTrustNs)) return;
  // The clocks read after the estimate (its lock may have been held), at one instant.
  const dds::ClockPair now = dds::ReadClockPair();
  const std::int64_t target = now.mono_ns + (mission_->start_time_ns - (now.real_ns + e->offset_ns));
  const std::int64_t step = std::clamp(target - mono0_ns_, -kMaxSlewNs, kMaxSlewNs);
  mono0_ns_ += step;
  if (std::abs(target - mono0_ns_) > 50'000'000 && log_clock_()) {
    spdlog::warn("agent {}: the clock of '{}' moved {:+.1f} ms against this host's; following it at {:.0f} ms/s",
                 opt_.agent_id, mission_->issuer, static_cast<double>(target - mono0_ns_) * 1e-6,
                 static_cast<double>(kMaxSlewNs) * 1e-6);
  }
  clock_ = e;
}

const dds::MissionMessage& AgentRunner::Impl::ParsedMission(const idl::MissionSpec& spec) {
  // A host's agents get the same spec at once: one parse (a 200-agent mission takes
  // milliseconds to validate), not one per agent inside one loop iteration.
  if (!parsed_ || parsed_->spec.mission_id() != spec.mission_id() ||
      parsed_->spec.start_time_ns() != spec.start_time_ns() || parsed_->spec.revision() != spec.revision() ||
      parsed_->spec.mission_json() != spec.mission_json()) {
    parsed_.emplace();
    parsed_->spec = spec;
    try {
      parsed_->mission = dds::FromIdl(spec);
    } catch (const core::MissionError& e) {
      parsed_->error = e;
    }
  }
  if (parsed_->error) throw *parsed_->error;
  return *parsed_->mission;
}

void HostedAgent::ApplyCommand(const dds::CommandMessage& c) {
  if (c.kind == dds::CommandKind::kPromote) {
    if (!core_->has_mission()) return;
    spdlog::warn("agent {}: command promote: agent {} leads", opt_.agent_id, c.target_id);
    core_->PromoteLeader(c.target_id);
    UpdateLeaderReader();
    announce_now_ = true;
    return;
  }
  if (c.target_id != -1 && c.target_id != opt_.agent_id) return;
  spdlog::warn("agent {}: command {}", opt_.agent_id, dds::ToString(c.kind));
  if (c.kind == dds::CommandKind::kLand) {
    core_->CommandLand();
  } else {
    core_->CommandHover();  // abort and hover: hold where it is
  }
  announce_now_ = true;
}

void HostedAgent::ReportLeaderLoss() {
  // core's LeaderSupervisor committed a loss at this step (and applied the policy).
  losses_reported_ = core_->leader_losses();
  const core::LeaderLossEvent& e = core_->leader_loss();
  const std::string cause(core::ToString(e.cause));
  ++leader_losses_;
  leader_loss_cause_ = cause;
  nlohmann::json ev = {{"t_s", e.t_s},
                       {"hold_t_s", e.hold_t_s},
                       {"cause", cause},
                       {"lost_leader", e.lost_leader},
                       {"last_leader_sample_t_s", e.last_sample_t_s},
                       {"status", core::ToString(core_->status())},
                       {"new_leader", core_->role() == AgentRole::kLeader ? opt_.agent_id : core_->leader_id()}};
  loss_events_.push_back(ev);
  spdlog::warn("agent {}: leader {} lost ({}) at t={:.3f} s, last sample t={:.3f} s: now {} {}", opt_.agent_id,
               e.lost_leader, cause, e.t_s, e.last_sample_t_s, core::ToString(core_->role()),
               core::ToString(core_->status()));
  announce_now_ = true;
}

}  // namespace swarm::agent
