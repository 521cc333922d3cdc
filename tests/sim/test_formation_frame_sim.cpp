// The formation frame in closed loop (MATH.md §7 "The formation frame"): on the paper's spiral
// with followers 2 m to 20 m behind the leader, the steady formation error grows with the
// distance in the leader's frame (its yaw error rotates the formation) and does not in the
// "reference" and "world" frames. Ratios within one run, not absolute figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "swarm/core/mission.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

// missions/spiral_grid_20m.json, its middle column only (straight behind the leader).
core::Mission GridColumn(core::FormationFrame frame) {
  std::ifstream in(std::string(SWARM_SOURCE_DIR) + "/missions/spiral_grid_20m.json");
  std::stringstream ss;
  ss << in.rdbuf();
  core::Mission m = core::ParseMissionText(ss.str());
  std::erase_if(m.slots, [](const core::SlotSpec& s) { return s.offset_m.y() != 0.0; });
  m.formation_frame = frame;
  return m;
}

// Steady RMS formation error by distance from the leader [m].
std::map<double, double> RmsByDistance(core::FormationFrame frame) {
  const core::Mission m = GridColumn(frame);
  SimOptions opt;
  opt.record = false;
  const SimResult r = Simulation(m, opt).Run();
  std::map<double, double> out;
  for (const auto& a : r.metrics.agents) {
    if (const core::SlotSpec* s = m.SlotOf(a.id)) out[s->offset_m.norm()] = a.rms_m;
  }
  return out;
}

TEST(FormationFrameClosedLoop, FarFollowersNoLongerPayForTheLeadersYawError) {
  const auto leader = RmsByDistance(core::FormationFrame::kLeader);
  ASSERT_EQ(leader.size(), 6u);
  ASSERT_EQ(leader.begin()->first, 2.0);
  ASSERT_EQ(leader.rbegin()->first, 20.0);
  // The paper's frame: the error grows with the distance, row by row.
  double prev = 0.0;
  for (const auto& [d, rms] : leader) {
    EXPECT_GT(rms, prev) << "leader frame, " << d << " m";
    prev = rms;
  }
  const double near_L = leader.at(2.0), far_L = leader.at(20.0);
  EXPECT_GT(far_L / near_L, 3.0) << near_L << " m at 2 m, " << far_L << " m at 20 m";

  for (const core::FormationFrame f : {core::FormationFrame::kReference, core::FormationFrame::kWorld}) {
    SCOPED_TRACE(std::string(core::ToString(f)));
    const auto other = RmsByDistance(f);
    ASSERT_EQ(other.size(), leader.size());
    const auto [lo, hi] = std::minmax_element(other.begin(), other.end(),
                                              [](const auto& a, const auto& b) { return a.second < b.second; });
    EXPECT_LT(hi->second / lo->second, 1.1) << "spread over 2-20 m: " << lo->second << " to " << hi->second << " m";
    EXPECT_LT(other.at(20.0), 0.5 * far_L);  // the far follower gains most
    EXPECT_LE(other.at(2.0), near_L);        // and the near one loses nothing
  }
}

}  // namespace
}  // namespace swarm::sim
