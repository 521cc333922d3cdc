// The mission service without DDS: a fake transport records what would be published, and the
// test plays the agents (announces and state samples at wall-clock pace). Covers the 409 for
// missing agents, the queue, dispatch with a start time ahead, running -> completed with
// metrics and a flight log, abort before and during a flight (the abort command), failed
// without telemetry, and recovery by a new service on the same data dir (resumed or
// interrupted).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>

#include "../common/announces.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/server/service.hpp"
#include "swarm/server/time_util.hpp"

namespace swarm::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

class FakeTransport : public Transport {
 public:
  void PublishMission(const dds::MissionMessage& m) override {
    std::lock_guard<std::mutex> lock(mu);
    missions.push_back(m);
  }
  void PublishCommand(dds::CommandKind kind, int target_id) override {
    std::lock_guard<std::mutex> lock(mu);
    commands.emplace_back(kind, target_id);
  }
  void WatchAgent(int agent_id) override {
    std::lock_guard<std::mutex> lock(mu);
    watched.push_back(agent_id);
  }
  std::mutex mu;
  std::vector<dds::MissionMessage> missions;
  std::vector<std::pair<dds::CommandKind, int>> commands;
  std::vector<int> watched;

  std::optional<dds::MissionMessage> Last() {
    std::lock_guard<std::mutex> lock(mu);
    if (missions.empty()) return std::nullopt;
    return missions.back();
  }
  std::size_t Count() {
    std::lock_guard<std::mutex> lock(mu);
    return missions.size();
  }
};

ServiceOptions Options(const std::string& name) {
  ServiceOptions o;
  o.data_dir = fs::path(SWARM_BINARY_DIR) / "test-server-runs" / "service" / name;
  o.start_delay_s = 0.3;
  o.complete_grace_s = 1.0;
  o.no_telemetry_fail_s = 1.0;
  o.recover_timeout_s = 1.0;
  o.agent_timeout_s = 3.0;
  return o;
}

std::string Hover(double duration_s, const std::string& name = "svc") {
  return json{{"version", 1},
              {"name", name},
              {"duration_s", duration_s},
              {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 1}}}}}
      .dump();
}

void Announce(MissionService& s, int id) {
  dds::AgentHealth h;
  h.agent_id = id;
  h.host = "test";
  s.OnAnnounce(h);
}

template <class Pred>
bool WaitFor(Pred p, double timeout_s = 10.0) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!p()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

std::string StatusOf(MissionService& s, const std::string& id) { return s.GetMission(id)["status"]; }

/// Plays a leader (id 0) hovering exactly on its reference, from mission time t0 to t1, at
/// 100 Hz and wall-clock pace.
void FlyLeader(MissionService& s, const dds::MissionMessage& m, double t0, double t1,
               const std::atomic<bool>* stop = nullptr) {
  for (int k = static_cast<int>(std::llround(t0 * 100)); k <= static_cast<int>(std::llround(t1 * 100)); ++k) {
    if (stop != nullptr && stop->load()) return;
    const double t = k * 0.01;
    const std::int64_t due = m.start_time_ns + static_cast<std::int64_t>(t * 1e9);
    while (RealNs() < due) std::this_thread::sleep_for(1ms);
    core::AgentSample x;
    x.agent_id = 0;
    x.seq = static_cast<std::uint32_t>(k * 10);
    x.t_s = t;
    x.role = core::AgentRole::kLeader;
    x.status = t < m.mission.duration_s ? core::AgentStatus::kFlying : core::AgentStatus::kDone;
    x.p_W = core::Vec3(0, 0, 1);
    x.p_ref_W = x.p_W;
    x.u = core::Vec4(9.81 * 1.0, 0, 0, 0);
    s.OnSample(x, m.mission_id, RealNs());
  }
}

/// A started service on a fresh data dir, dispatching to a fake transport.
struct StartedService {
  explicit StartedService(const std::string& name) : o(Options(name)), s(Clean(o)) {
    s.SetTransport(&fake);
    s.Start();
  }
  static const ServiceOptions& Clean(const ServiceOptions& o) {
    fs::remove_all(o.data_dir);
    return o;
  }
  ServiceOptions o;
  FakeTransport fake;
  MissionService s;
};

/// Announces agents 0 and 1 and submits a hover of `duration_s` with agent 1 in a slot 2 m
/// behind the leader; returns the mission's id.
std::string SubmitLeaderAndFollower(MissionService& s, double duration_s) {
  Announce(s, 0);
  Announce(s, 1);
  EXPECT_TRUE(WaitFor([&] { return s.Agents().size() == 2; }));
  json mission = json::parse(Hover(duration_s));
  mission["formation"] = {{"slots", {{{"id", 1}, {"offset_m", {-2, 0}}}}}};
  return s.Submit(mission.dump())["id"];
}

// A crossing swap with collision avoidance on is accepted, and the answer names what the
// parser warned of (the pair, the time, the event), as swarm_sim validate prints it.
TEST(MissionService, SubmitCarriesTheParsersWarnings) {
  StartedService svc("warnings");
  MissionService& s = svc.s;
  for (int id : {0, 1, 2}) Announce(s, id);
  ASSERT_TRUE(WaitFor([&] { return s.Agents().size() == 3; }));
  json d = json::parse(Hover(20.0, "swap"));
  d["formation"] = {{"frame", "world"},
                    {"slots", {{{"id", 1}, {"offset_m", {2, 0}}}, {{"id", 2}, {"offset_m", {-2, 0}}}}}};
  d["events"] =
      json::array({{{"at_s", 3},
                    {"formation", {{"slots", {{{"id", 1}, {"offset_m", {-2, 0}}}, {{"id", 2}, {"offset_m", {2, 0}}}}}}},
                    {"transition_s", 6},
                    {"assign", "ids"}}});
  d["safety"] = {{"avoidance", {{"enabled", true}}}};
  const json r = s.Submit(d.dump());
  ASSERT_EQ(r["warnings"].size(), 1U) << r.dump();
  EXPECT_EQ(r["warnings"][0]["code"], "transition_conflict");
  EXPECT_EQ(r["warnings"][0]["path"], "/events/0");
  // The followers' straight paths meet at the hovering leader: the first conflict is with it.
  EXPECT_NE(r["warnings"][0]["message"].get<std::string>().find("agents 0 and 1 would come within"), std::string::npos)
      << r.dump();
  d["safety"]["avoidance"]["enabled"] = false;  // without the filter the swap is refused
  try {
    s.Submit(d.dump());
    FAIL() << "accepted a crossing swap without avoidance";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_EQ(e.code(), "transition_conflict");
  }
  s.Stop();
}

TEST(MissionService, SubmitDispatchRunComplete) {
  const ServiceOptions o = Options("lifecycle");
  fs::remove_all(o.data_dir);
  FakeTransport fake;
  MissionService s(o);
  s.SetTransport(&fake);
  s.Start();
  // No agent yet: 409 naming it.
  try {
    s.Submit(Hover(1.0));
    FAIL() << "accepted a mission without agents";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 409);
    EXPECT_EQ(e.code(), "agents_unavailable");
    EXPECT_EQ(e.extra()["missing_ids"], json::array({0}));
  }
  try {
    s.Submit("{\"version\": 1");
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_EQ(e.code(), "invalid_json");
  }
  Announce(s, 0);
  ASSERT_TRUE(WaitFor([&] { return s.Agents().size() == 1; }));
  const json r = s.Submit(Hover(1.0));
  const std::string id = r["id"];
  EXPECT_EQ(r["status"], "pending");
  EXPECT_EQ(r["warnings"], json::array());
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
  const dds::MissionMessage m = *fake.Last();
  EXPECT_NE(m.mission_id, 0u);
  EXPECT_NEAR(static_cast<double>(m.start_time_ns - RealNs()) * 1e-9, 0.3, 0.2);  // start ahead
  EXPECT_EQ(m.mission.name, "svc");
  EXPECT_EQ(StatusOf(s, id), "pending");
  auto sub = s.OpenMissionTelemetry(id, std::nullopt).live;
  ASSERT_TRUE(sub);
  std::thread leader([&] { FlyLeader(s, m, 0.0, 1.05); });
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s, id) == "running"; }, 5.0));
  leader.join();
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s, id) == "completed"; }, 5.0)) << s.GetMission(id).dump();
  const json g = s.GetMission(id);
  EXPECT_EQ(g["metrics_final"], true);
  EXPECT_EQ(g["metrics"]["agents"][0]["samples"], 100);  // t = 0 .. 0.99
  EXPECT_DOUBLE_EQ(g["metrics"]["agents"][0]["tracking_rms_m"].get<double>(), 0.0);
  EXPECT_EQ(g["history"].size(), 3u);
  // The stream: status events and batches 1..25, in order, then closed.
  std::uint64_t last = 0;
  int statuses = 0;
  SseEvent e;
  for (;;) {
    const auto p = sub->Next(e, 1000ms);
    if (p != Subscription::Pop::kEvent) {
      EXPECT_EQ(p, Subscription::Pop::kClosed);
      break;
    }
    if (e.id == 0) {
      ++statuses;
    } else {
      EXPECT_EQ(e.id, last + 1);
      last = e.id;
    }
  }
  EXPECT_EQ(last, 25u);    // 1 s at 25 Hz
  EXPECT_GE(statuses, 2);  // running, completed
  // The flight log.
  flightlog::Reader rd(s.LogFile(id));
  EXPECT_EQ(rd.ReadHeader().agent_ids, std::vector<int>{0});
  std::size_t states = 0;
  flightlog::Record rec;
  while (rd.Next(rec)) states += rec.kind == flightlog::Record::Kind::kState ? 1 : 0;
  EXPECT_GE(states, 100u);  // t = 0 .. 1.0 (samples after the completion are not recorded)
  EXPECT_LE(states, 106u);
  s.Stop();
}

/// A started service with a fake transport (its data dir cleared first) and agent 0 announced.
struct ServiceWithAgent0 {
  FakeTransport fake;  // declared first: outlives the service
  MissionService s;
  explicit ServiceWithAgent0(const ServiceOptions& o) : s((fs::remove_all(o.data_dir), o)) {
    s.SetTransport(&fake);
    s.Start();
    Announce(s, 0);
  }
  /// The service lists agent 0.
  bool Listed() {
    return WaitFor([this] { return s.Agents().size() == 1; });
  }
};

TEST(MissionService, QueueAbortAndFailed) {
  ServiceWithAgent0 svc(Options("queue"));
  MissionService& s = svc.s;
  FakeTransport& fake = svc.fake;
  ASSERT_TRUE(svc.Listed());
  const std::string a = s.Submit(Hover(5.0, "a"))["id"];
  const json rb = s.Submit(Hover(5.0, "b"));
  const std::string b = rb["id"];
  EXPECT_EQ(rb["queue_position"], 1);
  const std::string c = s.Submit(Hover(5.0, "c"))["id"];
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
  // b is queued: aborting it publishes nothing.
  EXPECT_EQ(s.Abort(b)["status"], "aborted");
  EXPECT_EQ(StatusOf(s, b), "aborted");
  try {
    s.Abort(b);
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 409);
  }
  // a is dispatched: aborting it sends the abort command to the agents.
  EXPECT_EQ(s.Abort(a)["status"], "aborted");
  {
    std::lock_guard<std::mutex> lock(fake.mu);
    ASSERT_EQ(fake.commands.size(), 1u);
    EXPECT_EQ(fake.commands[0].first, dds::CommandKind::kAbort);
  }
  // c is next; nobody flies it: failed once no telemetry came for 1 s after its start.
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 2; }));
  EXPECT_EQ(fake.Last()->mission.name, "c");
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s, c) == "failed"; }, 6.0)) << s.GetMission(c).dump();
  EXPECT_NE(s.GetMission(c)["reason"].get<std::string>().find("no telemetry"), std::string::npos);
  try {
    s.GetMission("m-424242");
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 404);
    EXPECT_EQ(e.path(), "url.id");
  }
  const json list = s.ListMissions(MissionStatus::kAborted, 10, 0);
  EXPECT_EQ(list["total"], 2);
  s.Stop();
}

// A running mission with no state sample for no_telemetry_fail_s is not failed while its
// agent announces that it flies it (the state readers are only not matched); once the agent
// stops announcing, it is failed.
TEST(MissionService, NoTelemetryWhileItsAgentAnnouncesFlyingItKeepsItRunning) {
  ServiceOptions o = Options("announced_no_telemetry");
  o.agent_timeout_s = 1.0;
  ServiceWithAgent0 svc(o);
  MissionService& s = svc.s;
  FakeTransport& fake = svc.fake;
  ASSERT_TRUE(svc.Listed());
  const std::string id = s.Submit(Hover(10.0, "announced"))["id"];
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
  const std::uint64_t dds_id = fake.Last()->mission_id;
  std::atomic<bool> announcing{true};
  std::thread announcer([&] {
    while (announcing.load()) {
      s.OnAnnounce(testannounce::Flying(0, core::AgentRole::kLeader, dds_id));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // start 0.3 s, then 2.7 s of no samples
  EXPECT_EQ(StatusOf(s, id), "running") << s.GetMission(id).dump();
  announcing.store(false);
  announcer.join();
  // Lost after agent_timeout_s (1 s), then failed at the next no-telemetry check (<= 1 s).
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s, id) == "failed"; }, 5.0)) << s.GetMission(id).dump();
  EXPECT_NE(s.GetMission(id)["reason"].get<std::string>().find("no telemetry"), std::string::npos);
  s.Stop();
}

TEST(MissionService, ARestartedServiceResumesOrInterrupts) {
  const ServiceOptions o = Options("recover");
  fs::remove_all(o.data_dir);
  FakeTransport fake;
  std::string id;
  dds::MissionMessage m;
  {
    MissionService s(o);
    s.SetTransport(&fake);
    s.Start();
    Announce(s, 0);
    ASSERT_TRUE(WaitFor([&] { return s.Agents().size() == 1; }));
    id = s.Submit(Hover(3.0, "resume"))["id"];
    ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
    m = *fake.Last();
    FlyLeader(s, m, 0.0, 1.0);
    ASSERT_TRUE(WaitFor([&] { return StatusOf(s, id) == "running"; }));
    s.Stop();  // the "crash": the mission stays running in the registry
  }
  // The agent keeps flying while the new service starts.
  MissionService s2(o);
  FakeTransport fake2;
  s2.SetTransport(&fake2);
  EXPECT_EQ(s2.GetMission(id)["status"], "running");
  s2.Start();
  std::thread leader([&] { FlyLeader(s2, m, 1.3, 3.05); });
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s2, id) == "completed"; }, 8.0)) << s2.GetMission(id).dump();
  leader.join();
  bool resumed = false;
  const json done = s2.GetMission(id);
  for (const auto& h : done["history"]) {
    resumed = resumed || h["reason"].get<std::string>().find("resumed") != std::string::npos;
  }
  EXPECT_TRUE(resumed);
  EXPECT_EQ(fake2.Count(), 1u);  // served again on the mission topic
  // Metrics from both runs: t = 0..1.0 before, 1.3..2.99 after.
  EXPECT_EQ(s2.GetMission(id)["metrics"]["agents"][0]["samples"], 101 + 170);

  // A second mission whose agent stops with the server: interrupted after the restart.
  Announce(s2, 0);
  const std::string id2 = s2.Submit(Hover(3.0, "gone"))["id"];
  ASSERT_TRUE(WaitFor([&] { return fake2.Count() == 2; }));
  FlyLeader(s2, *fake2.Last(), 0.0, 0.5);
  s2.Stop();
  MissionService s3(o);
  s3.Start();
  ASSERT_TRUE(WaitFor([&] { return StatusOf(s3, id2) == "interrupted"; }, 5.0)) << s3.GetMission(id2).dump();
  EXPECT_TRUE(s3.GetMission(id2)["metrics"].is_object());
  s3.Stop();
}

TEST(MissionService, AFormationChangePublishesTheNextRevision) {
  StartedService svc("revision");
  MissionService& s = svc.s;
  FakeTransport& fake = svc.fake;
  const std::string id = SubmitLeaderAndFollower(s, 6.0);
  const json change = {{"formation", {{"slots", {{{"id", 1}, {"offset_m", {0, 2}}}}}}}, {"transition_s", 2}};
  auto status_of = [&](const std::string& body) {
    try {
      (void)s.ChangeFormation(id, body);
    } catch (const ApiError& e) {
      return std::to_string(e.status()) + " " + e.code() + " " + e.path();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(status_of(change.dump()), "409 not_running url.id");
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
  const dds::MissionMessage m = *fake.Last();
  EXPECT_EQ(m.revision, 0u);
  std::thread leader([&] { FlyLeader(s, m, 0.0, 6.05); });
  const bool running = WaitFor([&] { return s.GetMission(id).value("mission_time_s", 0.0) > 0.5; }, 5.0);
  if (!running) leader.join();
  ASSERT_TRUE(running);
  EXPECT_EQ(status_of("[1"), "422 invalid_json ");
  EXPECT_EQ(status_of(R"({"formation": {"slots": [{"id": 1, "offset_m": [0, 2]}]}, "at_s": 0.2})"),
            "409 too_late /at_s");
  EXPECT_EQ(status_of(R"({"formation": {"slots": [{"id": 1, "offset_m": [0, 0.1]}]}})"),
            "422 slots_too_close /formation");
  EXPECT_THROW((void)s.ChangeFormation("m-000099", change.dump()), ApiError);
  const json r = s.ChangeFormation(id, change.dump());
  EXPECT_EQ(r["mission_id"], id);
  EXPECT_EQ(r["revision"], 1);
  EXPECT_EQ(r["transition_s"], 2.0);
  EXPECT_EQ(r["assignment"], json::parse(R"([{"id": 1, "offset_m": [0.0, 2.0, 0.0]}])"));
  EXPECT_EQ(fake.Count(), 2u);
  const dds::MissionMessage rev = *fake.Last();
  EXPECT_EQ(rev.mission_id, m.mission_id);
  EXPECT_EQ(rev.start_time_ns, m.start_time_ns);
  EXPECT_EQ(rev.revision, 1u);
  EXPECT_EQ(rev.mission.events.size(), 1u);
  if (!rev.mission.events.empty()) {
    EXPECT_EQ(rev.mission.events[0].at_s, r["at_s"].get<double>());
  }
  EXPECT_EQ(status_of(change.dump()), "409 transition_in_progress /at_s");
  const json g = s.GetMission(id);
  EXPECT_EQ(g["revision"], 1);
  EXPECT_EQ(g["revisions"].size(), 1u);
  EXPECT_EQ(g["revisions"].at(0)["at_s"], r["at_s"]);
  EXPECT_EQ(g["mission"]["events"].size(), 1u);
  leader.join();
  EXPECT_TRUE(WaitFor([&] { return StatusOf(s, id) != "running"; }, 5.0));
  EXPECT_EQ(status_of(change.dump()).rfind("409 not_running", 0), 0u);
  EXPECT_EQ(s.GetMission(id)["revision"], 1);
  s.Stop();
}

// A live agent of the mission that still announces an older revision a second after a
// formation change went out (its host never received the sample: seen once in ServerAvoidance)
// is served the mission again, at growing intervals; once it announces the revision, no more.
TEST(MissionService, AnAgentThatAnnouncesAnOlderRevisionIsServedItAgain) {
  StartedService svc("serve_again");
  MissionService& s = svc.s;
  FakeTransport& fake = svc.fake;
  const std::string id = SubmitLeaderAndFollower(s, 8.0);
  ASSERT_TRUE(WaitFor([&] { return fake.Count() == 1; }));
  const dds::MissionMessage m = *fake.Last();
  std::atomic<bool> stop{false};
  std::atomic<std::uint32_t> revision{0};
  std::thread leader([&] { FlyLeader(s, m, 0.0, 8.05, &stop); });
  std::thread follower([&] {
    while (!stop.load()) {
      dds::AgentHealth h = testannounce::Flying(1, core::AgentRole::kFollower, m.mission_id);
      h.mission_revision = revision.load();
      s.OnAnnounce(h);
      std::this_thread::sleep_for(100ms);
    }
  });
  auto served_again = [&] {
    const std::string text = s.PrometheusText();
    const std::string key = "\nswarm_mission_served_again_total ";
    const auto at = text.find(key);
    return at == std::string::npos ? -1 : std::stoi(text.substr(at + key.size()));
  };
  const bool running = WaitFor([&] { return s.GetMission(id).value("mission_time_s", 0.0) > 0.5; }, 5.0);
  EXPECT_TRUE(running);
  if (running) {
    const json change = {{"formation", {{"slots", {{{"id", 1}, {"offset_m", {0, 2}}}}}}}, {"transition_s", 2}};
    EXPECT_EQ(s.ChangeFormation(id, change.dump())["revision"], 1);
    EXPECT_EQ(fake.Count(), 2u);
    EXPECT_EQ(served_again(), 0);
    std::this_thread::sleep_for(700ms);  // within a second of the publication: not yet
    EXPECT_EQ(fake.Count(), 2u);
    EXPECT_TRUE(WaitFor([&] { return fake.Count() == 3; }, 2.0)) << "not served again";
    EXPECT_EQ(fake.Last()->revision, 1u);
    EXPECT_EQ(served_again(), 1);
    revision.store(1);  // it got it
    std::this_thread::sleep_for(2500ms);
    EXPECT_EQ(fake.Count(), 3u) << "served again to an agent that announces the revision";
    EXPECT_EQ(served_again(), 1);
  }
  stop.store(true);
  leader.join();
  follower.join();
  s.Stop();
}

}  // namespace
}  // namespace swarm::server
