// The server's formation metrics against the in-process simulator: fed the samples of a
// swarm_sim recording (what the agents would publish), FormationMetrics must find the same
// formation error against the actual leader for every follower sample, and metrics in the
// schema of metrics.json that agree with the simulator's.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "swarm/core/mission.hpp"
#include "swarm/server/formation_metrics.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::server {
namespace {

std::string ReadText(const std::string& rel) {
  std::ifstream in(std::string(SWARM_SOURCE_DIR) + "/" + rel);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

core::Mission Shortened(const std::string& file, double duration_s) {
  nlohmann::json j = nlohmann::json::parse(ReadText(file));
  j.erase("$schema");
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2.0;
  return core::ParseMissionText(j.dump());
}

const core::AgentMetrics& Of(const core::RunMetrics& m, int id) {
  for (const auto& a : m.agents) {
    if (a.id == id) return a;
  }
  throw std::runtime_error("no agent " + std::to_string(id));
}

TEST(FormationMetrics, MatchesTheSimulatorsTruthErrorSampleForSample) {
  const core::Mission mission = Shortened("missions/paper_mission1.json", 12.0);
  sim::Simulation simulation(mission, sim::SimOptions{});
  const sim::SimResult res = simulation.Run();
  FormationMetrics fm(mission);
  std::vector<ProcessedSample> out;
  std::size_t compared = 0;
  double worst = 0.0;
  std::map<std::pair<int, double>, core::Vec3> truth;
  for (const sim::TelemetryRecord& r : res.recording.records) {
    truth[{r.s.agent_id, r.s.t_s}] = r.true_error_m;
  }
  // Per tick, followers first: their samples must wait for the leader's.
  const auto& recs = res.recording.records;
  for (std::size_t i = 0; i < recs.size();) {
    std::size_t j = i;
    while (j < recs.size() && recs[j].s.t_s == recs[i].s.t_s) ++j;
    for (std::size_t k = j; k-- > i;) {
      ASSERT_EQ(fm.Check(recs[k].s), SampleVerdict::kAccepted);
      fm.Add(recs[k].s, 0, out);
    }
    i = j;
  }
  fm.Flush(true, out);
  for (const ProcessedSample& p : out) {
    const auto it = truth.find({p.s.agent_id, p.s.t_s});
    ASSERT_NE(it, truth.end());
    if (p.s.role == core::AgentRole::kFollower) {
      EXPECT_TRUE(p.against_leader) << "t=" << p.s.t_s;
    }
    worst = std::max(worst, (p.error_m - it->second).norm());
    ++compared;
  }
  EXPECT_EQ(compared, recs.size());
  EXPECT_LT(worst, 1e-9) << "server error vs simulator truth";
  // Metrics: the simulator samples every 1 ms, the server every 10 ms (the log period), so
  // the RMS agrees to within a few per cent, not exactly.
  const core::RunMetrics mine = fm.Result(12.0);
  EXPECT_EQ(mine.mission, mission.name);
  for (const int id : mission.AgentIds()) {
    const auto& a = Of(mine, id);
    const auto& b = Of(res.metrics, id);
    EXPECT_EQ(a.role, b.role);
    EXPECT_NEAR(a.rms_m, b.rms_m, 0.05 * b.rms_m + 2e-4) << "agent " << id;
    EXPECT_NEAR(a.max_m, b.max_m, 0.1 * b.max_m + 1e-3) << "agent " << id;
    EXPECT_GT(a.samples, 1000u);
  }
  // Same JSON schema as metrics.json, the closest approach ("separation", per agent
  // "min_separation_m") included.
  const nlohmann::json jm = core::ToJson(mine), js = core::ToJson(res.metrics);
  for (auto it = js.begin(); it != js.end(); ++it) EXPECT_TRUE(jm.contains(it.key())) << it.key();
  ASSERT_TRUE(jm.contains("separation"));
  for (auto it = js["separation"].begin(); it != js["separation"].end(); ++it) {
    EXPECT_TRUE(jm["separation"].contains(it.key())) << it.key();
  }
  EXPECT_EQ(jm["agents"][1].size(), js["agents"][1].size());
  EXPECT_TRUE(jm["agents"][1].contains("min_separation_m"));
}

/// A swarm_sim run of a mission fed to FormationMetrics (followers first in each tick: their
/// samples must wait for the leader's): the worst difference between the server's formation
/// error and the simulator's truth, the samples processed and fed, and both metrics.
struct AgainstTruth {
  double worst = 0.0;
  std::size_t processed = 0, fed = 0;
  core::RunMetrics server, sim;
  std::size_t separation_evaluations = 0;
};

AgainstTruth RunAgainstTruth(const core::Mission& mission) {
  const sim::SimResult res = sim::Simulation(mission, sim::SimOptions{}).Run();
  FormationMetrics fm(mission);
  std::vector<ProcessedSample> out;
  std::map<std::pair<int, double>, core::Vec3> truth;
  for (const sim::TelemetryRecord& r : res.recording.records) truth[{r.s.agent_id, r.s.t_s}] = r.true_error_m;
  const auto& recs = res.recording.records;
  for (std::size_t i = 0; i < recs.size();) {
    std::size_t j = i;
    while (j < recs.size() && recs[j].s.t_s == recs[i].s.t_s) ++j;
    for (std::size_t k = j; k-- > i;) fm.Add(recs[k].s, 0, out);
    i = j;
  }
  fm.Flush(true, out);
  AgainstTruth r;
  for (const ProcessedSample& p : out) {
    r.worst = std::max(r.worst, (p.error_m - truth.at({p.s.agent_id, p.s.t_s})).norm());
  }
  r.processed = out.size();
  r.fed = recs.size();
  r.server = fm.Result(mission.duration_s);
  r.sim = res.metrics;
  r.separation_evaluations = fm.separation().evaluations();
  return r;
}

// During a formation event the server measures against the moving slot, as swarm_sim does:
// missions/formation_change.json up to 25 s (the line-to-ring change at 15-20 s).
TEST(FormationMetrics, FollowsTheMovingSlotOfAnEvent) {
  const core::Mission mission = Shortened("missions/formation_change.json", 25.0);
  ASSERT_EQ(mission.events.size(), 1u);
  const AgainstTruth r = RunAgainstTruth(mission);
  EXPECT_EQ(r.processed, r.fed);
  EXPECT_LT(r.worst, 1e-9) << "server error vs simulator truth";
  // The closest approach: leader and follower 1 on follower 1's path to the ring. The server
  // sees every 10th of the simulator's steps, so the minimum agrees to a few millimetres.
  ASSERT_TRUE(r.server.separation && r.sim.separation);
  const core::SeparationSummary& a = *r.server.separation;
  const core::SeparationSummary& b = *r.sim.separation;
  EXPECT_EQ(a.id_a, b.id_a);
  EXPECT_EQ(a.id_b, b.id_b);
  EXPECT_NEAR(a.min_m, b.min_m, 5e-3);
  EXPECT_GE(a.min_m, b.min_m - 1e-9);  // a subset of the simulator's samples
  EXPECT_NEAR(a.t_s, b.t_s, 0.05);
  EXPECT_EQ(a.threshold_m, b.threshold_m);
  EXPECT_EQ(a.time_below_min_s, b.time_below_min_s);
  for (const core::AgentMetrics& m : r.server.agents) {
    const core::AgentMetrics& s = Of(r.sim, m.id);
    ASSERT_TRUE(m.min_separation_m && s.min_separation_m);
    EXPECT_NEAR(*m.min_separation_m, *s.min_separation_m, 5e-3) << "agent " << s.id;
  }
  EXPECT_GT(r.separation_evaluations, 2400u);  // once per 10 ms of the 25 s
}

// The slots of a "reference" or "world" mission turn with the reference trajectory's yaw or not
// at all, not with the leader's: the server measures in the mission's frame (core::MissionFrameYaw).
TEST(FormationMetrics, MeasuresInTheMissionsFormationFrame) {
  for (const char* frame : {"reference", "world"}) {
    nlohmann::json j = nlohmann::json::parse(ReadText("missions/paper_mission1.json"));
    j.erase("$schema");
    j["duration_s"] = 12.0;
    j["steady_from_s"] = 6.0;
    j["formation"]["frame"] = frame;
    const AgainstTruth r = RunAgainstTruth(core::ParseMissionText(j.dump()));
    EXPECT_LT(r.worst, 1e-9) << frame;
    EXPECT_EQ(r.processed, r.fed) << frame;
  }
}

TEST(FormationMetrics, RejectsDuplicatesNonFiniteAndStrangers) {
  const core::Mission mission = Shortened("missions/paper_mission1.json", 5.0);
  FormationMetrics fm(mission);
  std::vector<ProcessedSample> out;
  core::AgentSample s;
  s.agent_id = 0;
  s.role = core::AgentRole::kLeader;
  s.t_s = 1.0;
  EXPECT_EQ(fm.Check(s), SampleVerdict::kAccepted);
  fm.Add(s, 0, out);
  EXPECT_EQ(fm.Check(s), SampleVerdict::kDuplicate);
  s.t_s = 0.5;
  EXPECT_EQ(fm.Check(s), SampleVerdict::kDuplicate);
  s.t_s = 2.0;
  s.p_W.x() = std::nan("");
  EXPECT_EQ(fm.Check(s), SampleVerdict::kNonFinite);
  s.p_W.x() = 0.0;
  s.agent_id = 9;
  EXPECT_EQ(fm.Check(s), SampleVerdict::kUnknownAgent);
}

TEST(FormationMetrics, FollowerOfASilentLeaderFallsBackToItsOwnEstimate) {
  const core::Mission mission = Shortened("missions/paper_mission1.json", 5.0);
  FormationMetrics fm(mission, 0.25);
  std::vector<ProcessedSample> out;
  core::AgentSample f;
  f.agent_id = 1;
  f.role = core::AgentRole::kFollower;
  f.leader_id = 0;
  f.error_m = core::Vec3(0.1, 0.0, 0.0);
  for (int k = 0; k < 10; ++k) {
    f.t_s = 0.01 * k;
    fm.Add(f, 0, out);
  }
  EXPECT_TRUE(out.empty());  // waiting for the leader
  f.t_s = 0.5;
  fm.Add(f, 0, out);  // 0.5 s after the first: the old ones are completed
  ASSERT_FALSE(out.empty());
  EXPECT_FALSE(out.front().against_leader);
  EXPECT_DOUBLE_EQ(out.front().error_m.x(), 0.1);
  fm.Flush(true, out);
  EXPECT_EQ(out.size(), 11u);
}

}  // namespace
}  // namespace swarm::server
