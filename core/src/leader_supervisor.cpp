#include "swarm/core/leader_supervisor.hpp"

#include <algorithm>
#include <cmath>

namespace swarm::core {

namespace {
// Ages are differences of mission times on the 1 ms grid: a sample exactly one deadline old
// (8.03 - 8.00) must not count as older than the deadline through rounding.
constexpr double kEps_s = 1e-9;
}  // namespace

std::string_view ToString(LeaderLossCause c) {
  switch (c) {
    case LeaderLossCause::kNone:
      return "";
    case LeaderLossCause::kDeadlineLease:
      return "deadline+lease";
    case LeaderLossCause::kLiveliness:
      return "liveliness";
    case LeaderLossCause::kNoFirstSample:
      return "timeout";
  }
  return "?";
}

LeaderSupervisor::LeaderSupervisor(const LeaderSupervisionParams& p) : p_(p) {}

void LeaderSupervisor::StartMission(std::uint64_t mission_id, double joined_at_s, bool leads, int mission_leader) {
  mission_id_ = mission_id;
  late_ = leads && joined_at_s > p_.late_join_s;
  late_follower_ = !leads && joined_at_s > p_.late_join_s;
  mission_leader_ = mission_leader;
  holding_ = false;
}

void LeaderSupervisor::Await(int leader_id, double t_s) {
  leader_id_ = leader_id;
  waiting_since_t_ = t_s;
  newest_received_t_ = -1e300;
  liveliness_lost_ = false;
  holding_ = false;
  waiting_announced_ = false;
  waiting_discovered_ = false;
}

void LeaderSupervisor::OnSampleReceived(double sample_t_s, double t_s) {
  // A sample received after a liveliness loss proves life again (the "regained" event can
  // lag behind the data). A stamp from the future (a skewed clock) does not count as "in hand".
  liveliness_lost_ = false;
  if (std::isfinite(sample_t_s) && sample_t_s <= t_s + kEps_s) {
    newest_received_t_ = std::max(newest_received_t_, sample_t_s);
  }
}

void LeaderSupervisor::OnLivelinessLost(double t_s) {
  if (!liveliness_lost_) liveliness_lost_t_ = t_s;
  liveliness_lost_ = true;
}

void LeaderSupervisor::OnLivelinessRegained() { liveliness_lost_ = false; }

LeaderSupervisor::AnnounceAction LeaderSupervisor::OnAnnounce(int agent_id, std::uint64_t mission_id, bool leads,
                                                              double t_s) {
  roster_[agent_id] = {mission_id, leads, t_s};
  if (!leads || mission_id != mission_id_ || mission_id == 0) return AnnounceAction::kNone;
  // The mission's leader restarted mid-mission (a late join as leader) while another agent
  // already leads it (promoted when this one was lost): two leaders must not fly the same
  // trajectory, so the late one yields (docs/reliability.md "A restarted ex-leader").
  if (late_) {
    late_ = false;
    return AnnounceAction::kYield;
  }
  // A follower that restarted mid-mission follows the leader that was promoted while it was
  // gone, not the one its mission names (hovering, or gone): the announces say who leads.
  // The mission's own leader is never adopted this way (a restarted ex-leader announces that
  // it leads until it yields).
  if (late_follower_ && agent_id != leader_id_ && agent_id != mission_leader_ && mission_leader_ >= 0) {
    return AnnounceAction::kFollow;
  }
  return AnnounceAction::kNone;
}

void LeaderSupervisor::OnAgentGone(int agent_id) {
  roster_.erase(agent_id);
  discovered_.erase(agent_id);
}

void LeaderSupervisor::OnAgentDiscovered(int agent_id) { discovered_.insert(agent_id); }

bool LeaderSupervisor::LeaderDiscovered(double t_s) const {
  if (discovered_.count(leader_id_) == 0) return false;
  if (t_s - waiting_since_t_ > p_.first_sample_grace_s + p_.discovered_wait_s + kEps_s) return false;
  // A recent announce for another mission: it is alive but not flying this one.
  const auto it = roster_.find(leader_id_);
  return it == roster_.end() || t_s - it->second.t_s > p_.first_sample_grace_s || it->second.mission_id == 0 ||
         it->second.mission_id == mission_id_;
}

bool LeaderSupervisor::LeaderAnnounces(double t_s) const {
  const auto it = roster_.find(leader_id_);
  if (it == roster_.end()) return false;
  const Announce& a = it->second;
  return t_s - a.t_s <= p_.first_sample_grace_s && (a.mission_id == 0 || a.mission_id == mission_id_);
}

LeaderSupervisor::Decision LeaderSupervisor::Evaluate(double t_s, bool has_sample, double last_sample_t_s) {
  // Two stages (docs/agents.md "Leader loss"). Older than the deadline the follower holds
  // where it is (reversible: a fresh sample resumes the formation). The loss is committed, and
  // the mission's policy applied, when the estimate is older than deadline + lease, or when
  // the leader's liveliness is lost and its newest sample is not fresh: a real loss is
  // committed within the deadline + lease of the last sample, and a starved or lossy link
  // costs a short hold instead of the mission.
  LeaderLossCause cause = LeaderLossCause::kNone;
  waiting_announced_ = false;
  waiting_discovered_ = false;
  if (has_sample) {
    const double age = t_s - last_sample_t_s;
    const bool expired = age > p_.deadline_s + p_.lease_s + kEps_s;
    const bool not_alive =
        liveliness_lost_ && t_s >= liveliness_lost_t_ - kEps_s && age > 1.5 * p_.publish_period_s + kEps_s;
    // Catching up after the transport stalled: a sample later than this (replayed) instant is
    // already in hand, so the leader is alive. Not a loss.
    const bool alive_later = newest_received_t_ > t_s + kEps_s;
    if ((expired || not_alive) && !alive_later) {
      cause = expired ? LeaderLossCause::kDeadlineLease : LeaderLossCause::kLiveliness;
    } else if (age > p_.deadline_s + kEps_s) {
      if (!holding_) {
        holding_ = true;
        hold_since_t_ = t_s;
        ++stale_episodes_;
      }
      return Decision::kHold;
    } else {
      holding_ = false;
      return Decision::kFollow;
    }
  } else {
    if (t_s - waiting_since_t_ <= p_.first_sample_grace_s) return Decision::kAwaitFirst;
    // No sample of the leader yet. If it announces itself (within the grace, with this mission
    // or none yet), it is alive and only its state topic is not matched yet (DDS endpoint
    // discovery is repaired at the heartbeat period, seconds on a lossy link): keep waiting.
    if (LeaderAnnounces(t_s)) {
      waiting_announced_ = true;
      return Decision::kAwaitFirst;
    }
    // Neither samples nor announces, but its participant is discovered and alive: endpoint
    // discovery between the two may still be repairing a loss (both topics match through it).
    // A leader that died is dropped when its lease expires (OnAgentGone), and the loss is
    // committed then; a live one that never sends is bounded by discovered_wait_s.
    if (LeaderDiscovered(t_s)) {
      waiting_discovered_ = true;
      return Decision::kAwaitFirst;
    }
    cause = LeaderLossCause::kNoFirstSample;
  }
  event_ = {t_s, holding_ ? hold_since_t_ : t_s, has_sample ? last_sample_t_s : -1.0, leader_id_, cause};
  ++losses_;
  holding_ = false;
  return Decision::kCommit;
}

}  // namespace swarm::core
