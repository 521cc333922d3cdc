// Collision avoidance through the server (docs/server.md "Avoidance", docs/api.md "POST
// /api/v1/missions/{id}/formation"): a real swarm_server and 25 real agents in two hosts on
// their own DDS domain. Twelve pairs of followers hover side by side, 2 m apart; a formation
// change sent over REST in flight swaps every pair ("assign": "ids"), each pair head-on
// through the other's position. With safety.avoidance off it is refused (422,
// transition_conflict); with it on it is accepted with a transition_conflict warning, the
// mission completes with no separation event and a closest approach of at least
// min_separation_m (both measured by the server), every follower ends in its new slot, each
// pair's agents name each other in `avoidance` events, and /metrics counts the episodes.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <utility>

// After Eigen (see there): httplib.h includes <resolv.h>, whose macro _res breaks Eigen.
#include "server_harness.hpp"
#include "sse_events.hpp"

namespace swarm::servertest {
namespace {

constexpr int kPairs = 12;
constexpr double kHalfGap_m = 1.0;  // members of a pair at its centre +- this along x

/// Pair k (agents 2k + 1 and 2k + 2): centre x in {-5.25, -1.75, 1.75, 5.25}, y in {2, 4, 6}.
std::pair<double, double> CentreOf(int k) { return {-5.25 + 3.5 * (k % 4), 2.0 + 2.0 * (k / 4)}; }

json SlotsJson(bool swapped, bool with_start) {
  json slots = json::array();
  for (int k = 0; k < kPairs; ++k) {
    const auto [cx, cy] = CentreOf(k);
    for (int m = 0; m < 2; ++m) {
      const double x = cx + (((m == 0) != swapped) ? -kHalfGap_m : kHalfGap_m);
      json s = {{"id", 2 * k + 1 + m}, {"offset_m", {x, cy}}};
      if (with_start) s["start_m"] = {x, cy, 2.0};
      slots.push_back(s);
    }
  }
  return slots;
}

std::string MissionJson(bool avoidance) {
  const json m = {{"version", 1},
                  {"name", avoidance ? "crossing-25" : "crossing-25-no-avoidance"},
                  {"duration_s", 22},
                  {"steady_from_s", 20},
                  {"leader", {{"id", 0}, {"start_m", {0, 0, 2}}}},
                  {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 2}}}},
                  {"formation", {{"law", "ismc"}, {"frame", "world"}, {"slots", SlotsJson(false, true)}}},
                  {"safety", {{"min_separation_m", 0.5}, {"avoidance", {{"enabled", avoidance}}}}}};
  return m.dump();
}

json Swap(double at_s) {
  return {{"formation", {{"slots", SlotsJson(true, false)}}}, {"transition_s", 6}, {"assign", "ids"}, {"at_s", at_s}};
}

/// Waits until the mission has flown `t_s` and returns the mission time then.
double WaitFlown(const Server& s, const std::string& id, double t_s) {
  const json m = WaitMission(
      s, id, [t_s](const json& j) { return j.value("mission_time_s", 0.0) >= t_s; }, 40.0);
  return m.value("mission_time_s", 0.0);
}

TEST(ServerAvoidance, ACrossingChangeOverRestKeepsTwentyFiveAgentsApart) {
  const std::string dir = TestDir("avoidance_rest");
  const int domain = TestDomain(0);
  Server server(dir, domain, {"--start-delay-s", "2"});
  Agents agents(dir, domain);
  std::vector<int> ids, first, second;
  for (int id = 0; id <= 2 * kPairs; ++id) {
    ids.push_back(id);
    (id <= kPairs ? first : second).push_back(id);
  }
  agents.StartHost(first);
  agents.StartHost(second);
  ASSERT_TRUE(WaitAgentsAlive(server, ids, 40.0)) << "agents not alive; see " << dir;
  auto c = server.Client();

  // Without avoidance the swap is refused in flight, naming the rule.
  Reply sub = PostJson(*c, "/api/v1/missions", MissionJson(false));
  ASSERT_EQ(sub.status, 201) << sub.text;
  std::string id = sub.body["id"];
  double now_s = WaitFlown(server, id, 0.5);
  Reply r = PostJson(*c, "/api/v1/missions/" + id + "/formation", Swap(std::ceil(now_s) + 2.0).dump());
  EXPECT_EQ(r.status, 422) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "transition_conflict") << r.text;
  ASSERT_EQ(PostJson(*c, "/api/v1/missions/" + id + "/abort", "").status, 200);
  WaitMission(
      server, id, [](const json& j) { return j["status"] == "aborted"; }, 10.0);

  // With avoidance on it is accepted, with the conflict as a warning, and flown.
  sub = PostJson(*c, "/api/v1/missions", MissionJson(true));
  ASSERT_EQ(sub.status, 201) << sub.text;
  id = sub.body["id"];
  SseEventReader avoid(server, "/api/v1/missions/" + id + "/telemetry", "avoidance", 90.0);
  SseEventReader sep(server, "/api/v1/missions/" + id + "/telemetry", "separation", 90.0);
  now_s = WaitFlown(server, id, 2.0);
  ASSERT_LT(now_s, 8.0) << "the machine is too slow for this timeline";
  const double at_s = std::ceil(now_s) + 2.0;
  r = PostJson(*c, "/api/v1/missions/" + id + "/formation", Swap(at_s).dump());
  ASSERT_EQ(r.status, 202) << r.text;
  ASSERT_EQ(r.body["warnings"].size(), 1U) << r.text;
  EXPECT_EQ(r.body["warnings"][0]["code"], "transition_conflict");
  EXPECT_EQ(r.body["warnings"][0]["path"], "/events/0");

  // During the swap, the gauge of engaged agents.
  WaitFlown(server, id, at_s + 3.0);
  const std::string during = Get(*c, "/metrics").text;
  std::printf("agents engaged at t = %.1f s: %g\n", at_s + 3.0, Scrape(during, "swarm_avoidance_agents_engaged"));
  EXPECT_GE(Scrape(during, "swarm_avoidance_agents_engaged"), 2.0) << during;
  // Every agent announces the revision it flies (the server serves it again to one behind).
  const Reply listed = Get(*c, "/api/v1/agents");
  ASSERT_EQ(listed.status, 200) << listed.text;
  int on_revision_1 = 0;
  for (const json& a : listed.body["agents"]) {
    if (a.contains("health") && a["health"].value("mission_revision", -1) == 1) ++on_revision_1;
  }
  std::printf("agents announcing revision 1: %d of %d; served again %g times\n", on_revision_1, 2 * kPairs + 1,
              Scrape(during, "swarm_mission_served_again_total"));
  EXPECT_EQ(on_revision_1, 2 * kPairs + 1) << listed.text.substr(0, 2000);

  const json done = WaitMission(
      server, id, [](const json& j) { return j["status"] != "running" && j["status"] != "pending"; }, 60.0);
  ASSERT_EQ(done["status"], "completed") << done.dump().substr(0, 600);
  avoid.Join();
  sep.Join();

  // Kept apart, as the server measured it.
  EXPECT_TRUE(sep.events().empty()) << json(sep.events()).dump();
  const json& s = done["metrics"]["separation"];
  ASSERT_TRUE(s.is_object()) << done["metrics"].dump().substr(0, 600);
  std::printf("closest approach (server): %.3f m, agents %s at t = %.2f s\n", s["min_m"].get<double>(),
              s["pair"].dump().c_str(), s["t_s"].get<double>());
  EXPECT_GE(s["min_m"].get<double>(), 0.5);
  EXPECT_EQ(s["time_below_min_s"].get<double>(), 0.0);
  // No deadlock: every follower in its new slot over the steady window.
  for (const json& a : done["metrics"]["agents"]) {
    if (a["role"] != "follower") continue;
    EXPECT_LT(a["formation_max_m"].get<double>(), 0.05) << "agent " << a["id"] << " not in its new slot";
  }

  // Each pair's agents gave way to each other: named in an avoidance event of the pair.
  const std::vector<json> ev = avoid.events();
  std::set<std::pair<int, int>> named;
  int engaged = 0, released = 0;
  for (const json& e : ev) {
    EXPECT_EQ(e["mission_id"], id);
    if (e.contains("released")) {
      ++released;
      continue;
    }
    ++engaged;
    if (e["with"].is_number()) named.insert({e["agent"].get<int>(), e["with"].get<int>()});
  }
  std::printf("%d engage and %d release events\n", engaged, released);
  for (int k = 0; k < kPairs; ++k) {
    const int a = 2 * k + 1, b = a + 1;
    EXPECT_TRUE(named.count({a, b}) || named.count({b, a})) << "pair " << a << ", " << b << " never named each other";
  }
  const std::string after = Get(*c, "/metrics").text;
  // Every episode was released (at the latest when the mission ended): one release each.
  EXPECT_EQ(released, Scrape(after, "swarm_avoidance_episodes_total")) << after;
  EXPECT_GE(released, 2 * kPairs);
  EXPECT_GT(Scrape(after, "swarm_safety_active_steps_total"), 0.0);
}

}  // namespace
}  // namespace swarm::servertest
