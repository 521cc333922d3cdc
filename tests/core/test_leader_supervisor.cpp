// LeaderSupervisor: the leader-loss rule both transports feed (docs/agents.md "Leader loss"):
// hold at the deadline, commit at deadline + lease or on lost liveliness with no fresh
// sample, no commit while a later sample is in hand, the first-sample grace extended by the
// leader's announces, and a late-joined leader yielding to one promoted meanwhile.
#include <gtest/gtest.h>

#include "swarm/core/leader_supervisor.hpp"

namespace swarm::core {
namespace {

using D = LeaderSupervisor::Decision;

LeaderSupervisionParams Agent() {  // swarm_agent's defaults at 100 Hz
  LeaderSupervisionParams p;
  p.deadline_s = 0.03;
  p.lease_s = 0.5;
  p.first_sample_grace_s = 3.0;
  p.publish_period_s = 0.01;
  return p;
}

LeaderSupervisor Following(const LeaderSupervisionParams& p) {
  LeaderSupervisor s(p);
  s.StartMission(7, 0.0, false);
  s.Await(0, 0.0);
  return s;
}

TEST(LeaderSupervisor, HoldsAtTheDeadlineAndCommitsAtDeadlinePlusLease) {
  LeaderSupervisor s = Following(Agent());
  EXPECT_EQ(s.Evaluate(8.030, true, 8.0), D::kFollow);  // exactly one deadline old
  EXPECT_EQ(s.Evaluate(8.031, true, 8.0), D::kHold);
  EXPECT_EQ(s.Evaluate(8.5, true, 8.0), D::kHold);
  EXPECT_EQ(s.stale_episodes(), 1U);
  EXPECT_EQ(s.Evaluate(8.530, true, 8.0), D::kHold);
  EXPECT_EQ(s.Evaluate(8.531, true, 8.0), D::kCommit);
  EXPECT_EQ(s.event().cause, LeaderLossCause::kDeadlineLease);
  EXPECT_DOUBLE_EQ(s.event().hold_t_s, 8.031);
  EXPECT_DOUBLE_EQ(s.event().t_s, 8.531);
  EXPECT_DOUBLE_EQ(s.event().last_sample_t_s, 8.0);
  EXPECT_EQ(s.event().lost_leader, 0);
  EXPECT_EQ(s.losses(), 1U);
}

TEST(LeaderSupervisor, AHoldEndsWithAFreshSample) {
  LeaderSupervisor s = Following(Agent());
  EXPECT_EQ(s.Evaluate(8.1, true, 8.0), D::kHold);
  EXPECT_EQ(s.Evaluate(8.101, true, 8.1), D::kFollow);
  EXPECT_EQ(s.Evaluate(8.2, true, 8.1), D::kHold);
  EXPECT_EQ(s.stale_episodes(), 2U);
  EXPECT_EQ(s.losses(), 0U);
}

TEST(LeaderSupervisor, LostLivelinessCommitsFromItsTimeWhenNoFreshSampleIsInHand) {
  LeaderSupervisor s = Following(Agent());
  s.OnLivelinessLost(8.501);
  EXPECT_EQ(s.Evaluate(8.5, true, 8.0), D::kHold);  // before the event (a replayed step)
  EXPECT_EQ(s.Evaluate(8.501, true, 8.0), D::kCommit);
  EXPECT_EQ(s.event().cause, LeaderLossCause::kLiveliness);
  EXPECT_DOUBLE_EQ(s.event().hold_t_s, 8.5);  // the first held step
  // A sample received after the event proves life again.
  LeaderSupervisor r = Following(Agent());
  r.OnLivelinessLost(8.2);
  r.OnSampleReceived(8.2, 8.2);
  EXPECT_EQ(r.Evaluate(8.2, true, 8.2), D::kFollow);
  EXPECT_EQ(r.Evaluate(8.22, true, 8.2), D::kFollow);
  // Lost liveliness with a fresh sample (within 1.5 periods) is not a loss.
  LeaderSupervisor f = Following(Agent());
  f.OnLivelinessLost(8.0);
  EXPECT_EQ(f.Evaluate(8.015, true, 8.0), D::kFollow);
  EXPECT_EQ(f.Evaluate(8.016, true, 8.0), D::kCommit);
}

TEST(LeaderSupervisor, NoCommitWhileALaterSampleIsInHand) {
  // Catching up after a stall: steps replay instants the leader has already published past.
  LeaderSupervisor s = Following(Agent());
  s.OnSampleReceived(9.0, 9.001);
  EXPECT_EQ(s.Evaluate(8.6, true, 8.0), D::kHold);
  EXPECT_EQ(s.losses(), 0U);
  // A stamp from the future (a skewed clock) is not in hand.
  LeaderSupervisor f = Following(Agent());
  f.OnSampleReceived(20.0, 9.0);
  EXPECT_EQ(f.Evaluate(8.6, true, 8.0), D::kCommit);
}

TEST(LeaderSupervisor, FirstSampleGraceIsExtendedWhileTheLeaderAnnouncesItself) {
  LeaderSupervisor s = Following(Agent());
  EXPECT_EQ(s.Evaluate(3.0, false, 0.0), D::kAwaitFirst);
  s.OnAnnounce(0, 7, true, 2.5);
  EXPECT_EQ(s.Evaluate(4.0, false, 0.0), D::kAwaitFirst);
  EXPECT_TRUE(s.waiting_on_announced_leader());
  EXPECT_EQ(s.Evaluate(5.6, false, 0.0), D::kCommit);  // its last announce is older than the grace
  EXPECT_EQ(s.event().cause, LeaderLossCause::kNoFirstSample);
  // An announce for another mission does not count; one for none does.
  LeaderSupervisor o = Following(Agent());
  o.OnAnnounce(0, 8, false, 2.9);
  EXPECT_EQ(o.Evaluate(3.1, false, 0.0), D::kCommit);
  LeaderSupervisor n = Following(Agent());
  n.OnAnnounce(0, 0, false, 2.9);
  EXPECT_EQ(n.Evaluate(3.1, false, 0.0), D::kAwaitFirst);
  n.OnAgentGone(0);
  EXPECT_EQ(n.Evaluate(3.2, false, 0.0), D::kCommit);
  // A late joiner waits from the time it joined; a promotion restarts the wait.
  LeaderSupervisor l(Agent());
  l.StartMission(7, 10.0, false);
  l.Await(0, 10.0);
  EXPECT_EQ(l.Evaluate(12.9, false, 0.0), D::kAwaitFirst);
  l.Await(1, 12.9);
  EXPECT_EQ(l.Evaluate(15.8, false, 0.0), D::kAwaitFirst);
}

// The netimpair_loss30 flake (docs/reliability.md): under 30 % loss the endpoint discovery
// between the leader and one follower stayed unrepaired for seconds, so that follower got
// neither the leader's samples nor its announces, while the leader's participant was
// discovered and alive all along; at the grace (3 s) it declared its live leader lost.
TEST(LeaderSupervisor, FirstSampleGraceIsExtendedWhileTheLeadersParticipantIsDiscovered) {
  LeaderSupervisionParams p = Agent();
  p.discovered_wait_s = 10.0;
  LeaderSupervisor s = Following(p);
  s.OnAgentDiscovered(0);
  EXPECT_EQ(s.Evaluate(3.001, false, 0.0), D::kAwaitFirst);  // before: kCommit (timeout)
  EXPECT_TRUE(s.waiting_on_discovered_leader());
  EXPECT_FALSE(s.waiting_on_announced_leader());
  EXPECT_EQ(s.Evaluate(7.0, false, 0.0), D::kAwaitFirst);
  EXPECT_EQ(s.Evaluate(7.01, true, 7.0), D::kFollow);  // endpoint discovery repaired
  EXPECT_FALSE(s.waiting_on_discovered_leader());
  EXPECT_EQ(s.losses(), 0U);

  // Bounded: a live participant that never sends is lost at grace + discovered_wait_s.
  LeaderSupervisor b = Following(p);
  b.OnAgentDiscovered(0);
  EXPECT_EQ(b.Evaluate(13.0, false, 0.0), D::kAwaitFirst);
  EXPECT_EQ(b.Evaluate(13.001, false, 0.0), D::kCommit);
  EXPECT_EQ(b.event().cause, LeaderLossCause::kNoFirstSample);

  // A leader that died is dropped at its lease: lost from then (past the grace).
  LeaderSupervisor g = Following(p);
  g.OnAgentDiscovered(0);
  EXPECT_EQ(g.Evaluate(3.5, false, 0.0), D::kAwaitFirst);
  g.OnAgentGone(0);
  EXPECT_EQ(g.Evaluate(3.51, false, 0.0), D::kCommit);

  // Alive, but announcing another mission: not waited for past the grace.
  LeaderSupervisor o = Following(p);
  o.OnAgentDiscovered(0);
  o.OnAnnounce(0, 8, false, 2.9);
  EXPECT_EQ(o.Evaluate(3.1, false, 0.0), D::kCommit);

  // Other agents' participants do not count, and the default (the simulator) waits for none.
  LeaderSupervisor x = Following(p);
  x.OnAgentDiscovered(2);
  EXPECT_EQ(x.Evaluate(3.001, false, 0.0), D::kCommit);
  LeaderSupervisor d = Following(Agent());
  d.OnAgentDiscovered(0);
  EXPECT_EQ(d.Evaluate(3.001, false, 0.0), D::kCommit);
}

TEST(LeaderSupervisor, ALateLeaderYieldsToOneLeadingItsMission) {
  using A = LeaderSupervisor::AnnounceAction;
  LeaderSupervisor s(Agent());
  s.StartMission(7, 9.5, true, 0);
  EXPECT_TRUE(s.late_leader());
  EXPECT_EQ(s.OnAnnounce(2, 7, false, 9.6), A::kNone);  // a follower
  EXPECT_EQ(s.OnAnnounce(1, 8, true, 9.6), A::kNone);   // leads another mission
  EXPECT_EQ(s.OnAnnounce(1, 7, true, 9.7), A::kYield);
  EXPECT_FALSE(s.late_leader());
  LeaderSupervisor start(Agent());
  start.StartMission(7, 0.5, true, 0);  // at the start: not late
  EXPECT_EQ(start.OnAnnounce(1, 7, true, 0.6), A::kNone);
}

// The kill-matrix row FollowerHostKilledThenLeader: a follower restarted after its leader was
// replaced follows the promoted one, which the announces name.
TEST(LeaderSupervisor, ALateFollowerFollowsALeaderPromotedWhileItWasGone) {
  using A = LeaderSupervisor::AnnounceAction;
  LeaderSupervisor s(Agent());
  s.StartMission(7, 9.5, false, 0);
  s.Await(0, 9.5);
  EXPECT_TRUE(s.late_follower());
  EXPECT_EQ(s.OnAnnounce(0, 7, true, 9.6), A::kNone);    // the mission's own leader
  EXPECT_EQ(s.OnAnnounce(3, 7, false, 9.6), A::kNone);   // a follower
  EXPECT_EQ(s.OnAnnounce(1, 8, true, 9.6), A::kNone);    // leads another mission
  EXPECT_EQ(s.OnAnnounce(1, 7, true, 9.7), A::kFollow);  // promoted
  s.Await(1, 9.7);
  EXPECT_EQ(s.OnAnnounce(1, 7, true, 9.8), A::kNone);  // already followed
  // A follower there from the start learns of promotions from the loss it sees itself.
  LeaderSupervisor start(Agent());
  start.StartMission(7, 0.5, false, 0);
  EXPECT_EQ(start.OnAnnounce(1, 7, true, 0.6), A::kNone);
}

TEST(LeaderSupervisor, DefaultsCommitAtTheDeadlineWithoutAHold) {
  LeaderSupervisor s = Following({});
  EXPECT_EQ(s.Evaluate(1.1, true, 1.0), D::kFollow);
  EXPECT_EQ(s.Evaluate(1.101, true, 1.0), D::kCommit);
  EXPECT_EQ(s.stale_episodes(), 0U);
  EXPECT_EQ(ToString(s.event().cause), "deadline+lease");
}

}  // namespace
}  // namespace swarm::core
