// Collision avoidance over DDS (docs/agents.md "Neighbours", docs/MATH.md §11): real agent
// processes exchange their states on swarm/host_states and keep apart in a crossing swap that
// the mission parser refuses without avoidance. Domain 75.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "agent_harness.hpp"

namespace swarm::test {
namespace {

// A host of the leader and follower 1, and follower 2 standalone: the two followers swap
// sides through the hovering leader ("assign": "ids"), so agent 2 learns of both others over
// DDS and agent 1 of agent 0 directly and of agent 2 over DDS. From the records (every
// published sample, 100 Hz): no pair closer than min_separation_m, both followers in their
// new slots at the end, and every agent's filter engaged.
TEST(AgentAvoidance, TwoProcessesSwapThroughTheLeader) {
  const int domain = 75;
  Swarm swarm(domain, TestDir("avoidance_swap"));
  Watcher watch(domain);
  auto slot = [](int id, double x) { return nlohmann::json{{"id", id}, {"offset_m", {x, 0}}, {"start_m", {x, 0, 2}}}; };
  const nlohmann::json d = {
      {"version", 1},
      {"name", "avoidance-swap"},
      {"duration_s", 16},
      {"steady_from_s", 14},
      {"leader", {{"id", 0}, {"start_m", {0, 0, 2}}}},
      {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 2}}}},
      {"formation", {{"law", "ismc"}, {"frame", "world"}, {"slots", {slot(1, 2), slot(2, -2)}}}},
      {"events",
       {{{"at_s", 3},
         {"formation", {{"slots", {{{"id", 1}, {"offset_m", {-2, 0}}}, {{"id", 2}, {"offset_m", {2, 0}}}}}}},
         {"transition_s", 6},
         {"assign", "ids"}}}},
      {"safety", {{"min_separation_m", 0.5}, {"avoidance", {{"enabled", true}}}}}};
  const std::string file = swarm.dir() + "/mission.json";
  std::ofstream(file) << d.dump(2);
  const core::Mission m = core::ParseMissionText(ReadText(file));
  swarm.StartHost({0, 1});
  swarm.StartAgent(2);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30)) << "agents did not announce";
  const auto mid = swarm.StartMission(file, 2);
  ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2}, m.duration_s + 0.3, m.duration_s + 40, mid))
      << "mission did not run to its end";
  EXPECT_GE(swarm.StopAll(5.0), 0.0) << "a process had to be killed";
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0) << "process of agent " << id;

  // Closest approach of every pair: each sample of one agent against the other's nearest
  // sample in time (the leader publishes half a period before its followers), moved to the
  // same instant at its velocity.
  std::map<int, std::vector<agent::RecordRow>> rows;
  for (int id : {0, 1, 2}) {
    rows[id] = MissionRows(swarm.Record(id), mid);
    ASSERT_GT(rows[id].size(), 1400U) << "agent " << id;
  }
  double closest = INFINITY;
  int pairs_seen = 0;
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      const auto& B = rows[b];
      std::size_t j = 0;
      for (const auto& r : rows[a]) {
        while (j + 1 < B.size() && std::abs(B[j + 1].s.t_s - r.s.t_s) <= std::abs(B[j].s.t_s - r.s.t_s)) ++j;
        const double dt = r.s.t_s - B[j].s.t_s;
        if (std::abs(dt) > 0.006) continue;
        ++pairs_seen;
        closest = std::min(closest, (r.s.p_W - (B[j].s.p_W + B[j].s.v_W * dt)).norm());
      }
    }
  }
  std::printf("closest approach over DDS: %.3f m over %d paired samples\n", closest, pairs_seen);
  EXPECT_GT(pairs_seen, 4000);
  EXPECT_GE(closest, m.safety.min_separation_m);

  const auto L = agent::ReadRecord(swarm.Record(0));
  for (const core::SlotSpec& s : m.events.at(0).slots) {
    const auto e =
        FormationErrors(agent::ReadRecord(swarm.Record(s.id)), L, s.offset_m, s.dz_m, m.duration_s - 1.0, m.duration_s);
    ASSERT_GT(e.size(), 50U) << "agent " << s.id;
    std::printf("agent %d in its new slot: end error max %.1f mm\n", s.id, MaxOf(e) * 1e3);
    EXPECT_LT(MaxOf(e), 0.05) << "agent " << s.id << " did not reach its new slot (deadlock?)";
  }
  for (int id : {0, 1, 2}) {
    const auto st = ReadJson(swarm.Stats(id));
    const auto& sf = st["safety"];
    std::printf("agent %d: filter active %llu steps, %u episodes, closest neighbour %.3f m, %u infeasible steps\n", id,
                sf["active_steps"].get<unsigned long long>(), sf["episodes"].get<unsigned>(),
                sf["closest_m"].is_number() ? sf["closest_m"].get<double>() : -1.0,
                sf["infeasible_steps"].get<unsigned>());
    EXPECT_GT(sf["active_steps"].get<std::uint64_t>(), 0U) << "agent " << id << "'s filter never engaged";
    EXPECT_TRUE(sf["closest_m"].is_number()) << "agent " << id << " saw no neighbour";
  }
}

}  // namespace
}  // namespace swarm::test
