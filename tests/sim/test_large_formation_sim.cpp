// A formation of 200 in closed loop: missions/grid_200.json (the grid preset, 199 followers
// 1.5 m apart up to 21 m behind the leader, on the paper's spiral, frame "reference"). Every
// follower must meet paper mission 1's targets (tests/sim/test_missions.cpp, the core issue's
// acceptance numbers, not fitted here), and, the offsets being in the reference trajectory's
// frame, the error must not depend on where in the grid a follower flies. About 7 s.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

#include "swarm/core/mission.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

TEST(LargeFormationClosedLoop, TwoHundredInAGridMeetTheMission1Targets) {
  std::ifstream in(std::string(SWARM_SOURCE_DIR) + "/missions/grid_200.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const core::Mission m = core::ParseMissionText(ss.str());
  ASSERT_EQ(m.AgentIds().size(), 200u);
  SimOptions opt;
  opt.record = false;
  const SimResult r = Simulation(m, opt).Run();
  ASSERT_EQ(r.metrics.agents.size(), 200u);
  double lo = 1.0, hi = 0.0;
  for (const auto& a : r.metrics.agents) {
    if (a.role == core::AgentRole::kLeader) {
      EXPECT_LE(a.rms_m, 0.010) << "leader tracking RMS";
      continue;
    }
    EXPECT_LE(a.rms_m, 0.010) << "follower " << a.id;
    EXPECT_LE(a.max_m, 0.020) << "follower " << a.id;
    EXPECT_LE(a.settling_time_s, 6.5) << "follower " << a.id;
    EXPECT_EQ(a.rotor_saturation_after_1s_fraction, 0.0) << "follower " << a.id;
    lo = std::min(lo, a.rms_m);
    hi = std::max(hi, a.rms_m);
  }
  // 1 %: the followers differ only in their offsets, which the reference frame does not rotate.
  EXPECT_LT(hi / lo, 1.01) << lo << " m to " << hi << " m";
  RecordProperty("worst_follower_rms_m", std::to_string(hi));
}

}  // namespace
}  // namespace swarm::sim
