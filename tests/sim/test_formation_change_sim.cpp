// Formation events in closed loop (MATH.md §7 "Formation changes"): missions/formation_change.json,
// the paper's S path with a line of four followers that becomes a ring of radius 3 m at
// t = 15 s over 5 s, followers assigned optimally. The bounds are the targets (issue 16):
// closest approach >= 0.5 m, every follower within 5 cm of its moving slot during the
// transition, steady formation RMS <= 10 mm over t >= 25 s.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "../core/mission_files.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

core::Mission Load(const std::string& name) { return core::test_files::LoadMission(name); }

struct Flight {
  SimResult r;
  double transition_max_m = 0.0;  ///< max over followers and t in [at, at + T] of |true error|
};

Flight Fly(const core::Mission& m, bool slot_rate_terms) {
  SimOptions opt;
  opt.log_period_s = opt.agent.dt_s;  // every control step
  opt.agent.slot_rate_terms = slot_rate_terms;
  Flight f{Simulation(m, opt).Run()};
  const core::FormationEvent& e = m.events.at(0);
  for (const TelemetryRecord& rec : f.r.recording.records) {
    if (rec.s.role != core::AgentRole::kFollower || rec.s.t_s < e.at_s || rec.s.t_s > e.at_s + e.transition_s) continue;
    f.transition_max_m = std::max(f.transition_max_m, rec.true_error_m.norm());
  }
  return f;
}

TEST(FormationChange, LineToRingMeetsTheTargets) {
  const core::Mission m = Load("formation_change.json");
  ASSERT_EQ(m.events.size(), 1u);
  const core::TransitionConflict plan =
      core::ClosestApproach(m.slots, m.events[0].slots, m.events[0].transition_s, m.leader_id);
  std::printf("planned closest approach %.4f m (agents %d, %d at t = %.3f s)\n", plan.distance_m, plan.id_a, plan.id_b,
              m.events[0].at_s + plan.t_s);
  const Flight f = Fly(m, true);
  ASSERT_TRUE(f.r.metrics.separation.has_value());
  const core::SeparationSummary& sep = *f.r.metrics.separation;
  std::printf("closest approach %.4f m (agents %d, %d at t = %.3f s), %.3f s below %.2f m\n", sep.min_m, sep.id_a,
              sep.id_b, sep.t_s, sep.time_below_min_s, sep.threshold_m);
  EXPECT_GE(sep.min_m, 0.5);
  EXPECT_EQ(sep.time_below_min_s, 0.0);
  std::printf("transition: max |error| %.2f mm over the followers\n", 1e3 * f.transition_max_m);
  EXPECT_LE(f.transition_max_m, 0.05);
  for (const core::AgentMetrics& a : f.r.metrics.agents) {
    ASSERT_TRUE(a.min_separation_m.has_value());
    EXPECT_GE(*a.min_separation_m, sep.min_m) << a.id;
    if (a.role != core::AgentRole::kFollower) continue;
    std::printf("follower %d: steady RMS %.2f mm, max %.2f mm\n", a.id, 1e3 * a.rms_m, 1e3 * a.max_m);
    EXPECT_LE(a.rms_m, 0.010) << a.id;
  }
}

// What the moving-slot terms of MATH.md §7 buy: without them the slot's rate and acceleration
// are not fed forward and the error during the transition is the lag of the feedback alone.
TEST(FormationChange, SlotRateTermsKeepTheTransitionErrorSmall) {
  const core::Mission m = Load("formation_change.json");
  const Flight with = Fly(m, true);
  const Flight without = Fly(m, false);
  std::printf("transition max |error|: %.2f mm with the slot-rate terms, %.2f mm without\n",
              1e3 * with.transition_max_m, 1e3 * without.transition_max_m);
  for (std::size_t i = 0; i < with.r.metrics.agents.size(); ++i) {
    const core::AgentMetrics& a = with.r.metrics.agents[i];
    const core::AgentMetrics& b = without.r.metrics.agents[i];
    if (a.role != core::AgentRole::kFollower) continue;
    std::printf("follower %d: steady RMS %.2f mm with, %.2f mm without; settling (5 cm) %.2f s with, %.2f s without\n",
                a.id, 1e3 * a.rms_m, 1e3 * b.rms_m, a.settling_time_s, b.settling_time_s);
  }
  const core::SeparationSummary& sw = *without.r.metrics.separation;
  std::printf("without: closest approach %.4f m (agents %d, %d at t = %.3f s), %.3f s below %.2f m\n", sw.min_m,
              sw.id_a, sw.id_b, sw.t_s, sw.time_below_min_s, sw.threshold_m);
  EXPECT_LT(with.transition_max_m, without.transition_max_m);
}

// A leader lost before the event: with 'promote' follower 1 takes over the path and the others
// fly mine(t) - theirs(t), so the event still re-forms the ring, now around where follower 1's
// ring slot is. Bound: the 5 cm settling band of MATH.md §9, 10 s after the transition.
TEST(FormationChange, EventsStillApplyAfterAPromotion) {
  core::Mission m = Load("formation_change.json");
  m.on_leader_loss = core::LeaderLossPolicy::kPromote;
  SimOptions opt;
  opt.kills.push_back({m.leader_id, 8.0});
  const SimResult r = Simulation(m, opt).Run();
  const int promoted = m.slots.at(0).id;
  const core::FormationEvent& e = m.events.at(0);
  auto ring = [&](int id) {
    for (const core::SlotSpec& s : e.slots) {
      if (s.id == id) return s.offset_m;
    }
    return core::Vec2(core::Vec2::Constant(1e9));
  };
  double worst = 0.0, worst_geometry = 0.0;
  core::Vec3 p_promoted = core::Vec3::Zero();
  for (const TelemetryRecord& rec : r.recording.records) {
    if (rec.s.t_s < 30.0) continue;
    if (rec.s.agent_id == promoted) {
      EXPECT_EQ(rec.s.role, core::AgentRole::kLeader);
      p_promoted = rec.s.p_W;  // records of one tick: leader first (agent_ids order)
      continue;
    }
    if (rec.s.agent_id == m.leader_id) continue;
    EXPECT_EQ(rec.s.leader_id, promoted);
    worst = std::max(worst, rec.true_error_m.norm());
    const double want = (ring(rec.s.agent_id) - ring(promoted)).norm();
    worst_geometry = std::max(worst_geometry, std::abs((rec.s.p_W - p_promoted).head<2>().norm() - want));
  }
  std::printf("after the promotion and the event: max |error| %.2f mm, max distance error to the new leader %.2f mm\n",
              1e3 * worst, 1e3 * worst_geometry);
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(worst_geometry, 0.05);
}

}  // namespace
}  // namespace swarm::sim
