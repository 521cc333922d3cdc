// The safety filter in closed loop (docs/MATH.md §11; issue 29): crossings that the mission
// parser would refuse without avoidance, flown in swarm_sim with "safety.avoidance" on. In
// each: no pair closer than min_separation_m at any control step (SeparationMetrics runs on
// the true states every step), no deadlock (every agent within 5 cm of its final slot at the
// end), and the filter engaged. The geofence case: nobody more than 5 cm outside the fence,
// and every agent within 5 cm of its slot projected into the fence, flagged geofence_limited.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

using json = nlohmann::json;
using core::Vec3;

/// A leader hovering at (0, 0, 2) with `slots` (world frame), avoidance on.
json HoverMission(const json& slots, double duration_s) {
  return {{"version", 1},
          {"name", "avoidance"},
          {"duration_s", duration_s},
          {"steady_from_s", duration_s - 2.0},
          {"leader", {{"id", 0}, {"start_m", {0, 0, 2}}}},
          {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 2}}}},
          {"formation", {{"law", "ismc"}, {"frame", "world"}, {"slots", slots}}},
          {"safety", {{"min_separation_m", 0.5}, {"avoidance", {{"enabled", true}}}}}};
}

json Slot(int id, double x, double y, double dz = 0.0) {
  return {{"id", id}, {"offset_m", {x, y}}, {"dz_m", dz}, {"start_m", {x, y, 2.0 + dz}}};
}

struct Flight {
  SimResult r;
  double end_error_max_m = 0.0;  ///< the largest |true error| of any agent at the last record
  int end_error_id = -1;
};

/// Flies `m`; the end error is over the agents alive at the last record (a killed leader has
/// none there).
Flight Fly(const core::Mission& m, const SimOptions& opt = {}) {
  Flight f{Simulation(m, opt).Run()};
  const auto& recs = f.r.recording.records;
  std::size_t last = recs.size();
  while (last > 0 && recs[last - 1].s.t_s == recs.back().s.t_s) --last;
  for (std::size_t i = last; i < recs.size(); ++i) {
    const double e = recs[i].true_error_m.norm();
    if (e > f.end_error_max_m) {
      f.end_error_max_m = e;
      f.end_error_id = recs[i].s.agent_id;
    }
  }
  return f;
}

/// The common checks: separation kept at every step, every agent at its slot at the end, and
/// the filter engaged (by at least `engaged` agents). Steps where an agent could not meet all
/// its rows (a leader squeezed between two followers: it brakes, and its neighbours take the
/// whole constraint) are counted and printed.
void ExpectKeptApart(const Flight& f, const core::Mission& m, int engaged, const char* what) {
  ASSERT_TRUE(f.r.metrics.separation.has_value());
  const core::SeparationSummary& sep = *f.r.metrics.separation;
  std::printf("%s: closest approach %.3f m (agents %d, %d at t = %.2f s), end error max %.1f mm (agent %d)\n", what,
              sep.min_m, sep.id_a, sep.id_b, sep.t_s, 1e3 * f.end_error_max_m, f.end_error_id);
  EXPECT_GE(sep.min_m, m.safety.min_separation_m) << what;
  EXPECT_EQ(sep.time_below_min_s, 0.0) << what;
  EXPECT_LE(f.end_error_max_m, 0.05) << what << ": agent " << f.end_error_id << " did not reach its slot (deadlock?)";
  int active = 0;
  std::uint64_t infeasible = 0;
  double active_s = 0.0;
  for (const core::AgentMetrics& a : f.r.metrics.agents) {
    ASSERT_TRUE(a.safety_filter.has_value()) << a.id;
    const auto& sf = *a.safety_filter;
    if (sf.active_s > 0.0) ++active;
    active_s += sf.active_s;
    infeasible += sf.infeasible_steps;
    EXPECT_FALSE(sf.geofence_limited) << a.id;
  }
  std::printf("%s: %d of %zu agents engaged the filter, %.2f agent-s active, %llu infeasible steps\n", what, active,
              f.r.metrics.agents.size(), active_s, static_cast<unsigned long long>(infeasible));
  EXPECT_GE(active, engaged) << what;
}

// Two followers swap sides through the hovering leader's position ("assign": "ids"): refused
// without avoidance (the straight paths meet at the leader), flown with it.
TEST(AvoidanceSim, HeadOnSwapThroughTheLeader) {
  json d = HoverMission({Slot(1, 2, 0), Slot(2, -2, 0)}, 20.0);
  d["events"] =
      json::array({{{"at_s", 3},
                    {"formation", {{"slots", {{{"id", 1}, {"offset_m", {-2, 0}}}, {{"id", 2}, {"offset_m", {2, 0}}}}}}},
                    {"transition_s", 6},
                    {"assign", "ids"}}});
  json off = d;
  off["safety"]["avoidance"]["enabled"] = false;
  try {
    core::ParseMission(off);
    ADD_FAILURE() << "the swap without avoidance should be refused";
  } catch (const core::MissionError& e) {
    EXPECT_EQ(e.rule(), "transition_conflict") << e.what();
  }
  const core::Mission m = core::ParseMission(d);
  ASSERT_EQ(m.warnings.size(), 1U);
  EXPECT_EQ(m.warnings[0].code, "transition_conflict");
  EXPECT_EQ(m.warnings[0].path, "/events/0");
  const Flight f = Fly(m);
  ExpectKeptApart(f, m, 3, "head-on swap");
  std::uint32_t turns = 0;
  for (const auto& a : f.r.metrics.agents) turns += a.safety_filter->deadlock_turns;
  std::printf("head-on swap: %u steps with the tie-break turn\n", turns);
  EXPECT_GT(turns, 0U) << "a head-on conflict through the leader should need the tie-break";
}

// One follower above another swaps with it: the vertical pair keeps the downwash distance
// (MATH.md §11) on the way.
TEST(AvoidanceSim, StackedPairSwapsVertically) {
  json d = HoverMission({Slot(1, 2, 0, 0.0), Slot(2, 2, 0, 2.0)}, 20.0);
  d["events"] = json::array(
      {{{"at_s", 3},
        {"formation",
         {{"slots",
           {{{"id", 1}, {"offset_m", {2, 0}}, {"dz_m", 2.0}}, {{"id", 2}, {"offset_m", {2, 0}}, {"dz_m", 0.0}}}}}},
        {"transition_s", 6},
        {"assign", "ids"}}});
  const core::Mission m = core::ParseMission(d);
  ASSERT_EQ(m.warnings.size(), 1U);
  const Flight f = Fly(m);
  ExpectKeptApart(f, m, 2, "stacked swap");
  // The vertical pair's closest approach is measured in plain metres; in the filter's metric
  // (dz / E) it keeps the keep-out distance up to the sample age: check the plain bound holds
  // with room to spare.
  EXPECT_GE(f.r.metrics.separation->min_m, 0.6);
}

// Twenty followers on a grid take a random permutation of their slots in one event
// (missions/permutation_20.json: seed 29 of core::Rng, Fisher-Yates).
TEST(AvoidanceSim, TwentyAgentPermutation) {
  std::ifstream in(std::string(SWARM_SOURCE_DIR) + "/missions/permutation_20.json");
  ASSERT_TRUE(in) << "missions/permutation_20.json";
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const core::Mission m = core::ParseMissionText(text);
  ASSERT_EQ(m.AgentIds().size(), 21U);
  ASSERT_GE(m.warnings.size(), 1U);
  const Flight f = Fly(m);
  ExpectKeptApart(f, m, 10, "20-agent permutation");
}

// The leader's spiral leaves the geofence on the -x side and through its ceiling: every agent
// stops at the fence (no more than 5 cm beyond it), flagged, within 5 cm of its slot
// projected into the fence's inner box (the fence less its margin).
TEST(AvoidanceSim, GeofenceHoldsASpiralThatLeavesIt) {
  json d = {
      {"version", 1},
      {"name", "geofence"},
      {"duration_s", 22},
      {"steady_from_s", 20},
      {"leader", {{"id", 0}, {"start_m", {0, 3, 0.5}}}},
      {"trajectory",
       {{"type", "spiral"},
        {"center_m", {0, 0, 0.5}},
        {"radius_m", 3},
        {"angular_rate_rad_s", 0.5},
        {"climb_rate_m_s", 0.25}}},
      {"formation",
       {{"law", "ismc"},
        {"frame", "world"},
        {"slots",
         {{{"id", 1}, {"offset_m", {1.5, 1.5}}, {"start_m", {1.5, 4.5, 0.5}}},
          {{"id", 2}, {"offset_m", {1.5, -1.5}}, {"start_m", {1.5, 1.5, 0.5}}}}}}},
      {"safety", {{"min_separation_m", 0.5}, {"geofence", {{"min_m", {-2.5, -10, -1}}, {"max_m", {10, 10, 4}}}}}}};
  const core::Mission m = core::ParseMission(d);
  const Flight f = Fly(m);
  const Vec3 lo = m.safety.geofence.min_m, hi = m.safety.geofence.max_m;
  const double margin = core::Geofence{}.margin_m;
  double worst_out = 0.0;
  for (const TelemetryRecord& r : f.r.recording.records) {
    const Vec3 out = (lo - r.s.p_W).cwiseMax(r.s.p_W - hi).cwiseMax(Vec3::Zero());
    worst_out = std::max(worst_out, out.maxCoeff());
  }
  std::printf("geofence: furthest beyond the fence %.1f mm\n", 1e3 * worst_out);
  EXPECT_LE(worst_out, 0.05);
  // At the end: the leader's reference (3 sin 11, 3 cos 11, 6) is above the ceiling; each
  // agent holds its slot projected into the inner box.
  const auto& recs = f.r.recording.records;
  const std::size_t n = f.r.recording.agent_ids.size();
  const core::AgentSample* leader = nullptr;
  for (std::size_t i = recs.size() - n; i < recs.size(); ++i) {
    if (recs[i].s.agent_id == m.leader_id) leader = &recs[i].s;
  }
  ASSERT_NE(leader, nullptr);
  const Vec3 inner_lo = lo + Vec3::Constant(margin), inner_hi = hi - Vec3::Constant(margin);
  for (std::size_t i = recs.size() - n; i < recs.size(); ++i) {
    const core::AgentSample& s = recs[i].s;
    Vec3 slot = s.agent_id == m.leader_id ? leader->p_ref_W : leader->p_W;
    if (s.agent_id != m.leader_id) {
      const core::SlotSpec* sp = m.SlotOf(s.agent_id);
      ASSERT_NE(sp, nullptr);
      slot += Vec3(sp->offset_m.x(), sp->offset_m.y(), sp->dz_m);
    }
    const Vec3 target = slot.cwiseMax(inner_lo).cwiseMin(inner_hi);
    const double e = (s.p_W - target).norm();
    std::printf("geofence: agent %d ends %.1f mm from its slot projected into the fence, geofence_limited %d\n",
                s.agent_id, 1e3 * e, s.geofence_limited ? 1 : 0);
    EXPECT_LE(e, 0.05) << "agent " << s.agent_id;
    EXPECT_TRUE(s.geofence_limited) << "agent " << s.agent_id;
  }
  for (const core::AgentMetrics& a : f.r.metrics.agents) {
    ASSERT_TRUE(a.safety_filter.has_value());
    EXPECT_TRUE(a.safety_filter->geofence_limited) << a.id;
    EXPECT_GT(a.safety_filter->geofence_s, 0.0) << a.id;
    EXPECT_EQ(a.safety_filter->infeasible_steps, 0U) << a.id;
  }
}

// Four followers around the leader; agent 4 starts beyond agent 3, on the far side of the
// formation from its slot. It is killed once in its slot and restarted: the new process is on
// its start point again and flies back to its slot through agent 3 and the leader, and does
// so at the start of the mission too.
TEST(AvoidanceSim, RestartedFollowerRejoinsAcrossTheFormation) {
  json slots = {Slot(1, 2, 0), Slot(2, -2, 0), Slot(3, 0, 2), Slot(4, 0, -2)};
  slots[3]["start_m"] = {0.0, 4.0, 2.0};
  const core::Mission m = core::ParseMission(HoverMission(slots, 30.0));
  SimOptions opt;
  opt.kills.push_back({4, 10.0});
  opt.restarts.push_back({4, 12.0});
  const Flight f = Fly(m, opt);
  ExpectKeptApart(f, m, 2, "restarted follower");
  // It is back from 12 s on, on its start point, and crosses the formation's middle (y = 0)
  // again on its way to its slot.
  double y_min_after = 1e9, y_at_restart = -1e9;
  for (const TelemetryRecord& r : f.r.recording.records) {
    if (r.s.agent_id != 4) continue;
    if (std::abs(r.s.t_s - 12.0) < 1e-9) y_at_restart = r.s.p_W.y();
    if (r.s.t_s >= 12.0 && r.s.t_s <= 20.0) y_min_after = std::min(y_min_after, r.s.p_W.y());
  }
  EXPECT_NEAR(y_at_restart, 4.0, 0.01) << "the restarted agent starts at its mission start";
  EXPECT_LT(y_min_after, -1.9) << "it is back in its slot (y = -2) within 8 s of its restart";
}

// The leader is killed in the middle of a crossing swap of two pairs through its position;
// with 'promote' agent 1 takes over where it is, and the others re-slot on it while their
// crossing goes on (mine(t) - theirs(t)): the relative paths still cross.
TEST(AvoidanceSim, PromotionReslotsMidCrossing) {
  json d = HoverMission({Slot(1, 2, 0), Slot(2, -2, 0), Slot(3, 0, 2), Slot(4, 0, -2)}, 30.0);
  d["on_leader_loss"] = "promote";
  d["events"] = json::array({{{"at_s", 3},
                              {"formation",
                               {{"slots",
                                 {{{"id", 1}, {"offset_m", {-2, 0}}},
                                  {{"id", 2}, {"offset_m", {2, 0}}},
                                  {{"id", 3}, {"offset_m", {0, -2}}},
                                  {{"id", 4}, {"offset_m", {0, 2}}}}}}},
                              {"transition_s", 8},
                              {"assign", "ids"}}});
  const core::Mission m = core::ParseMission(d);
  ASSERT_GE(m.warnings.size(), 1U);
  SimOptions opt;
  opt.kills.push_back({m.leader_id, 5.0});
  const Flight f = Fly(m, opt);
  ASSERT_FALSE(f.r.leader_losses.empty());
  EXPECT_EQ(f.r.leader_losses.front().new_leader, 1) << "agent 1 is promoted";
  ExpectKeptApart(f, m, 3, "promotion mid-crossing");
}

// A start point outside the fence is refused, naming the agent's path.
TEST(AvoidanceSim, StartOutsideTheGeofenceIsRefused) {
  json d = HoverMission({Slot(1, 2, 0), Slot(2, -2, 0)}, 10.0);
  d["safety"]["geofence"] = {{"min_m", {-1.5, -5, 0}}, {"max_m", {5, 5, 5}}};
  try {
    core::ParseMission(d);
    ADD_FAILURE() << "agent 2 starts at x = -2, outside the fence";
  } catch (const core::MissionError& e) {
    EXPECT_EQ(e.rule(), "outside_geofence") << e.what();
    EXPECT_EQ(e.path(), "/formation/slots/1") << e.what();
    EXPECT_NE(std::string(e.what()).find("agent 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace swarm::sim
