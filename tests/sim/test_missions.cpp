// The targets of the core issue, measured on the paper's missions (MATH.md §8-9) with the
// defaults: NTST, sat switching, tuned gains, drag wind, ideal bus. The bounds are the
// issue's acceptance numbers, not fitted to this implementation.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "../core/mission_files.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/sim/experiments.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

core::Mission Load(const std::string& name) { return core::test_files::LoadMission(name); }

SimResult Fly(const core::Mission& m, SimOptions opt = {}) {
  opt.record = false;
  return Simulation(m, opt).Run();
}

struct Bounds {
  const char* file;
  double rms_m, max_m, settle_s;
};

class PaperMission : public ::testing::TestWithParam<Bounds> {};

TEST_P(PaperMission, MeetsTheFormationTargets) {
  const Bounds b = GetParam();
  const SimResult r = Fly(Load(b.file));
  ASSERT_GE(r.metrics.agents.size(), 3u);
  for (const auto& a : r.metrics.agents) {
    if (a.role == core::AgentRole::kLeader) {
      EXPECT_LE(a.rms_m, 0.010) << "leader tracking RMS";
      continue;
    }
    EXPECT_LE(a.rms_m, b.rms_m) << "follower " << a.id;
    EXPECT_LE(a.max_m, b.max_m) << "follower " << a.id;
    EXPECT_LE(a.settling_time_s, b.settle_s) << "follower " << a.id;
    EXPECT_EQ(a.rotor_saturation_after_1s_fraction, 0.0) << "follower " << a.id;
  }
}

INSTANTIATE_TEST_SUITE_P(Table8, PaperMission,
                         ::testing::Values(Bounds{"paper_mission1.json", 0.010, 0.020, 6.5},
                                           Bounds{"paper_mission2.json", 0.008, 0.020, 5.5},
                                           Bounds{"paper_mission3.json", 0.008, 0.020, 5.5}),
                         [](const auto& tp) { return std::string(tp.param.file).substr(0, 14); });

TEST(PaperMission, SlotFormulationIsAnEquivalentCrossCheck) {
  // MATH.md §7: 'slot' is run as a cross-check of 'ismc'; both meet mission 1's bounds.
  core::Mission m = Load("paper_mission1.json");
  m.formation_law = core::FormationLawType::kSlot;
  const SimResult r = Fly(m);
  for (const auto& a : r.metrics.agents) {
    if (a.role == core::AgentRole::kFollower) {
      EXPECT_LE(a.rms_m, 0.010);
      EXPECT_LE(a.settling_time_s, 6.5);
    }
  }
}

TEST(PaperMission, HalvingTheStepChangesResultsByFarLessThanAMillimetre) {
  // MATH.md §5 numerics: h = 0.5 ms with a 2 kHz controller against h = 1 ms.
  const core::Mission m = Load("paper_mission2.json");
  SimOptions fine;
  fine.agent.dt_s = 0.0005;
  fine.delivery.publish_period_s = 0.0005;
  const SimResult a = Fly(m), b = Fly(m, fine);
  for (std::size_t i = 0; i < a.metrics.agents.size(); ++i) {
    EXPECT_LT(std::abs(a.metrics.agents[i].rms_m - b.metrics.agents[i].rms_m), 2e-4) << i;
  }
}

TEST(PaperMission, CoarserBusStillHoldsTheFormation) {
  // 100 Hz publish period with one-sample latency (the DDS lockstep model): the leader is
  // extrapolated by the sample's age; formation RMS stays within 2x the ideal and <= 20 mm.
  const core::Mission m = Load("paper_mission1.json");
  SimOptions coarse;
  coarse.delivery.publish_period_s = 0.01;
  coarse.delivery.latency_s = 0.01;
  const SimResult ideal = Fly(m), r = Fly(m, coarse);
  for (std::size_t i = 1; i < r.metrics.agents.size(); ++i) {
    EXPECT_LE(r.metrics.agents[i].rms_m, std::max(2.0 * ideal.metrics.agents[i].rms_m, 1e-3));
    EXPECT_LE(r.metrics.agents[i].rms_m, 0.020);
  }
}

TEST(Robustness, ParameterUncertaintyAndGustsKeepTheFormation) {
  // Not an issue target: measured margins (docs/controllers.md "Robustness"). 10 % mass and
  // inertia error (controllers keep the nominal model): followers measured 10.7 and 15.0 mm;
  // 0.3 m/s gusts: 8.6 and 8.4 mm. Bounds are twice the measured values.
  core::Mission m = Load("paper_mission1.json");
  m.uncertainty = {0.1, 0.1, 5};
  SimResult r = Fly(m);
  for (const auto& a : r.metrics.agents) {
    if (a.role == core::AgentRole::kFollower) {
      EXPECT_LE(a.rms_m, 0.030) << a.id;
    }
  }
  m = Load("paper_mission1.json");
  m.wind.gust_stddev_m_s = 0.3;
  m.wind.gust_seed = 3;
  r = Fly(m);
  for (const auto& a : r.metrics.agents) {
    if (a.role == core::AgentRole::kFollower) {
      EXPECT_LE(a.rms_m, 0.018) << a.id;
    }
  }
}

TEST(LeaderLoss, PromoteReformsOnTheNextFollower) {
  // Kill the leader at 12 s; with 'promote' the first slot's follower takes over the path and
  // the other re-slots on it: its error against the new leader is back under 5 cm within 10 s.
  core::Mission m = Load("paper_mission2.json");
  m.on_leader_loss = core::LeaderLossPolicy::kPromote;
  m.duration_s = 30.0;
  SimOptions opt;
  opt.kills.push_back({m.leader_id, 12.0});
  opt.record = true;
  const SimResult r = Simulation(m, opt).Run();
  const int promoted = m.slots.at(0).id, other = m.slots.at(1).id;
  double worst_after = 0.0;
  bool saw_promoted_leader = false;
  for (const auto& rec : r.recording.records) {
    if (rec.s.agent_id == promoted && rec.s.role == core::AgentRole::kLeader) saw_promoted_leader = true;
    if (rec.s.agent_id == other && rec.s.t_s >= 22.0) {
      EXPECT_EQ(rec.s.leader_id, promoted);
      worst_after = std::max(worst_after, rec.true_error_m.norm());
    }
  }
  EXPECT_TRUE(saw_promoted_leader);
  EXPECT_LT(worst_after, 0.05);
}

TEST(LeaderLoss, HoverAndLandDoWhatTheySay) {
  for (auto policy : {core::LeaderLossPolicy::kHover, core::LeaderLossPolicy::kLand}) {
    core::Mission m = Load("paper_mission1.json");
    m.on_leader_loss = policy;
    SimOptions opt;
    opt.kills.push_back({m.leader_id, 10.0});
    opt.record = true;
    const SimResult r = Simulation(m, opt).Run();
    // Followers detect the loss within the timeout and stop following.
    core::Vec3 p_at_loss = core::Vec3::Zero();
    for (const auto& rec : r.recording.records) {
      if (rec.s.agent_id != m.slots[0].id) continue;
      if (std::abs(rec.s.t_s - 10.2) < 1e-9) p_at_loss = rec.s.p_W;
      if (rec.s.t_s > 10.0 + 0.1 + 0.011) {
        EXPECT_NE(rec.s.status, core::AgentStatus::kFlying) << rec.s.t_s;
      }
    }
    core::Vec3 p_end = core::Vec3::Zero();
    for (auto it = r.recording.records.rbegin(); it != r.recording.records.rend(); ++it) {
      if (it->s.agent_id == m.slots[0].id) {
        p_end = it->s.p_W;
        EXPECT_EQ(it->s.status,
                  policy == core::LeaderLossPolicy::kHover ? core::AgentStatus::kHovering : core::AgentStatus::kLanded);
        break;
      }
    }
    if (policy == core::LeaderLossPolicy::kHover) {
      EXPECT_LT((p_end - p_at_loss).norm(), 0.5);  // stops within the braking distance
    } else {
      EXPECT_LT(p_end.z(), 0.05);
    }
  }
}

TEST(Compare, SignChattersAndTheBoundaryLayerRemovesIt) {
  // The paper's claim, where it holds: SMC with sign switching chatters (u2 total variation
  // over 100 N/s); the boundary layer removes it (over 100 times less) at lower error.
  const auto rows = RunCompare(core::GainSet::kTuned);
  const ExperimentRow* sign = nullptr;
  const ExperimentRow* sat = nullptr;
  for (const auto& r : rows) {
    if (r.controller.type != core::ControllerType::kSmc) continue;
    if (r.controller.switching == core::Switching::kSign) sign = &r;
    if (r.controller.switching == core::Switching::kSat) sat = &r;
  }
  ASSERT_TRUE(sign && sat);
  EXPECT_GT(sign->metrics.control_tv_per_s[1], 100.0);
  EXPECT_GT(sign->metrics.control_tv_per_s[1], 100.0 * sat->metrics.control_tv_per_s[1]);
  EXPECT_LT(sat->metrics.rms_m, sign->metrics.rms_m);
  // The default controller tracks the spiral within 10 mm.
  for (const auto& r : rows) {
    if (r.controller.type == core::ControllerType::kNtst && r.controller.switching == core::Switching::kSat) {
      EXPECT_LE(r.metrics.rms_m, 0.010);
    }
  }
}

TEST(Compare, PaperGainsFailForNtsmAndStPositionLoops) {
  // MATH.md §6: Table 6's NTSM and Table 7's ST position gains exceed the vehicle's authority.
  const auto rows = RunCompare(core::GainSet::kPaper);
  for (const auto& r : rows) {
    if (r.controller.switching != core::Switching::kSat) continue;
    if (r.controller.type == core::ControllerType::kNtsm || r.controller.type == core::ControllerType::kSt) {
      EXPECT_GT(r.metrics.rms_m, 0.5) << core::ToString(r.controller.type);
      EXPECT_GT(r.metrics.rotor_saturation_fraction, 0.5) << core::ToString(r.controller.type);
    }
  }
}

}  // namespace
}  // namespace swarm::sim
