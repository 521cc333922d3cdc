// Lockstep: paper mission 2 with three agent processes driven by swarm_ctl clock must
// reproduce the in-process simulation with the same delivery model (publish period 0.01 s,
// one-sample delay: swarm_sim run --publish-period-s 0.01 --latency-s 0.01) at every logged
// sample, with one process per agent (domain 55) and with one host of all three (domain 59).
// The same with a formation event (missions/formation_change.json, the line-to-ring change
// flown by AgentCore in both): domain 58. With collision avoidance (missions/crossing_swap.json,
// seven agents in two hosts, neighbours exchanged on swarm/host_states): domain 76; and the
// 20-agent permutation (missions/permutation_20.json, 21 agents in two hosts): domain 77.
#include <gtest/gtest.h>

#include <functional>

#include "agent_harness.hpp"
#include "lockstep_compare.hpp"

namespace swarm::test {
namespace {

/// Flies `mission` in lockstep, its agents started by `start` (default: one process each),
/// and compares every published sample with the in-process simulation.
void ExpectLockstep(int domain, const std::string& dir, const std::string& mission,
                    const std::function<void(Swarm&, const core::Mission&)>& start = {}) {
  Swarm swarm(domain, TestDir(dir));
  Watcher watch(domain);
  const std::string mission_file = Src(mission);
  const core::Mission m = core::ParseMissionText(ReadText(mission_file));
  if (start) {
    start(swarm, m);
  } else {
    for (int id : m.AgentIds()) swarm.StartAgent(id, {"--mode", "lockstep"});
  }
  const std::size_t n = m.AgentIds().size();
  ASSERT_TRUE(watch.WaitFor([n](const auto& a) { return a.size() >= n; }, 30));
  swarm.StartMission(mission_file, 0);
  Proc& clock = swarm.StartCtl("ctl_clock", {"clock", "--period-steps", "10", "--timeout-s", "60"});
  const int rc = clock.Wait(180.0);
  ASSERT_EQ(rc, 0) << ReadText(clock.log());
  std::printf("%s", ReadText(clock.log()).c_str());
  swarm.StopAll(5.0);
  for (const auto& [id, code] : swarm.exit_codes()) EXPECT_EQ(code, 0) << "agent " << id;

  const std::size_t expected = ExpectedLockstepSamples(m);
  for (const auto& [id, c] : CompareLockstepWithSim(m, swarm)) {
    EXPECT_EQ(c.rows, expected) << "agent " << id << " published samples";
    EXPECT_EQ(c.compared, expected) << "agent " << id;
    EXPECT_EQ(c.time_mismatches, 0U) << "agent " << id;
    EXPECT_LE(c.worst_m, 1e-6) << "agent " << id << " t=" << c.worst_t_s << " s: |p_dds - p_sim| = " << c.worst_m
                               << " m";
    std::printf("agent %d: %zu samples compared, max |p_dds - p_sim| = %.3g m\n", id, c.compared, c.worst_m);
  }
}

TEST(AgentLockstep, PaperMission2ReproducesTheInProcessSim) {
  ExpectLockstep(55, "lockstep_mission2", "missions/paper_mission2.json");
}

// One host flying all three agents (docs/agents.md "Agent hosts"): the same samples.
TEST(AgentLockstep, OneHostOfAllAgentsReproducesTheInProcessSim) {
  ExpectLockstep(59, "lockstep_host", "missions/paper_mission2.json", [](Swarm& swarm, const core::Mission& m) {
    swarm.StartHost(m.AgentIds(), {"--mode", "lockstep"});
  });
}

TEST(AgentLockstep, FormationEventReproducesTheInProcessSim) {
  ExpectLockstep(58, "lockstep_formation_change", "missions/formation_change.json");
}

// Six followers swap through the leader with the safety filter on (docs/MATH.md §11): each
// frame waits for every agent's sample of the frame before, its own host's and the other's
// batch, as swarm_sim's neighbours see them. The simulator's filter must have engaged in every
// agent, so the identical samples show the DDS agents' filter acted the same.
/// Flies `mission` (avoidance on) in lockstep in two hosts split at agent `split`, after
/// checking that swarm_sim's filter engages in at least `engaged` agents and keeps them apart.
void ExpectLockstepAvoidance(int domain, const std::string& dir, const std::string& mission, int split, int engaged) {
  const core::Mission m = core::ParseMissionText(ReadText(Src(mission)));
  ASSERT_TRUE(m.safety.avoidance.enabled);
  sim::SimOptions o;
  o.delivery.publish_period_s = 0.01;
  o.delivery.latency_s = 0.01;
  o.record = false;
  const sim::SimResult ref = sim::Simulation(m, o).Run();
  int active = 0;
  for (const core::AgentMetrics& a : ref.metrics.agents) {
    ASSERT_TRUE(a.safety_filter.has_value());
    if (a.safety_filter->active_s > 0.0) ++active;
  }
  EXPECT_GE(active, engaged) << "agents whose filter engaged in swarm_sim";
  ASSERT_TRUE(ref.metrics.separation.has_value());
  EXPECT_GE(ref.metrics.separation->min_m, m.safety.min_separation_m);
  ExpectLockstep(domain, dir, mission, [split](Swarm& swarm, const core::Mission& mm) {
    std::vector<int> a, b;
    for (int id : mm.AgentIds()) (id < split ? a : b).push_back(id);
    swarm.StartHost(a, {"--mode", "lockstep"});
    swarm.StartHost(b, {"--mode", "lockstep"});
  });
}

TEST(AgentLockstep, CrossingSwapWithAvoidanceReproducesTheInProcessSim) {
  ExpectLockstepAvoidance(76, "lockstep_avoidance", "missions/crossing_swap.json", 4, 7);
}

TEST(AgentLockstep, TwentyAgentPermutationWithAvoidanceReproducesTheInProcessSim) {
  ExpectLockstepAvoidance(77, "lockstep_permutation", "missions/permutation_20.json", 11, 10);
}

}  // namespace
}  // namespace swarm::test
