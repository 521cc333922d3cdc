// Mission revisions (docs/missions.md "Revisions"): ReviseFormation builds the next revision
// from a formation change request and validates it as a mission; AgentCore::ApplyRevision
// takes it in flight, so that a mission flown with the event from the start and one that gets
// it as a revision before at_s fly bit-identical samples.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mission_files.hpp"
#include "swarm/core/agent_core.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/mission_revision.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;

// missions/formation_change.json: a line of four followers that becomes a ring at 15 s.
json WithEvent() { return json::parse(test_files::ReadFile("missions/formation_change.json")); }
json WithoutEvent() {
  json d = WithEvent();
  d.erase("events");
  return d;
}
json Ring(double at_s) {
  return {{"formation", {{"preset", "ring"}, {"spacing_m", 3}, {"count", 4}}},
          {"transition_s", 5},
          {"assign", "optimal"},
          {"at_s", at_s}};
}

struct Error {
  std::string kind, rule, path, message;
};

Error ErrorOf(const json& request, double now_s, const Mission& running = ParseMission(WithoutEvent())) {
  try {
    (void)ReviseFormation(running, request, now_s);
  } catch (const RevisionConflict& e) {
    return {"conflict", e.rule(), e.path(), e.what()};
  } catch (const MissionError& e) {
    return {"invalid", e.rule(), e.path(), e.what()};
  }
  return {"accepted", "", "", ""};
}

TEST(MissionRevision, TheRevisionIsTheMissionWithTheEventAppended) {
  const Mission with = ParseMission(WithEvent());
  const Mission revised = ReviseFormation(ParseMission(WithoutEvent()), Ring(15.0), 10.0);
  EXPECT_TRUE(revised == with);
  EXPECT_TRUE(IsRevisionOf(revised, ParseMission(WithoutEvent())));
  EXPECT_FALSE(IsRevisionOf(ParseMission(WithoutEvent()), revised));
  // A second change after the first one's transition: revision 2.
  json back = {{"formation", {{"preset", "line"}, {"spacing_m", 2}, {"angle_rad", 1.0471975511965976}, {"count", 4}}},
               {"at_s", 25}};
  const Mission second = ReviseFormation(revised, back, 21.0);
  ASSERT_EQ(second.events.size(), 2u);
  EXPECT_EQ(second.events[1].at_s, 25.0);
  EXPECT_GT(second.events[1].transition_s, 0.0);  // the shortest within authority
  EXPECT_TRUE(IsRevisionOf(second, revised));
}

TEST(MissionRevision, AtDefaultsToOneSecondFromNowRoundedUpToTheMillisecond) {
  json r = Ring(0);
  r.erase("at_s");
  const Mission m = ReviseFormation(ParseMission(WithoutEvent()), r, 10.0004);
  ASSERT_EQ(m.events.size(), 1u);
  EXPECT_EQ(m.events[0].at_s, 11.001);
}

TEST(MissionRevision, BadRequestsNameTheirPathInTheRequest) {
  json dup = Ring(15);
  dup["formation"] = {
      {"slots", json::array({json{{"id", 1}, {"offset_m", {3, 0}}}, json{{"id", 1}, {"offset_m", {0, 3}}},
                             json{{"id", 3}, {"offset_m", {-3, 0}}}, json{{"id", 4}, {"offset_m", {0, -3}}}})}};
  Error e = ErrorOf(dup, 10);
  EXPECT_EQ(e.kind, "invalid");
  EXPECT_EQ(e.rule, "duplicate_id");
  EXPECT_EQ(e.path, "/formation/slots/1/id");
  EXPECT_EQ(e.message.rfind("formation change /formation/slots/1/id: ", 0), 0u) << e.message;

  e = ErrorOf(json{{"formation", {{"preset", "ring"}, {"spacing_m", 3}, {"count", 3}}}, {"at_s", 15}}, 10);
  EXPECT_EQ(e.rule, "followers_mismatch");
  EXPECT_EQ(e.path, "/formation");

  e = ErrorOf(json{{"formation", {{"preset", "ring"}, {"spacing_m", 3}, {"count", 4}}}, {"speed", 1}}, 10);
  EXPECT_EQ(e.rule, "unknown_key");
  EXPECT_EQ(e.path, "/speed");

  e = ErrorOf(json{{"at_s", 15}}, 10);
  EXPECT_EQ(e.rule, "missing");
  EXPECT_EQ(e.path, "/formation");

  e = ErrorOf(json::array(), 10);
  EXPECT_EQ(e.rule, "wrong_type");
  EXPECT_EQ(e.path, "");

  json law = Ring(15);
  law["formation"]["law"] = "slot";
  e = ErrorOf(law, 10);
  EXPECT_EQ(e.rule, "unknown_key");
  EXPECT_EQ(e.path, "/formation/law");

  json late = Ring(37);  // ends at 42 s, after duration_s = 40
  e = ErrorOf(late, 10);
  EXPECT_EQ(e.kind, "invalid");
  EXPECT_EQ(e.rule, "out_of_range");
  EXPECT_EQ(e.path, "/transition_s");
}

TEST(MissionRevision, AConflictingTransitionIsRejectedByTheMissionRule) {
  // A 0.5 s swap of a tight pair on a hover: the followers cross at the leader.
  const Mission running = ParseMission(json::parse(R"({
    "version": 1, "name": "tight", "duration_s": 30,
    "trajectory": {"type": "hover", "center_m": [0, 0, 1]},
    "formation": {"slots": [{"id": 1, "offset_m": [-1, 0]}, {"id": 2, "offset_m": [1, 0]}]}})"));
  const json swap = {
      {"formation", {{"slots", {{{"id", 1}, {"offset_m", {1, 0}}}, {{"id", 2}, {"offset_m", {-1, 0}}}}}}},
      {"assign", "ids"},
      {"transition_s", 2},
      {"at_s", 5}};
  const Error e = ErrorOf(swap, 1.0, running);
  EXPECT_EQ(e.kind, "invalid");
  EXPECT_EQ(e.rule, "transition_conflict");
  EXPECT_EQ(e.path, "");
  EXPECT_NE(e.message.find("min_separation_m"), std::string::npos) << e.message;
}

TEST(MissionRevision, TimingConflictsSayWhy) {
  Error e = ErrorOf(Ring(10), 10);
  EXPECT_EQ(e.kind, "conflict");
  EXPECT_EQ(e.rule, "too_late");
  EXPECT_EQ(e.path, "/at_s");

  const Mission changing = ParseMission(WithEvent());  // in transition from 15 to 20 s
  e = ErrorOf(Ring(18), 16, changing);
  EXPECT_EQ(e.kind, "conflict");
  EXPECT_EQ(e.rule, "transition_in_progress");
  json r = Ring(0);
  r.erase("at_s");
  e = ErrorOf(r, 16, changing);
  EXPECT_EQ(e.rule, "transition_in_progress");
  EXPECT_NE(e.message.find("until t = 20 s"), std::string::npos) << e.message;

  e = ErrorOf(Ring(40), 30);
  EXPECT_EQ(e.rule, "mission_ending");
}

TEST(MissionRevision, BadInputIsNamedBeforeATimingConflict) {
  // During a transition, a change with a bad spacing is a bad request (its path), not "wait".
  const Mission changing = ParseMission(WithEvent());  // in transition from 15 to 20 s
  json r = Ring(0);
  r.erase("at_s");
  r["formation"]["spacing_m"] = -1;
  Error e = ErrorOf(r, 16, changing);
  EXPECT_EQ(e.kind, "invalid") << e.message;
  EXPECT_EQ(e.path, "/formation/spacing_m") << e.message;
  r["at_s"] = 10;  // too late as well: still the bad spacing first
  e = ErrorOf(r, 16, changing);
  EXPECT_EQ(e.kind, "invalid") << e.message;
  EXPECT_EQ(e.path, "/formation/spacing_m") << e.message;
}

// The five agents of a mission in one process, each follower fed the leader's sample every
// step; returns every sample of every agent.
struct Swarm {
  std::vector<AgentCore> agents;
  explicit Swarm(const Mission& m) {
    for (int id : m.AgentIds()) {
      agents.emplace_back(id, m.StartOf(id));
      agents.back().SetMission(m);
    }
  }
  void Run(double until_s, std::vector<AgentSample>& out) {
    while (agents[0].time_s() < until_s - 1e-9) {
      const AgentSample leader = agents[0].Step(nullptr);
      out.push_back(leader);
      for (std::size_t i = 1; i < agents.size(); ++i) out.push_back(agents[i].Step(&leader));
    }
  }
};

bool Same(const AgentSample& a, const AgentSample& b) {
  return a.t_s == b.t_s && a.agent_id == b.agent_id && a.p_W == b.p_W && a.v_W == b.v_W && a.u == b.u &&
         a.euler_rad == b.euler_rad && a.error_m == b.error_m && a.p_ref_W == b.p_ref_W && a.status == b.status;
}

TEST(AgentCoreRevision, ARevisionBeforeAtFliesBitIdenticalToTheEventFromTheStart) {
  const Mission with = ParseMission(WithEvent());
  const Mission without = ParseMission(WithoutEvent());
  const Mission revised = ReviseFormation(without, Ring(15.0), 12.0);

  Swarm a(with), b(without);
  std::vector<AgentSample> sa, sb;
  a.Run(12.0, sa);
  b.Run(12.0, sb);
  for (AgentCore& c : b.agents) {
    ASSERT_EQ(c.ApplyRevision(revised, 1), RevisionOutcome::kApplied);
    EXPECT_EQ(c.revision(), 1u);
    EXPECT_EQ(c.time_s(), a.agents[0].time_s());
  }
  a.Run(24.0, sa);
  b.Run(24.0, sb);
  ASSERT_EQ(sa.size(), sb.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < sa.size(); ++i) differ += Same(sa[i], sb[i]) ? 0u : 1u;
  EXPECT_EQ(differ, 0u);
  // The change happened: the followers now fly the ring (3 m from the leader, within 5 cm).
  const Vec3 leader = b.agents[0].plant_state().segment<3>(idx::kP);
  for (std::size_t i = 1; i < b.agents.size(); ++i) {
    const Vec3 p = b.agents[i].plant_state().segment<3>(idx::kP);
    EXPECT_NEAR((p - leader).head<2>().norm(), 3.0, 0.05) << "agent " << b.agents[i].id();
  }
}

TEST(AgentCoreRevision, StaleAndForeignRevisionsAreIgnoredAndCounted) {
  const Mission without = ParseMission(WithoutEvent());
  const Mission revised = ReviseFormation(without, Ring(15.0), 1.0);
  AgentCore idle(1, Vec3::Zero());
  EXPECT_EQ(idle.ApplyRevision(revised, 1), RevisionOutcome::kNoMission);
  EXPECT_EQ(idle.revisions_rejected(), 1u);

  AgentCore c(1, Vec3::Zero());
  c.SetMission(without);
  EXPECT_EQ(c.ApplyRevision(revised, 0), RevisionOutcome::kStale);
  json other = WithoutEvent();
  other["duration_s"] = 41;
  const Mission foreign = ReviseFormation(ParseMission(other), Ring(15.0), 1.0);
  EXPECT_EQ(c.ApplyRevision(foreign, 1), RevisionOutcome::kMismatch);
  EXPECT_EQ(c.revisions_rejected(), 2u);
  EXPECT_EQ(c.revision(), 0u);
  EXPECT_TRUE(c.mission()->events.empty());
  EXPECT_EQ(c.ApplyRevision(revised, 2), RevisionOutcome::kApplied);
  EXPECT_EQ(c.revision(), 2u);
  EXPECT_EQ(c.ApplyRevision(revised, 2), RevisionOutcome::kStale);
  // A late joiner joins with the revision it got.
  AgentCore late(2, Vec3::Zero());
  late.SetMission(revised, true, {.mission_id = 7, .joined_at_s = 3.0, .revision = 2});
  EXPECT_EQ(late.revision(), 2u);
}

}  // namespace
}  // namespace swarm::core
