// DDS Security (docs/security.md): agents, swarm_ctl and the test's watcher with certificates
// from scripts/make_pki.sh, and participants without certificates, with another agent's
// identity, and with a certificate of another CA; a secured swarm_server whose announce
// binding drops an agent's announces of another. Domains 80-86 (docs/agents.md: agent tests
// use 50-69, the DDS benchmarks 70-79; the host identities' tests, test_security_hosts.cpp,
// 87-89).
#include <gtest/gtest.h>

#include "security_harness.hpp"
// After the project's headers (httplib.h's <resolv.h> breaks Eigen's headers after it).
#include "../server/server_harness.hpp"

namespace swarm::test {
namespace {

/// A secured swarm of mission 1's agents on `domain`, with a secured watcher ("server"
/// identity) and swarm_ctl ("ctl" identity) publishing `mission_file`.
struct SecureMission1 {
  core::Mission m;
  Swarm swarm;
  Watcher watch;
  std::uint64_t mid = 0;
  SecureMission1(int domain, const std::string& dir, const std::string& mission_file)
      : m(LoadMission(mission_file)), swarm(domain, dir), watch(domain, "", SecureOptions("server")) {
    for (int id : m.AgentIds()) swarm.StartAgent(id, SecureArgs());
  }
};

// (1) Security on: mission 1 with 3 processes flies as well as without (same bounds as
// AgentRealtime.PaperMission1ThreeProcessesHoldTheFormation).
TEST(SecureSwarm, PaperMission1FliesWithSecurityOn) {
  const std::string file = Src("missions/paper_mission1.json");
  SecureMission1 s(80, TestDir("secure_mission1"), file);
  ASSERT_TRUE(s.watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 40))
      << "secured agents did not announce to the secured watcher; " << Seen(s.watch);
  const auto mid = s.swarm.StartMission(file, 2, SecureArgs());
  ASSERT_TRUE(s.watch.WaitMissionTime(s.m.AgentIds(), s.m.duration_s + 0.3, s.m.duration_s + 40, mid))
      << "the secured mission did not run to its end; " << Seen(s.watch);
  const auto shm = s.swarm.ShmFiles();
  EXPECT_GE(s.swarm.StopAll(5.0), 0.0) << "an agent had to be killed";
  for (const auto& [id, rc] : s.swarm.exit_codes()) EXPECT_EQ(rc, 0) << "agent " << id;
  for (const auto& f : LeftoverShm(shm)) ADD_FAILURE() << "left behind: " << f;
  ExpectMission1Formation(s.swarm, s.m, "secured");
}

/// Writes `n` hostile samples at 100 Hz on agent 0's state topic through `w`: NaN positions.
void InjectNonFinite(dds::Writer<idl::AgentState>& w, int n) {
  for (int i = 0; i < n; ++i) {
    idl::AgentState st;
    st.agent_id(0);
    st.seq(1000000 + static_cast<std::uint32_t>(i));
    st.mission_time_s(1e3);
    st.position_m()[0] = NAN;
    w.Write(st);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// (2) A participant without certificates (plain DDS in this process) sees nothing of a
// secured swarm and what it writes reaches no one: no state or announce sample, no match; its
// NaN leader states, its mission and its land command change nothing.
TEST(SecureSwarm, ParticipantWithoutCertificateSeesAndInjectsNothing) {
  const int domain = 81;
  const std::string file = MissionVariant("missions/paper_mission1.json", TestDir("secure_plain_intruder"),
                                          "mission.json", {{"duration_s", "14"}, {"steady_from_s", "7"}});
  SecureMission1 s(domain, fs::path(file).parent_path().string(), file);
  ASSERT_TRUE(s.watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 40)) << Seen(s.watch);
  const auto mid = s.swarm.StartMission(file, 1, SecureArgs());
  ASSERT_TRUE(s.watch.WaitMissionTime(s.m.AgentIds(), 1.0, 40, mid)) << Seen(s.watch);

  dds::ParticipantOptions plain;
  plain.domain_id = domain;
  plain.name = "intruder";
  dds::Participant p(plain);
  const dds::StateTiming timing{};  // the agents' defaults: QoS that would match theirs
  {
    // Reading first (a reader and a writer of one participant on one topic would match each
    // other): the leader's state, announces, the mission swarm_ctl serves (transient local).
    Counting<idl::AgentState> state(p, dds::StateTopic(0), dds::StateReaderQos(dds::Mode::kRealtime, timing));
    Counting<idl::AgentAnnounce> announce(p, std::string(dds::kAnnounceTopic), dds::AnnounceReaderQos());
    Counting<idl::MissionSpec> mission(p, std::string(dds::kMissionTopic), dds::MissionReaderQos());
    std::this_thread::sleep_for(std::chrono::seconds(3));  // a plain swarm matches in well under 1 s
    EXPECT_EQ(state.n.load(), 0) << "the intruder read the leader's state";
    EXPECT_EQ(announce.n.load(), 0) << "the intruder read announces";
    EXPECT_EQ(mission.n.load(), 0) << "the intruder read the mission";
    EXPECT_EQ(state.r->matched() + announce.r->matched() + mission.r->matched(), 0) << "an intruder's reader matched";
  }
  // Writing: NaN states as agent 0, a mission of its own and a land command for everyone.
  dds::Writer<idl::AgentState> rogue(p, dds::StateTopic(0), "", dds::StateWriterQos(dds::Mode::kRealtime, timing));
  dds::Writer<idl::MissionSpec> mw(p, std::string(dds::kMissionTopic), "", dds::MissionWriterQos());
  dds::Writer<idl::Command> cw(p, std::string(dds::kCommandTopic), "", dds::CommandWriterQos());
  std::this_thread::sleep_for(std::chrono::seconds(2));
  dds::MissionMessage mm;
  mm.mission_id = 42;
  mm.start_time_ns = 0;
  mm.mission = s.m;
  auto mspec = dds::ToIdl(mm);
  mw.Write(mspec);
  dds::CommandMessage cm;
  cm.command_id = 7;
  cm.kind = dds::CommandKind::kLand;
  cm.target_id = -1;
  auto cmd = dds::ToIdl(cm);
  cw.Write(cmd);
  InjectNonFinite(rogue, 300);
  EXPECT_EQ(rogue.matched() + mw.matched() + cw.matched(), 0) << "an intruder's writer matched a secured reader";

  ASSERT_TRUE(s.watch.WaitMissionTime(s.m.AgentIds(), 6.0, 30, mid));
  for (const auto& [id, h] : s.watch.Agents()) {
    EXPECT_EQ(h.mission_id, mid) << "agent " << id << " took the intruder's mission";
    EXPECT_TRUE(h.status == core::AgentStatus::kFlying || h.status == core::AgentStatus::kDone)
        << "agent " << id << " obeyed the intruder's command: " << core::ToString(h.status);
    EXPECT_EQ(h.leader_non_finite + h.leader_implausible + h.leader_out_of_order + h.leader_wrong_sender, 0U)
        << "agent " << id << " received the intruder's states";
    if (id != s.m.leader_id) {
      EXPECT_GT(h.leader_accepted, 100U) << "agent " << id << " (the secured path works)";
    }
  }
  s.swarm.StopAll(5.0);
}

// (3) An agent's valid certificate does not let it write another agent's state topic. With
// agent 1's identity: a writer on swarm/agent/0/state cannot be created (its own state topic
// can, and it may read agent 0's state); agent 1's certificate with agent 0's (signed)
// permissions is refused; and a participant that skips the local access checks (agent 1's
// certificate with authentication and encryption but no access-control plugin, as a modified
// binary would) is checked by the others: its writer on agent 0's state matches no reader.
TEST(SecurePermissions, AgentCannotWriteAnotherAgentsState) {
  const int domain = 82;
  const std::string file = MissionVariant("missions/paper_mission1.json", TestDir("secure_permissions"), "mission.json",
                                          {{"duration_s", "14"}, {"steady_from_s", "7"}});
  SecureMission1 s(domain, fs::path(file).parent_path().string(), file);
  ASSERT_TRUE(s.watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 40)) << Seen(s.watch);
  const auto mid = s.swarm.StartMission(file, 1, SecureArgs());
  ASSERT_TRUE(s.watch.WaitMissionTime(s.m.AgentIds(), 1.0, 40, mid)) << Seen(s.watch);
  const dds::StateTiming timing{};  // the agents' defaults: QoS that would match theirs

  {
    auto o = SecureOptions("agent1");
    o.domain_id = domain;
    o.name = "agent1_impostor";
    dds::Participant p(o);
    EXPECT_THROW(
        dds::Writer<idl::AgentState>(p, dds::StateTopic(0), "", dds::StateWriterQos(dds::Mode::kRealtime, timing)),
        dds::DdsError)
        << "agent 1's identity may not write agent 0's state";
    EXPECT_THROW(dds::Writer<idl::MissionSpec>(p, std::string(dds::kMissionTopic), "", dds::MissionWriterQos()),
                 dds::DdsError)
        << "an agent may not write missions";
    EXPECT_THROW(dds::Writer<idl::Command>(p, std::string(dds::kCommandTopic), "", dds::CommandWriterQos()),
                 dds::DdsError)
        << "an agent may not write commands";
    // Positive controls: its own state topic, and reading the leader.
    EXPECT_NO_THROW(
        dds::Writer<idl::AgentState>(p, dds::StateTopic(1), "", dds::StateWriterQos(dds::Mode::kRealtime, timing)));
    Counting<idl::AgentState> leader(p, dds::StateTopic(0), dds::StateReaderQos(dds::Mode::kRealtime, timing));
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (leader.n.load() < 50 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_GE(leader.n.load(), 50) << "agent 1's identity could not read agent 0's state";
  }
  {
    auto o = SecureOptions("agent1");
    o.domain_id = domain;
    o.security->permissions = dds::SecurityFilesIn(Pki::Dir(), "agent0").permissions;
    EXPECT_THROW(dds::Participant{o}, dds::DdsError) << "agent 1's certificate with agent 0's permissions";
  }
  // No access-control plugin: nothing stops this participant locally, but no secured reader
  // matches its writer.
  EXPECT_EQ(WriteWithoutAccessControl(domain, "agent1", dds::StateTopic(0), 0, 300), 0)
      << "a writer without verified permissions matched a secured reader";
  ASSERT_TRUE(s.watch.WaitMissionTime(s.m.AgentIds(), 6.0, 30, mid));
  for (const auto& [id, h] : s.watch.Agents()) {
    EXPECT_EQ(h.leader_non_finite + h.leader_implausible + h.leader_out_of_order + h.leader_wrong_sender, 0U)
        << "agent " << id << " received forged leader states";
    EXPECT_TRUE(h.status == core::AgentStatus::kFlying || h.status == core::AgentStatus::kDone)
        << "agent " << id << ": " << core::ToString(h.status);
  }
  s.swarm.StopAll(5.0);
}

// (4) A certificate from another CA (a complete PKI of its own, same subject names: made by
// make_pki.sh --extra-ca) is refused: its holder authenticates no one and matches nothing,
// while a participant of the swarm's CA on the same domain does. Mixing the foreign
// certificate with the swarm's CA is caught before DDS, naming the file.
TEST(SecureIdentity, CertificateFromAnotherCaIsRefused) {
  const int domain = 83;
  Swarm swarm(domain, TestDir("secure_foreign_ca"));
  Watcher watch(domain, "", SecureOptions("server"));
  for (int id : {0, 1}) swarm.StartAgent(id, SecureArgs());
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 2; }, 40)) << "positive control; " << Seen(watch);

  auto o = SecureOptions("agent1", Pki::Dir() + "/extra_ca");
  o.domain_id = domain;
  o.name = "foreign";
  dds::Participant p(o);
  std::mutex mu;
  int authorized = 0, refused = 0;
  p.OnAuthentication([&](const std::string&, bool ok) {
    std::lock_guard<std::mutex> lock(mu);
    (ok ? authorized : refused)++;
  });
  const dds::StateTiming timing{};  // the agents' defaults: QoS that would match theirs
  // A reader of what the agents write and a writer of what they (and the watcher) read; no
  // reader and writer on the same topic here, or they would match each other locally.
  Counting<idl::AgentState> state(p, dds::StateTopic(0), dds::StateReaderQos(dds::Mode::kRealtime, timing));
  dds::Writer<idl::AgentAnnounce> aw(p, std::string(dds::kAnnounceTopic), "", dds::AnnounceWriterQos());
  std::this_thread::sleep_for(std::chrono::seconds(6));
  EXPECT_EQ(state.n.load(), 0) << "the foreign participant received agent 0's state";
  EXPECT_EQ(state.r->matched(), 0) << "the foreign participant's reader matched agent 0's writer";
  EXPECT_EQ(aw.matched(), 0) << "the foreign participant's announce writer matched a swarm reader";
  {
    std::lock_guard<std::mutex> lock(mu);
    EXPECT_EQ(authorized, 0) << "the foreign participant authenticated a swarm participant";
    std::printf("foreign participant: %d authentication failures reported, %d successes\n", refused, authorized);
  }
  EXPECT_GE(watch.Agents().size(), 2U);
  {
    // Positive control: the same reader with the swarm CA's agent 1 identity gets agent 0's state.
    auto ok = SecureOptions("agent1");
    ok.domain_id = domain;
    dds::Participant q(ok);
    Counting<idl::AgentState> good(q, dds::StateTopic(0), dds::StateReaderQos(dds::Mode::kRealtime, timing));
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (good.n.load() < 20 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_GE(good.n.load(), 20) << "positive control: the swarm CA's agent 1 identity reads agent 0's state";
  }
  EXPECT_EQ(state.n.load(), 0) << "the foreign participant received agent 0's state";

  // The foreign certificate under the swarm's CA: refused before any DDS traffic.
  auto mixed = SecureOptions("agent1");
  mixed.security->identity_certificate = Pki::Dir() + "/extra_ca/agent1/cert.pem";
  mixed.security->private_key = Pki::Dir() + "/extra_ca/agent1/key.pem";
  try {
    dds::Participant bad(mixed);
    ADD_FAILURE() << "a certificate of another CA was accepted locally";
  } catch (const dds::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("extra_ca/agent1/cert.pem"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not valid under the identity CA"), std::string::npos) << e.what();
  }
  swarm.StopAll(5.0);
}

// (5) swarm/announce is one topic: DDS Security lets every agent write it, under any agent id.
// A secured swarm_server (announce binding on by default with --security-dir) believes an
// announce of agent N only from the participant whose writer matched on N's state topic,
// which only agent N's certificate may write. Here agent 3's certificate writes its own state
// topic, announces itself (believed) and announces as agent 2 (a real secured agent) and as
// agent 4 (no such agent): the server never shows the forged announces, counts them, and the
// forger's leaving does not end agent 2.
TEST(SecureServer, AnnouncesOfAnotherAgentAreNotBelieved) {
  const int domain = 86;
  const std::string dir = TestDir("secure_announce_binding");
  servertest::Server server(dir, domain, {"--security-dir", Pki::Dir(), "--agent-timeout-s", "3"});
  Swarm swarm(domain, dir);
  swarm.StartAgent(2, SecureArgs());

  auto o = SecureOptions("agent3");
  o.domain_id = domain;
  o.name = "forger";
  auto p = std::make_unique<dds::Participant>(o);
  const dds::StateTiming timing{};
  auto sw = std::make_unique<dds::Writer<idl::AgentState>>(*p, dds::StateTopic(3), "",
                                                           dds::StateWriterQos(dds::Mode::kRealtime, timing));
  auto aw = std::make_unique<dds::Writer<idl::AgentAnnounce>>(*p, std::string(dds::kAnnounceTopic), "",
                                                              dds::AnnounceWriterQos());
  std::atomic<bool> stop{false};
  std::thread forger([&] {
    while (!stop.load()) {
      for (int aid : {2, 3, 4}) {
        dds::AgentHealth h;
        h.agent_id = aid;
        h.host = aid == 3 ? "agent3-itself" : "forged";
        h.pid = 4242;
        h.role = core::AgentRole::kFollower;
        h.status = aid == 3 ? core::AgentStatus::kIdle : core::AgentStatus::kFlying;
        h.mission_id = aid == 3 ? 0 : 777;
        h.stamp_ns = servertest::RealNs();
        idl::AgentAnnounce msg = dds::ToIdl(h);
        aw->Write(msg);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  auto c = server.Client();
  auto roster = [&] {
    std::map<int, servertest::json> out;
    const servertest::Reply r = servertest::Get(*c, "/api/v1/agents");
    if (r.status == 200) {
      for (const auto& a : r.body["agents"]) out[a["id"].get<int>()] = a;
    }
    return out;
  };
  int forged_seen = 0, polls = 0;
  auto check = [&](const std::map<int, servertest::json>& r) {
    ++polls;
    if (auto it = r.find(2); it != r.end() && it->second.value("host", servertest::json()).dump() == "\"forged\"") {
      ++forged_seen;
    }
    if (r.count(4) != 0) ++forged_seen;
  };
  // Both agents listed (agent 2 by its own announces and state, agent 3 by its announces).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(40);
  std::map<int, servertest::json> r;
  while (std::chrono::steady_clock::now() < until) {
    r = roster();
    check(r);
    if (r.count(2) != 0 && r[2].contains("health") && r.count(3) != 0) break;
    servertest::SleepS(0.1);
  }
  ASSERT_TRUE(r.count(2) != 0 && r.count(3) != 0)
      << "the server did not list agents 2 and 3: " << servertest::Get(*c, "/api/v1/agents").text;
  EXPECT_EQ(r[3]["host"], "agent3-itself");
  for (int i = 0; i < 30; ++i) {  // 3 s of forged announces, 10 a second for each of 2 and 4
    check(roster());
    servertest::SleepS(0.1);
  }
  r = roster();
  EXPECT_EQ(r[2]["pid"], swarm.agent(2).pid()) << r[2].dump();
  EXPECT_NE(r[2]["health"]["mission_id"], "777") << r[2].dump();
  EXPECT_EQ(forged_seen, 0) << "the server showed a forged announce (agent 2 from the forger, or agent 4) "
                            << forged_seen << " times in " << polls << " polls of /api/v1/agents";
  const servertest::json health = servertest::Get(*c, "/api/v1/health").body;
  EXPECT_EQ(health["dds"]["announce_binding"], true) << health.dump();
  EXPECT_GE(health["dds"]["announces_rejected"].get<std::uint64_t>(), 20U) << health.dump();
  EXPECT_NE(servertest::Get(*c, "/metrics").text.find("swarm_announces_rejected_total "), std::string::npos);

  // The forger leaves: its dispose of agents 2 and 4 is not believed; agent 3 is gone.
  stop.store(true);
  forger.join();
  aw.reset();
  sw.reset();
  p.reset();
  servertest::SleepS(1.5);
  r = roster();
  EXPECT_EQ(r[2]["status"], "idle") << r[2].dump();
  EXPECT_EQ(r.count(4), 0U);
  EXPECT_NE(servertest::ReadText(server.log()).find("announce of agent"), std::string::npos)
      << "no rejection logged; see " << server.log();
  swarm.StopAll(5.0);
  EXPECT_EQ(server.Stop(), 0);
}

// (6) The whole secured chain: a mission submitted over HTTP to a secured swarm_server is
// dispatched to secured agents (whose announces the binding believed) and flown to completion
// with its metrics and flight log.
TEST(SecureServer, FliesAMissionSubmittedOverHttp) {
  const int domain = 84;
  const std::string dir = TestDir("secure_server_mission");
  servertest::Server server(dir, domain, {"--security-dir", Pki::Dir()});
  Swarm swarm(domain, dir);
  const core::Mission m = LoadMission(Src("missions/paper_mission1.json"));
  for (int id : m.AgentIds()) swarm.StartAgent(id, SecureArgs());
  ASSERT_TRUE(servertest::WaitAgentsAlive(server, m.AgentIds(), 40.0))
      << servertest::Get(*server.Client(), "/api/v1/agents").text;
  auto c = server.Client();
  const servertest::Reply r =
      servertest::PostJson(*c, "/api/v1/missions", servertest::ReadText(Src("missions/paper_mission1.json")));
  ASSERT_EQ(r.status, 201) << r.text;
  const std::string id = r.body["id"];
  const servertest::json done = servertest::WaitMission(
      server, id, [](const servertest::json& j) { return j["status"] != "pending" && j["status"] != "running"; },
      m.duration_s + 60.0);
  ASSERT_EQ(done["status"], "completed") << done.dump().substr(0, 1500);
  ASSERT_TRUE(done["metrics"].is_object()) << done.dump().substr(0, 1500);
  for (const auto& a : done["metrics"]["agents"]) {
    std::printf("secured server: agent %d, %d samples, steady formation RMS %.2f mm\n", a["id"].get<int>(),
                a["samples"].get<int>(), a.value("formation_rms_m", 0.0) * 1e3);
    EXPECT_GE(a["samples"].get<int>(), 2400) << a.dump();
  }
  const servertest::json health = servertest::Get(*c, "/api/v1/health").body;
  EXPECT_EQ(health["dds"]["announce_binding"], true);
  EXPECT_EQ(health["dds"]["announces_rejected"], 0) << health.dump();
  EXPECT_GE(swarm.StopAll(5.0), 0.0) << "an agent had to be killed";
  EXPECT_EQ(server.Stop(), 0);
}

// Bad or missing files: a clear error naming the file, from the library and from the binaries.
TEST(SecurityFiles, BadFilesAreNamed) {
  const std::string dir = TestDir("secure_bad_files");
  auto expect_error = [](const dds::SecurityFiles& f, const std::string& needle) {
    try {
      dds::CheckSecurityFiles(f);
      ADD_FAILURE() << "accepted; expected an error with '" << needle << "'";
    } catch (const dds::DdsError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  EXPECT_NO_THROW(dds::CheckSecurityFiles(dds::SecurityFilesIn(Pki::Dir(), "agent0")));
  expect_error(dds::SecurityFilesIn(Pki::Dir(), "agent99"), "agent99/cert.pem' does not exist");
  auto f = dds::SecurityFilesIn(Pki::Dir(), "agent0");
  std::ofstream(dir + "/junk.pem") << "not a certificate\n";
  f.identity_certificate = dir + "/junk.pem";
  expect_error(f, "junk.pem' is not a PEM X.509 certificate");
  f = dds::SecurityFilesIn(Pki::Dir(), "agent0");
  f.private_key = dds::SecurityFilesIn(Pki::Dir(), "agent1").private_key;
  expect_error(f, "agent1/key.pem' does not belong to the certificate");
  f = dds::SecurityFilesIn(Pki::Dir(), "agent0");
  f.permissions = Pki::Dir() + "/extra_ca/agent0/permissions.p7s";
  expect_error(f, "extra_ca/agent0/permissions.p7s' is not signed by the permissions CA");
  f = dds::SecurityFilesIn(Pki::Dir(), "agent0");
  f.governance = Pki::Dir() + "/governance.xml";  // the unsigned XML
  expect_error(f, "governance.xml' is not an S/MIME signed document");

  // The binaries: exit 1 (2 for a missing directory, a CLI error) with the file named.
  Proc agent({Bin("swarm_agent"), "--id", "99", "--domain", "84", "--security-dir", Pki::Dir()}, dir + "/agent.log");
  EXPECT_EQ(agent.Wait(20), 1);
  EXPECT_NE(ReadText(dir + "/agent.log").find("agent99/cert.pem' does not exist"), std::string::npos)
      << ReadText(dir + "/agent.log");
  Proc ctl({Bin("swarm_ctl"), "watch", "--duration-s", "1", "--domain", "84", "--security-dir", dir + "/nope"},
           dir + "/ctl.log");
  EXPECT_EQ(ctl.Wait(20), 2);
  EXPECT_NE(ReadText(dir + "/ctl.log").find("nope"), std::string::npos) << ReadText(dir + "/ctl.log");
  Proc ctl2({Bin("swarm_ctl"), "watch", "--duration-s", "1", "--domain", "84", "--security-dir", Pki::Dir(),
             "--security-identity", "agent99"},
            dir + "/ctl2.log");
  EXPECT_EQ(ctl2.Wait(20), 1);
  EXPECT_NE(ReadText(dir + "/ctl2.log").find("agent99/cert.pem"), std::string::npos) << ReadText(dir + "/ctl2.log");
}

}  // namespace
}  // namespace swarm::test
