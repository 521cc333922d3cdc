// Agent hosts (docs/agents.md "Agent hosts"): one swarm_agent process flying several agents
// interoperates with standalone agents both ways, and a killed host loses all of its agents
// at once, the survivors' promotion skipping every one of them; a host started after its
// mission began joins it late, every agent in its slot. Domains 57, 60, 68, 72 and 73.
#include <gtest/gtest.h>
#include <signal.h>

#include "agent_harness.hpp"

namespace swarm::test {
namespace {

/// Flies paper mission 1 (leader 0, followers 1 and 2) with the given agents hosted together
/// in one process and the others standalone; every follower must hold its slot.
void FlyMixed(int domain, const std::string& name, const std::vector<int>& hosted) {
  Swarm swarm(domain, TestDir(name));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission1.json");
  const core::Mission m = core::ParseMissionText(ReadText(file));
  const int host_pid = swarm.StartHost(hosted).pid();
  for (int id : m.AgentIds()) {
    if (std::find(hosted.begin(), hosted.end(), id) == hosted.end()) swarm.StartAgent(id);
  }
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30)) << "agents did not announce";
  // On the wire the hosted agents are agents like the others, announced by one process.
  for (int id : hosted) EXPECT_EQ(watch.Agents().at(id).pid, host_pid) << "agent " << id;
  const auto mid = swarm.StartMission(file, 2);
  ASSERT_TRUE(watch.WaitMissionTime(m.AgentIds(), m.duration_s + 0.3, m.duration_s + 40, mid))
      << "mission did not run to its end";
  EXPECT_GE(swarm.StopAll(5.0), 0.0) << "a process had to be killed";
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0) << "process of agent " << id;

  const auto L = agent::ReadRecord(swarm.Record(m.leader_id));
  for (const auto& slot : m.slots) {
    const auto e = FormationErrors(agent::ReadRecord(swarm.Record(slot.id)), L, slot.offset_m, slot.dz_m,
                                   m.steady_from_s, m.duration_s);
    ASSERT_GT(e.size(), 1000U) << "agent " << slot.id;
    const auto st = ReadJson(swarm.Stats(slot.id));
    std::printf("agent %d (%s): steady RMS %.2f mm, max %.2f mm, deadline misses %llu, host loop max %.2f ms\n",
                slot.id, st["host_agents"].get<int>() > 1 ? "hosted" : "standalone", Rms(e) * 1e3, MaxOf(e) * 1e3,
                st["deadline_misses"].get<unsigned long long>(), st["host_loop_work_max_ms"].get<double>());
    EXPECT_LE(Rms(e), 0.020) << "agent " << slot.id;
    for (const auto& ev : st["leader_loss_events"]) {
      EXPECT_GT(ev["t_s"].get<double>(), m.duration_s) << "agent " << slot.id << " lost its leader in flight";
    }
  }
  for (int id : hosted) {
    const auto st = ReadJson(swarm.Stats(id));
    EXPECT_EQ(st["host_agents"].get<std::size_t>(), hosted.size()) << "agent " << id;
    EXPECT_GT(st["state_writes"].get<std::uint64_t>(), 2500U) << "agent " << id << " published its own state";
  }
}

TEST(AgentHosts, HostedLeaderAndFollowerWithAStandaloneFollower) { FlyMixed(57, "hosts_leader", {0, 1}); }

TEST(AgentHosts, StandaloneLeaderWithHostedFollowers) { FlyMixed(68, "hosts_followers", {1, 2}); }

TEST(AgentHosts, EveryAgentOfAHostOfMoreThanTenAnnouncesItself) {
  // One announce writer with an instance per agent: Fast DDS's default resource limits would
  // keep only 10 instances.
  const int domain = 72;
  Swarm swarm(domain, TestDir("hosts_twelve"));
  Watcher watch(domain);
  std::vector<int> ids;
  for (int id = 100; id < 112; ++id) ids.push_back(id);
  const int pid = swarm.StartHost(ids).pid();
  EXPECT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 12; }, 30))
      << watch.Agents().size() << " of 12 agents announced";
  for (const auto& [id, h] : watch.Agents()) EXPECT_EQ(h.pid, pid) << "agent " << id;
  swarm.StopAll(5.0);
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0);
}

TEST(AgentHosts, AKilledHostLosesAllItsAgentsAndPromotionSkipsThem) {
  // Paper mission 3 (leader 0, followers 1-4), promote on leader loss. Agents 0 and 1 share a
  // host, which is killed at t = 8 s: 2 is the first survivor in promotion order.
  const int domain = 69;
  Swarm swarm(domain, TestDir("hosts_kill"));
  Watcher watch(domain);
  const std::string file = MissionVariant("missions/paper_mission3.json", swarm.dir(), "mission.json",
                                          {{"on_leader_loss", "\"promote\""}, {"duration_s", "20"}});
  const core::Mission m = core::ParseMissionText(ReadText(file));
  ASSERT_EQ(m.leader_id, 0);
  Proc& host = swarm.StartHost({0, 1});
  for (int id : {2, 3, 4}) swarm.StartAgent(id);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 5; }, 30)) << "agents did not announce";
  const auto mid = swarm.StartMission(file, 2);
  ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2, 3, 4}, 8.0, 30, mid));
  host.Signal(SIGKILL);
  ASSERT_GE(host.Wait(5.0), 0);
  EXPECT_TRUE(watch.WaitFor(
      [](const auto& a) {
        return a.at(2).role == core::AgentRole::kLeader && a.at(3).leader_id == 2 && a.at(4).leader_id == 2;
      },
      10))
      << "the survivors did not promote agent 2";
  ASSERT_TRUE(watch.WaitMissionTime({2, 3, 4}, m.duration_s + 0.3, 30, mid)) << "the survivors did not finish";
  swarm.StopAll(5.0);
  const auto R2 = agent::ReadRecord(swarm.Record(2));
  const core::SlotSpec* s2 = m.SlotOf(2);
  for (int id : {3, 4}) {
    const auto st = ReadJson(swarm.Stats(id));
    EXPECT_EQ(st["leader_id"], 2) << "agent " << id;
    const core::SlotSpec* s = m.SlotOf(id);
    const auto end = FormationErrors(agent::ReadRecord(swarm.Record(id)), R2, s->offset_m - s2->offset_m,
                                     s->dz_m - s2->dz_m, m.duration_s - 4.0, m.duration_s);
    ASSERT_GT(end.size(), 200U) << "agent " << id;
    std::printf("agent %d behind the promoted agent 2: end error max %.1f mm\n", id, MaxOf(end) * 1e3);
    EXPECT_LT(MaxOf(end), 0.05) << "agent " << id << " not in its slot behind agent 2";
    // Agent 1 went with the leader: if 2 had promoted 1 (or waited on it), 3 and 4 would show it.
    for (const auto& ev : st["leader_loss_events"]) {
      if (ev["t_s"].get<double>() < m.duration_s) {
        EXPECT_EQ(ev["new_leader"], 2) << ev.dump();
      }
    }
  }
  EXPECT_EQ(ReadJson(swarm.Stats(2))["role"], "leader");
}

TEST(AgentHosts, AHostStartedLateJoinsTheMissionWithAllItsAgents) {
  // Paper mission 3: the leader and follower 1 fly from the start; a host of followers 2-4 is
  // started at t = 5 s, gets the mission from the transient-local topic, and every one of its
  // agents flies from where it joined into its slot.
  const int domain = 73;
  Swarm swarm(domain, TestDir("hosts_late"));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission3.json");
  const core::Mission m = core::ParseMissionText(ReadText(file));
  swarm.StartAgent(0);
  swarm.StartAgent(1);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 2; }, 30));
  const auto mid = swarm.StartMission(file, 1);
  ASSERT_TRUE(watch.WaitMissionTime({0, 1}, 5.0, 40, mid));
  const int host_pid = swarm.StartHost({2, 3, 4}).pid();
  ASSERT_TRUE(watch.WaitFor(
      [&](const auto& a) {
        for (int id : {2, 3, 4}) {
          if (!a.count(id) || a.at(id).pid != host_pid || a.at(id).mission_id != mid) return false;
        }
        return true;
      },
      30))
      << "the late host's agents did not get the mission (transient-local)";
  ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2, 3, 4}, m.duration_s + 0.3, 60, mid)) << "mission did not run to its end";
  swarm.StopAll(5.0);
  const auto L = agent::ReadRecord(swarm.Record(0));
  for (int id : {2, 3, 4}) {
    const auto F = MissionRows(swarm.Record(id), mid);
    ASSERT_FALSE(F.empty()) << "agent " << id;
    EXPECT_GE(F.front().s.t_s, 4.9) << "agent " << id << " flew from mission time 0?";
    const core::SlotSpec* slot = m.SlotOf(id);
    const auto end = FormationErrors(F, L, slot->offset_m, slot->dz_m, m.duration_s - 5.0, m.duration_s);
    ASSERT_GT(end.size(), 100U) << "agent " << id;
    std::printf("late hosted agent %d: first sample t = %.2f s, end error max %.1f mm\n", id, F.front().s.t_s,
                MaxOf(end) * 1e3);
    EXPECT_LT(MaxOf(end), 0.05) << "agent " << id << " did not converge to its slot";
    for (const auto& ev : ReadJson(swarm.Stats(id))["leader_loss_events"]) {
      EXPECT_GT(ev["t_s"].get<double>(), m.duration_s) << "agent " << id << " lost its leader in flight";
    }
  }
}

}  // namespace
}  // namespace swarm::test
