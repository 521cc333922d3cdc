// The server's view of the agents' safety filters (docs/server.md "Avoidance"): episodes cut
// from the samples' safety_active, each neighbour and the fence named once per episode, a
// short let-go kept in one episode, and the episodes still open when the mission ends.
#include <gtest/gtest.h>

#include <vector>

#include "swarm/server/avoidance_watch.hpp"

namespace swarm::server {
namespace {

core::AgentSample Sample(int id, double t, bool active, int with = -1, bool fence = false) {
  core::AgentSample s;
  s.agent_id = static_cast<std::uint16_t>(id);
  s.t_s = t;
  s.safety_active = active;
  s.safety_neighbor_id = with;
  s.geofence_limited = fence;
  return s;
}

TEST(AvoidanceWatch, OneEpisodeNamesEachNeighbourOnceAndEndsAfterTheHold) {
  AvoidanceWatch w;
  std::vector<AvoidanceEvent> ev;
  w.Add(Sample(3, 1.00, false));
  w.Add(Sample(3, 1.01, true, 5));
  w.Add(Sample(3, 1.02, true, 5));
  w.Add(Sample(3, 1.03, true, 7));
  w.Add(Sample(3, 1.04, false));  // lets go for less than the hold: the same episode
  w.Add(Sample(3, 1.05, true, 5));
  EXPECT_EQ(w.engaged(), 1);
  for (int k = 0; k < 30; ++k) w.Add(Sample(3, 1.06 + 0.01 * k, false));
  w.TakeEvents(ev);
  ASSERT_EQ(ev.size(), 3U);
  EXPECT_EQ(ev[0].with, 5);
  EXPECT_TRUE(ev[0].starts);
  EXPECT_DOUBLE_EQ(ev[0].t_s, 1.01);
  EXPECT_EQ(ev[1].with, 7);
  EXPECT_FALSE(ev[1].starts);
  EXPECT_TRUE(ev[2].released);
  EXPECT_NEAR(ev[2].t_s, 1.06, 1e-12) << "released at its first inactive sample";
  EXPECT_NEAR(ev[2].active_s, 0.05, 1e-12);
  EXPECT_EQ(w.engaged(), 0);
  EXPECT_EQ(w.episodes(), 1U);
}

TEST(AvoidanceWatch, TheFenceIsNamedOnceAndOpenEpisodesEndWithTheMission) {
  AvoidanceWatch w;
  std::vector<AvoidanceEvent> ev;
  w.Add(Sample(1, 2.0, true, -1, true));
  w.Add(Sample(1, 2.01, true, -1, true));
  w.Add(Sample(2, 2.0, true));  // active, nobody named: the episode is still told
  EXPECT_EQ(w.geofence_limited(), 1);
  EXPECT_EQ(w.engaged(), 2);
  w.Finish();
  w.TakeEvents(ev);
  ASSERT_EQ(ev.size(), 4U);
  EXPECT_TRUE(ev[0].fence);
  EXPECT_EQ(ev[0].with, -1);
  EXPECT_EQ(ev[1].agent, 2);
  EXPECT_TRUE(ev[1].starts);
  EXPECT_FALSE(ev[1].fence);
  EXPECT_TRUE(ev[2].released);
  EXPECT_EQ(ev[2].agent, 1);
  EXPECT_DOUBLE_EQ(ev[2].t_s, 2.01);
  EXPECT_TRUE(ev[3].released);
  EXPECT_EQ(w.episodes(), 2U);
  EXPECT_EQ(w.engaged(), 0);
}

}  // namespace
}  // namespace swarm::server
