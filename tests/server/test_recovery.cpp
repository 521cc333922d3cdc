// kill -9 of the server mid-mission, then a restart on the same data dir (own DDS domains,
// TestDomain(2) to (4)): the registry is intact (nothing acknowledged with 201 is lost, a queued mission
// included), the mission the agents are still flying is tracked to completion, one whose
// agents are gone is marked interrupted, one whose agents still announce it keeps waiting
// for their samples, and the flight log up to the crash is readable. Also the announce
// binding without DDS Security (TestDomain(0)): forged announces dropped, a restarted agent
// believed again.
#include <gtest/gtest.h>

#include <filesystem>

#include "flightlog_summary.hpp"
#include "server_harness.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/qos.hpp"

namespace swarm::servertest {
namespace {

std::string Mission(const std::string& name, double duration_s) {
  json m = json::parse(ReadText(Src("missions/paper_mission1.json")));
  m.erase("$schema");
  m["name"] = name;
  m["duration_s"] = duration_s;
  m["steady_from_s"] = duration_s / 2.0;
  return m.dump();
}

/// Starts agents 0-2, submits mission `name` and waits until the server reports it running at
/// mission time >= t_min_s. Returns its id, or "" (with the failure recorded).
std::string FlyThree(Server& server, Agents& agents, const std::string& name, double duration_s, double t_min_s) {
  for (int id = 0; id < 3; ++id) agents.Start(id);
  if (!WaitAgentsAlive(server, {0, 1, 2}, 30.0)) {
    ADD_FAILURE() << "the server does not see agents 0, 1, 2";
    return "";
  }
  auto c = server.Client();
  const Reply a = PostJson(*c, "/api/v1/missions", Mission(name, duration_s));
  if (a.status != 201) {
    ADD_FAILURE() << "submission refused: " << a.text;
    return "";
  }
  const std::string id = a.body["id"];
  const json running = WaitMission(
      server, id,
      [t_min_s](const json& m) { return m["status"] == "running" && m.value("mission_time_s", 0.0) >= t_min_s; }, 30.0);
  if (running["status"] != "running") {
    ADD_FAILURE() << "mission " << id << " is not running: " << running.dump().substr(0, 1500);
    return "";
  }
  return id;
}

void KillAgents(Agents& agents) {
  for (int aid = 0; aid < 3; ++aid) {
    agents.at(aid).Signal(SIGKILL);
    agents.at(aid).Wait(5.0);
  }
}

bool HistoryHas(const json& m, const std::string& status, const std::string& reason_part) {
  for (const auto& h : m["history"]) {
    if (h["status"] == status && h["reason"].get<std::string>().find(reason_part) != std::string::npos) return true;
  }
  return false;
}

/// Announces from this process (no state topic): `fill(h)` for each id every `period_s`,
/// until Stop() (which deletes the writer: its instances are disposed, the agents gone).
class FakeAnnouncer {
 public:
  FakeAnnouncer(int domain, const std::string& name, std::vector<int> ids, std::function<void(dds::AgentHealth&)> fill,
                double period_s) {
    dds::ParticipantOptions po;
    po.domain_id = domain;
    po.name = name;
    p_ = std::make_unique<dds::Participant>(po);
    w_ = std::make_unique<dds::Writer<idl::AgentAnnounce>>(*p_, std::string(dds::kAnnounceTopic), "",
                                                           dds::AnnounceWriterQos());
    thread_ = std::thread([this, ids = std::move(ids), fill = std::move(fill), period_s] {
      while (!stop_.load()) {
        for (const int aid : ids) {
          dds::AgentHealth h;
          h.agent_id = aid;
          fill(h);
          h.stamp_ns = RealNs();
          idl::AgentAnnounce msg = dds::ToIdl(h);
          w_->Write(msg);
        }
        SleepS(period_s);
      }
    });
  }
  ~FakeAnnouncer() { Stop(); }
  FakeAnnouncer(const FakeAnnouncer&) = delete;
  FakeAnnouncer& operator=(const FakeAnnouncer&) = delete;
  void Stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    w_.reset();
    p_.reset();
  }

 private:
  std::unique_ptr<dds::Participant> p_;
  std::unique_ptr<dds::Writer<idl::AgentAnnounce>> w_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(ServerRecovery, KillNineMidMissionThenTheRestartedServerTracksItToCompletion) {
  const int kDomain = TestDomain(2);
  const std::string dir = TestDir("recovery_resume");
  Server server(dir, kDomain, {"--recover-timeout-s", "10"});
  Agents agents(dir, kDomain);
  for (int id = 0; id < 3; ++id) agents.Start(id);
  ASSERT_TRUE(WaitAgentsAlive(server, {0, 1, 2}, 30.0));
  auto c = server.Client();
  const Reply a = PostJson(*c, "/api/v1/missions", Mission("recovery-a", 16.0));
  ASSERT_EQ(a.status, 201) << a.text;
  const std::string id_a = a.body["id"];
  const json running = WaitMission(
      server, id_a, [](const json& m) { return m["status"] == "running" && m.value("mission_time_s", 0.0) >= 6.0; },
      30.0);
  ASSERT_EQ(running["status"], "running") << running.dump();
  // A second mission, acknowledged while the first flies: it must survive the crash.
  const Reply b = PostJson(*c, "/api/v1/missions", Mission("recovery-b", 4.0));
  ASSERT_EQ(b.status, 201) << b.text;
  const std::string id_b = b.body["id"];
  const json before = Get(*c, "/api/v1/missions/" + id_a).body;
  const double t_seen = before.value("mission_time_s", 0.0);

  server.Kill9();
  const std::string log_a = dir + "/data/logs/" + id_a + ".swarmlog";
  const std::string crash_copy = dir + "/crash_copy.swarmlog";
  std::filesystem::copy_file(log_a, crash_copy);
  // The log up to the crash is readable and loses at most the flush period (0.5 s).
  const FlightLogSummary crash = SummarizeFlightLog(crash_copy);
  EXPECT_GT(crash.states, 1000u);
  EXPECT_GE(crash.t_max, t_seen - 1.0) << "flight log lost more than a second before the crash";
  std::printf("crash at t >= %.2f s; log up to the crash: %zu samples up to t = %.2f s%s\n", t_seen, crash.states,
              crash.t_max, crash.truncated ? " (last message cut)" : "");

  server.Start("server2");
  auto c2 = server.Client();
  // The registry is intact: both missions, the first still running, the second pending.
  const Reply list = Get(*c2, "/api/v1/missions");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.body["total"], 2);
  const json after = Get(*c2, "/api/v1/missions/" + id_a).body;
  EXPECT_EQ(after["status"], "running");
  EXPECT_EQ(Get(*c2, "/api/v1/missions/" + id_b).body["status"], "pending");
  // Tracked to completion.
  const json done = WaitMission(
      server, id_a, [](const json& m) { return m["status"] != "running"; }, 40.0);
  EXPECT_EQ(done["status"], "completed") << done.dump().substr(0, 1500);
  EXPECT_TRUE(HistoryHas(done, "running", "resumed")) << done["history"].dump();
  EXPECT_TRUE(done["metrics"].is_object());
  // The final log holds the samples from before the crash and after the restart.
  const FlightLogSummary fin = SummarizeFlightLog(log_a);
  EXPECT_FALSE(fin.truncated);
  EXPECT_GE(fin.t_max, 15.5);
  EXPECT_GE(fin.states, crash.states);
  std::size_t before_crash = 0, after_restart = 0;
  for (const double t : fin.times) {
    if (t <= crash.t_max) ++before_crash;
    if (t > t_seen + 2.0) ++after_restart;
  }
  EXPECT_GE(before_crash, crash.states - 3);
  EXPECT_GT(after_restart, 500u);
  EXPECT_NE(std::find(fin.events.begin(), fin.events.end(), "server_restart"), fin.events.end());
  // The queued mission flies next.
  const json done_b = WaitMission(
      server, id_b,
      [](const json& m) {
        const std::string s = m["status"];
        return s != "pending" && s != "running";
      },
      30.0);
  EXPECT_EQ(done_b["status"], "completed") << done_b.dump().substr(0, 1500);
}

TEST(ServerRecovery, AMissionNobodyFliesAnyMoreIsMarkedInterrupted) {
  const int kDomain = TestDomain(3);
  const std::string dir = TestDir("recovery_interrupted");
  Server server(dir, kDomain, {"--recover-timeout-s", "3"});
  auto agents = std::make_unique<Agents>(dir, kDomain);
  const std::string id = FlyThree(server, *agents, "recovery-c", 20.0, 4.0);
  ASSERT_FALSE(id.empty());
  server.Kill9();
  KillAgents(*agents);
  server.Start("server2");
  const json m = WaitMission(
      server, id, [](const json& j) { return j["status"] != "running"; }, 20.0);
  EXPECT_EQ(m["status"], "interrupted") << m.dump().substr(0, 1500);
  EXPECT_TRUE(m["metrics"].is_object());  // from the samples recorded before the crash
  auto lc = server.Client(30.0);
  const Reply log = Get(*lc, "/api/v1/missions/" + id + "/log");
  ASSERT_EQ(log.status, 200);
  const std::string path = dir + "/downloaded.swarmlog";
  { std::ofstream(path, std::ios::binary) << log.text; }
  const FlightLogSummary s = SummarizeFlightLog(path);
  EXPECT_GT(s.states, 500u);
  EXPECT_GE(s.t_max, 3.0);
  // The server is healthy and accepts nothing for the dead agents.
  EXPECT_EQ(Get(*lc, "/api/v1/health").status, 200);
}

// After a restart, state samples may take longer than --recover-timeout-s to arrive (state
// readers still matching on a loaded host). Agents announcing that they fly the mission keep
// it recovering; once nobody announces it, it is interrupted. The announces come from this
// test (the real agents are dead), so no state sample can ever arrive.
TEST(ServerRecovery, AnnouncedButSilentAgentsKeepItRecoveringUntilTheyLeave) {
  const int kDomain = TestDomain(4);
  const std::string dir = TestDir("recovery_announced");
  Server server(dir, kDomain, {"--recover-timeout-s", "2"});
  auto agents = std::make_unique<Agents>(dir, kDomain);
  const std::string id = FlyThree(server, *agents, "recovery-d", 40.0, 2.0);
  ASSERT_FALSE(id.empty());
  auto c = server.Client();
  std::uint64_t dds_id = 0;
  const Reply roster = Get(*c, "/api/v1/agents");
  for (const auto& ag : roster.body["agents"]) {
    const json& mid = ag["health"]["mission_id"];
    if (ag["id"] == 0 && mid.is_string()) dds_id = std::stoull(mid.get<std::string>());
  }
  ASSERT_NE(dds_id, 0U) << "agent 0 does not announce the mission: " << roster.text;
  server.Kill9();
  KillAgents(*agents);

  // Announces of agents 0-2 flying the mission, from this process: no state topic at all.
  FakeAnnouncer fake(
      kDomain, "fake_announcer", {0, 1, 2},
      [dds_id](dds::AgentHealth& h) {
        h.host = "test";
        h.role = h.agent_id == 0 ? core::AgentRole::kLeader : core::AgentRole::kFollower;
        h.leader_id = 0;
        h.status = core::AgentStatus::kFlying;
        h.mission_id = dds_id;
        h.mission_name = "recovery-d";
      },
      0.2);
  server.Start("server2");
  std::this_thread::sleep_for(std::chrono::seconds(6));  // three recovery windows
  auto c2 = server.Client();
  const json waiting = Get(*c2, "/api/v1/missions/" + id).body;
  EXPECT_EQ(waiting["status"], "running") << waiting.dump().substr(0, 1500);
  EXPECT_NE(ReadText(server.log()).find("announce that they fly it"), std::string::npos);

  fake.Stop();  // disposes the three announce instances: the agents are gone
  const json m = WaitMission(
      server, id, [](const json& j) { return j["status"] != "running"; }, 20.0);
  EXPECT_EQ(m["status"], "interrupted") << m.dump().substr(0, 1500);
  EXPECT_TRUE(HistoryHas(m, "interrupted", "no agent was flying")) << m["history"].dump();
}

// --announce-binding on without DDS Security: announces of agents 1 and 5 from a participant
// that writes neither state topic are never shown, while the real agent 1 is; agent 1 killed
// with -9 and restarted (a new participant) is believed again.
TEST(ServerAnnounceBinding, ForgedAnnouncesAreDroppedAndARestartedAgentIsBelievedAgain) {
  const int kDomain = TestDomain(0);
  const std::string dir = TestDir("announce_binding");
  Server server(dir, kDomain, {"--announce-binding", "on"});
  Agents agents(dir, kDomain);
  const int pid1 = agents.Start(1).pid();
  FakeAnnouncer forger(
      kDomain, "forger", {1, 5},
      [](dds::AgentHealth& h) {
        h.host = "forged";
        h.pid = 4242;
      },
      0.1);
  auto c = server.Client();
  int forged = 0, polls = 0;
  // Polls until agent 1 is listed with `pid`, counting forged entries; true if it was.
  auto until_listed = [&](int pid, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    bool listed = false;
    while (std::chrono::steady_clock::now() < until) {
      const Reply r = Get(*c, "/api/v1/agents");
      ++polls;
      for (const auto& a : r.body["agents"]) {
        if (a["id"] == 5 || a.value("host", json()) == "forged") ++forged;
        if (a["id"] == 1 && a.value("pid", json()) == pid && a["status"] != "lost") listed = true;
      }
      if (listed) return true;
      SleepS(0.1);
    }
    return false;
  };
  ASSERT_TRUE(until_listed(pid1, 30.0)) << Get(*c, "/api/v1/agents").text;
  until_listed(-1, 2.5);  // no agent has pid -1: 2.5 s more polls for forged entries
  agents.at(1).Signal(SIGKILL);
  agents.at(1).Wait(5.0);
  const int pid2 = agents.Start(1).pid();
  EXPECT_TRUE(until_listed(pid2, 30.0)) << "the restarted agent 1 is not believed: " << Get(*c, "/api/v1/agents").text;
  forger.Stop();
  EXPECT_EQ(forged, 0) << "forged announces shown " << forged << " times in " << polls << " polls";
  const json health = Get(*c, "/api/v1/health").body;
  EXPECT_EQ(health["dds"]["announce_binding"], true);
  EXPECT_GE(health["dds"]["announces_rejected"].get<std::uint64_t>(), 20U) << health.dump();
}

}  // namespace
}  // namespace swarm::servertest
