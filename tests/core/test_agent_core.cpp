// AgentCore's two-stage leader loss (LeaderSupervisor: the deadline, then deadline + lease):
// older than the deadline the follower holds where it is instead of flying the extrapolated
// estimate; fresh samples resume the formation; only the timeout (or the transport) commits
// the loss and applies the mission's policy.
#include <gtest/gtest.h>

#include "spiral_pair.hpp"
#include "swarm/core/agent_core.hpp"

namespace swarm::core {
namespace {

Mission SpiralPair() { return fixtures::SpiralPairMission("stale"); }

struct Pair {
  AgentCore leader, follower;
  AgentSample last{};
  explicit Pair(const AgentConfig& cfg) : leader(0, Vec3::Zero(), cfg), follower(1, Vec3::Zero(), cfg) {
    const Mission m = SpiralPair();
    leader.SetMission(m);
    follower.SetMission(m);
  }
  /// One control step of both; the follower gets the leader's sample every 10 steps (100 Hz)
  /// while `deliver`, otherwise nothing.
  const AgentSample& Step(bool deliver) {
    const bool send = deliver && leader.time_s() >= last.t_s + 0.01 - 1e-9;
    const AgentSample& s = leader.Step(nullptr);
    if (send) last = s;
    return follower.Step(send ? &last : nullptr);
  }
  void Run(double until_s, bool deliver) {
    while (follower.time_s() < until_s - 1e-9) Step(deliver);
  }
};

AgentConfig TwoStage() {
  AgentConfig cfg;
  cfg.supervision.deadline_s = 0.03;
  cfg.supervision.lease_s = 0.47;
  return cfg;
}

TEST(AgentCoreLeaderStale, AShortSilenceIsAHoldAndTheFormationResumes) {
  Pair p(TwoStage());
  p.Run(10.0, true);
  ASSERT_EQ(p.follower.status(), AgentStatus::kFlying);
  ASSERT_FALSE(p.follower.leader_stale());
  ASSERT_LT(p.follower.formation().slot().p_W.norm(), 1e3);
  const double last_sample_t = p.last.t_s;
  // 0.2 s without samples: held from the first step whose estimate is older than 30 ms.
  Vec3 hold = Vec3::Constant(std::nan(""));
  while (p.follower.time_s() < 10.2) {
    const double t = p.follower.time_s();
    const AgentSample& s = p.Step(false);
    if (t - last_sample_t > 0.03 + 1e-9) {
      ASSERT_TRUE(p.follower.leader_stale()) << "t=" << t;
      if (std::isnan(hold.x())) hold = s.p_ref_W;
      EXPECT_EQ(s.p_ref_W, hold) << "t=" << t;  // a fixed point, not the moving estimate
      EXPECT_EQ(p.follower.reference().v_W, Vec3::Zero());
    } else {
      EXPECT_FALSE(p.follower.leader_stale()) << "t=" << t;
    }
  }
  EXPECT_EQ(p.follower.status(), AgentStatus::kFlying);  // not committed: no policy applied
  EXPECT_EQ(p.follower.leader_loss_cause(), LeaderLossCause::kNone);
  EXPECT_EQ(p.follower.leader_stale_episodes(), 1U);
  // Samples again: following resumes and the follower is back in its slot.
  p.Step(true);
  EXPECT_FALSE(p.follower.leader_stale());
  p.Run(16.0, true);
  const Vec3 err = p.follower.plant_state().segment<3>(idx::kP) - p.follower.formation().slot().p_W;
  EXPECT_LT(err.norm(), 0.03) << "formation not re-formed 6 s after the hold";
  EXPECT_EQ(p.follower.leader_stale_episodes(), 1U);
}

TEST(AgentCoreLeaderStale, ALongSilenceCommitsTheLossAndHoversAtTheHoldPoint) {
  Pair p(TwoStage());
  p.Run(10.0, true);
  const double last_sample_t = p.last.t_s;
  Vec3 hold = Vec3::Zero();
  bool held = false;
  while (p.follower.status() == AgentStatus::kFlying && p.follower.time_s() < 12.0) {
    const AgentSample& s = p.Step(false);
    if (!held && p.follower.leader_stale()) {
      hold = s.p_ref_W;
      held = true;
    }
  }
  ASSERT_TRUE(held);
  EXPECT_EQ(p.follower.status(), AgentStatus::kHovering);  // the mission's default policy
  EXPECT_EQ(p.follower.leader_loss_cause(), LeaderLossCause::kDeadlineLease);
  // Committed by the first step whose estimate is older than 0.5 s (Step then advances 1 ms).
  EXPECT_GT(p.follower.time_s() - last_sample_t, 0.5);
  EXPECT_LE(p.follower.time_s() - last_sample_t, 0.5 + 0.002 + 1e-9);
  EXPECT_FALSE(p.follower.leader_stale());
  p.Run(p.follower.time_s() + 6.0, false);
  // It hovers where it stopped following, not where it drifted to while braking.
  EXPECT_EQ(p.follower.reference().p_W, hold);
  EXPECT_LT((p.follower.plant_state().segment<3>(idx::kP) - hold).norm(), 0.05);
}

TEST(AgentCoreLeaderStale, DefaultConfigHasNoHoldStage) {
  Pair p(AgentConfig{});  // lease 0: the loss is committed at the deadline (the simulator's default)
  p.Run(10.0, true);
  while (p.follower.status() == AgentStatus::kFlying && p.follower.time_s() < 11.0) {
    p.Step(false);
    EXPECT_FALSE(p.follower.leader_stale());
  }
  EXPECT_EQ(p.follower.status(), AgentStatus::kHovering);
  EXPECT_EQ(p.follower.leader_stale_episodes(), 0U);
}

/// The spiral with followers 1, 2 and 3 and promotion on leader loss; agent 3's core, fed the
/// leader's samples until t = 5 s, then nothing.
AgentCore PromotingFollower3(const std::vector<std::pair<int, std::uint64_t>>& processes) {
  Mission m = SpiralPair();
  m.on_leader_loss = LeaderLossPolicy::kPromote;
  for (int id : {2, 3}) {
    SlotSpec s;
    s.id = id;
    s.offset_m = Vec2(-1.0 * id, 0.0);
    m.slots.push_back(s);
  }
  AgentCore leader(0, Vec3::Zero(), TwoStage());
  AgentCore f3(3, Vec3::Zero(), TwoStage());
  leader.SetMission(m);
  f3.SetMission(m);
  for (const auto& [id, process] : processes) f3.OnAgentProcess(id, process);
  AgentSample last{};
  while (f3.time_s() < 5.0) {
    const bool send = leader.time_s() >= last.t_s + 0.01 - 1e-9;
    const AgentSample& s = leader.Step(nullptr);
    if (send) last = s;
    f3.Step(send ? &last : nullptr);
  }
  while (f3.leader_losses() == 0 && f3.time_s() < 7.0) f3.Step(nullptr);
  return f3;
}

TEST(AgentCoreProcesses, PromotionSkipsTheAgentsOfTheLostLeadersProcess) {
  // Agents 0 and 1 share a process (a host): losing the leader loses 1 too, so 2 leads.
  const AgentCore hosted = PromotingFollower3({{0, 7}, {1, 7}, {2, 8}});
  ASSERT_EQ(hosted.leader_losses(), 1U);
  EXPECT_EQ(hosted.leader_id(), 2);
  EXPECT_EQ(hosted.role(), AgentRole::kFollower);
  // One process per agent (or nothing known): 1 is the next follower by slot order.
  EXPECT_EQ(PromotingFollower3({{0, 7}, {1, 8}, {2, 9}}).leader_id(), 1);
  EXPECT_EQ(PromotingFollower3({}).leader_id(), 1);
  // This agent's own process is never its own loss: it shares 0's and goes on with 1 and 2 gone.
  EXPECT_EQ(PromotingFollower3({{0, 7}, {1, 7}, {2, 7}, {3, 7}}).leader_id(), 3);
}

// A follower restarted while its leader was replaced (docs/reliability.md "A rejoining
// follower"): the announces name the promoted leader, and the follower re-slots on it.
TEST(AgentCoreRejoin, ALateFollowerFollowsTheLeaderTheAnnouncesName) {
  Mission m = SpiralPair();
  m.on_leader_loss = LeaderLossPolicy::kPromote;
  SlotSpec s2;
  s2.id = 2;
  s2.offset_m = Vec2(-2.0, 0.0);
  m.slots.push_back(s2);
  AgentCore late(2, Vec3::Zero(), TwoStage());
  late.SetMission(m, true, {7, 9.5, 0});
  EXPECT_EQ(late.leader_id(), 0);
  late.OnAgentAnnounced(0, 7, true, 9.5);  // the named leader: never adopted this way
  EXPECT_EQ(late.leader_id(), 0);
  late.OnAgentAnnounced(1, 8, true, 9.5);  // another mission
  EXPECT_EQ(late.leader_id(), 0);
  late.OnAgentAnnounced(1, 7, true, 9.6);
  EXPECT_EQ(late.leader_id(), 1);
  EXPECT_EQ(late.adopted_leader(), 1);
  EXPECT_EQ(late.role(), AgentRole::kFollower);
  EXPECT_EQ(late.status(), AgentStatus::kFlying);
  // Its slot relative to agent 1 (slot (1, 1.7)): (-2, 0) - (1, 1.7).
  EXPECT_NEAR(late.formation().offset_m().x(), -3.0, 1e-12);
  EXPECT_NEAR(late.formation().offset_m().y(), -1.7, 1e-12);

  // There from the start, a follower does not switch on an announce: it sees the loss itself.
  AgentCore start(2, Vec3::Zero(), TwoStage());
  start.SetMission(m, true, {7, 0.0, 0});
  start.OnAgentAnnounced(1, 7, true, 0.5);
  EXPECT_EQ(start.leader_id(), 0);
  EXPECT_EQ(start.adopted_leader(), -1);
}

}  // namespace
}  // namespace swarm::core
