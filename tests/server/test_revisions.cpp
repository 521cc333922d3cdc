// Formation changes while a mission flies (docs/api.md "POST /api/v1/missions/{id}/formation",
// docs/missions.md "Revisions"): a real swarm_server (token-protected) and five real swarm_agent
// processes on their own DDS domain (TestDomain(2)). A line mission is submitted; while it runs
// the endpoint answers 401 / 404 / 415 / 422 (naming the JSON path) / 409 (at_s in the past);
// a change to a ring is accepted (202, revision 1 and the assignment), the mission completes,
// the followers end within 5 cm of their new slots, GET /missions/{id} and the flight log show
// revision 1, a follower killed and started again after the change joins with revision 1
// (it ends on its ring slot), and once the mission is over the endpoint answers 409.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <map>
#include <set>

#include "flightlog_summary.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/flightlog/flightlog.hpp"
// After Eigen (see there): httplib.h includes <resolv.h>, whose macro _res breaks Eigen.
#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

constexpr const char* kToken = "revisions-test-token";

// missions/formation_change.json without its event (a line of four followers), 26 s.
std::string LineMission() {
  json m = json::parse(ReadText(Src("missions/formation_change.json")));
  m.erase("events");
  m.erase("$schema");
  m["name"] = "line-then-ring";
  m["duration_s"] = 26;
  m["steady_from_s"] = 18;
  return m.dump();
}

json Ring(double at_s) {
  return {{"formation", {{"preset", "ring"}, {"spacing_m", 3}, {"count", 4}}},
          {"transition_s", 5},
          {"assign", "optimal"},
          {"at_s", at_s}};
}

TEST(ServerRevisions, AFormationChangeInFlightIsRevisionOne) {
  const std::string dir = TestDir("revisions");
  const int domain = TestDomain(2);
  Server server(dir, domain, {"--token", kToken});
  Agents agents(dir, domain);
  for (int id = 0; id < 5; ++id) agents.Start(id);
  ASSERT_TRUE(WaitAgentsAlive(server, {0, 1, 2, 3, 4}, 30.0)) << "agents not alive; see " << dir;
  auto c = server.Client();

  const Reply sub = PostJson(*c, "/api/v1/missions", LineMission(), kToken);
  ASSERT_EQ(sub.status, 201) << sub.text;
  const std::string id = sub.body["id"];
  const std::string path = "/api/v1/missions/" + id + "/formation";
  json m = WaitMission(
      server, id, [](const json& j) { return j["status"] == "running"; }, 30.0);
  ASSERT_EQ(m["status"], "running") << m.dump().substr(0, 800);
  EXPECT_EQ(m["revision"], 0);

  // Token-protected like the other POSTs.
  Reply r = PostJson(*c, path, Ring(12).dump());
  EXPECT_EQ(r.status, 401) << r.text;
  r = PostJson(*c, "/api/v1/missions/m-999999/formation", Ring(12).dump(), kToken);
  EXPECT_EQ(r.status, 404) << r.text;
  r = PostJson(*c, "/api/v1/missions/nonsense/formation", Ring(12).dump(), kToken);
  EXPECT_EQ(r.status, 404) << r.text;
  r = PostJson(*c, path, Ring(12).dump(), kToken, "text/plain");
  EXPECT_EQ(r.status, 415) << r.text;
  r = PostJson(*c, path, "{not json", kToken);
  EXPECT_EQ(r.status, 422) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "invalid_json") << r.text;

  json dup = Ring(12);
  dup["formation"] = {
      {"slots", json::array({json{{"id", 1}, {"offset_m", {3, 0}}}, json{{"id", 1}, {"offset_m", {0, 3}}},
                             json{{"id", 3}, {"offset_m", {-3, 0}}}, json{{"id", 4}, {"offset_m", {0, -3}}}})}};
  r = PostJson(*c, path, dup.dump(), kToken);
  EXPECT_EQ(r.status, 422) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "duplicate_id") << r.text;
  EXPECT_EQ(r.body["error"]["path"], "/formation/slots/1/id") << r.text;

  // The change: at least 2 s from now, so that every agent has it before at_s.
  m = WaitMission(
      server, id, [](const json& j) { return j.value("mission_time_s", 0.0) >= 3.0; }, 20.0);
  const double now_s = m.value("mission_time_s", 0.0);
  ASSERT_GE(now_s, 3.0);
  ASSERT_LT(now_s, 8.0) << "the machine is too slow for this timeline";
  const double at_s = std::ceil(now_s) + 2.0;
  r = PostJson(*c, path, Ring(1.0).dump(), kToken);
  EXPECT_EQ(r.status, 409) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "too_late") << r.text;
  EXPECT_EQ(r.body["error"]["path"], "/at_s") << r.text;
  r = PostJson(*c, path, Ring(at_s).dump(), kToken);
  ASSERT_EQ(r.status, 202) << r.text;
  EXPECT_EQ(r.body["mission_id"], id);
  EXPECT_EQ(r.body["revision"], 1);
  EXPECT_EQ(r.body["at_s"], at_s);
  EXPECT_EQ(r.body["transition_s"], 5.0);
  EXPECT_EQ(r.body["assign"], "optimal");
  ASSERT_EQ(r.body["formation"]["slots"].size(), 4u) << r.text;
  ASSERT_EQ(r.body["assignment"].size(), 4u) << r.text;
  std::map<int, core::Vec3> slot;
  for (const json& a : r.body["assignment"]) {
    ASSERT_EQ(a["offset_m"].size(), 3u);
    slot[a["id"].get<int>()] = core::Vec3(a["offset_m"][0], a["offset_m"][1], a["offset_m"][2]);
    EXPECT_NEAR(slot[a["id"].get<int>()].head<2>().norm(), 3.0, 1e-9);
  }
  EXPECT_EQ(slot.size(), 4u);
  EXPECT_TRUE(slot.count(1) && slot.count(2) && slot.count(3) && slot.count(4));

  m = WaitMission(
      server, id, [](const json&) { return true; }, 5.0);
  EXPECT_EQ(m["revision"], 1);
  ASSERT_EQ(m["revisions"].size(), 1u) << m.dump().substr(0, 800);
  EXPECT_EQ(m["revisions"][0]["revision"], 1);
  EXPECT_EQ(m["revisions"][0]["at_s"], at_s);
  ASSERT_EQ(m["mission"]["events"].size(), 1u);
  EXPECT_EQ(m["mission"]["events"][0]["at_s"], at_s);
  // A second change while the first is in transition: 409 saying until when.
  r = PostJson(*c, path, Ring(at_s + 1.0).dump(), kToken);
  EXPECT_EQ(r.status, 409) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "transition_in_progress") << r.text;
  // A restarted agent gets the latest revision (transient local) and flies it: agent 4 is
  // killed and started again; it must end on its ring slot too (below), not on its line slot.
  agents.at(4).Signal(SIGKILL);
  agents.at(4).Wait(5.0);
  agents.Start(4);

  m = WaitMission(
      server, id, [](const json& j) { return j["status"] != "pending" && j["status"] != "running"; }, 60.0);
  ASSERT_EQ(m["status"], "completed") << m.dump().substr(0, 1500);
  EXPECT_EQ(m["revision"], 1);
  r = PostJson(*c, path, Ring(24).dump(), kToken);
  EXPECT_EQ(r.status, 409) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "not_running") << r.text;

  // The server's metrics follow the revision: the steady window (18-26 s) is in the ring
  // (agent 4, restarted, is checked by its last sample only).
  for (const json& a : m["metrics"]["agents"]) {
    if (a["id"] == 0 || a["id"] == 4) continue;
    EXPECT_LT(a["formation_rms_m"].get<double>(), 0.05) << a.dump();
  }
  // The flight log: the revision as an event, and the followers' last samples on their new
  // slots (the leader frame; the leader is at rest at its end point).
  const std::string log = dir + "/data/logs/" + id + ".swarmlog";
  flightlog::Reader reader(log);
  reader.ReadHeader();
  flightlog::Record rec;
  std::map<int, core::AgentSample> last;
  json revision_event;
  while (reader.Next(rec)) {
    if (rec.kind == flightlog::Record::Kind::kState) {
      last[rec.state.sample.agent_id] = rec.state.sample;
    } else if (rec.event.kind == "mission_revision") {
      revision_event = json::parse(rec.event.detail_json);
    }
  }
  ASSERT_TRUE(revision_event.is_object()) << "no mission_revision event in " << log;
  EXPECT_EQ(revision_event["revision"], 1);
  EXPECT_EQ(revision_event["at_s"], at_s);
  ASSERT_TRUE(last.count(0));
  const core::AgentSample& L = last[0];
  const double cy = std::cos(L.euler_rad.z()), sy = std::sin(L.euler_rad.z());
  for (const auto& [fid, off] : slot) {
    ASSERT_TRUE(last.count(fid)) << "agent " << fid;
    const core::Vec3 d = last[fid].p_W - L.p_W;
    const core::Vec3 in_frame(cy * d.x() + sy * d.y(), -sy * d.x() + cy * d.y(), d.z());
    EXPECT_LT((in_frame - off).norm(), 0.05)
        << "agent " << fid << " at " << in_frame.transpose() << ", slot " << off.transpose();
  }
}

}  // namespace
}  // namespace swarm::servertest
