// DDS Security with agent hosts (docs/security.md "Host identities", docs/agents.md "Agent
// hosts"): a host identity made by make_pki.sh --host host0=0-1 flies a secured mission with
// a standalone agent; it cannot write the state of an agent it does not grant; a secured host
// of several agents must name its identity; make_pki.sh's --host grants and argument checks.
// Domains 87-89 (test_security.cpp: 80-86).
#include <gtest/gtest.h>

#include <algorithm>
#include <mutex>

#include "security_harness.hpp"

namespace swarm::test {
namespace {

// (a) A host of agents 0 and 1 under the host identity host0 and a standalone agent 2 under
// agent2 fly mission 1 secured with the bounds of SecureSwarm.PaperMission1FliesWithSecurityOn:
// the leader's state reaches follower 1 inside the host's participant and follower 2 across
// processes, both through the access-controlled, encrypted state topic.
TEST(SecureHosts, HostIdentityFliesMission1WithAStandaloneAgent) {
  const int domain = 87;
  const std::string file = Src("missions/paper_mission1.json");
  const core::Mission m = LoadMission(file);
  Swarm swarm(domain, TestDir("secure_host_mission1"));
  Watcher watch(domain, "", SecureOptions("server"));
  swarm.StartHost({0, 1}, SecureArgs("host0"));
  swarm.StartAgent(2, SecureArgs());
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 40))
      << "the secured host and agent did not announce to the secured watcher; " << Seen(watch);
  const auto mid = swarm.StartMission(file, 2, SecureArgs());
  ASSERT_TRUE(watch.WaitMissionTime(m.AgentIds(), m.duration_s + 0.3, m.duration_s + 40, mid))
      << "the secured mission did not run to its end; " << Seen(watch);
  for (const auto& [id, h] : watch.Agents()) EXPECT_EQ(h.mission_id, mid) << "agent " << id;
  const auto shm = swarm.ShmFiles();
  EXPECT_GE(swarm.StopAll(5.0), 0.0) << "a process had to be killed";
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0) << (id == 0 ? "the host" : "agent 2");
  for (const auto& f : LeftoverShm(shm)) ADD_FAILURE() << "left behind: " << f;
  ExpectMission1Formation(swarm, m, "secured host");
}

// (b) host0 grants agents 0 and 1. Started with --ids 0-2 the host cannot create agent 2's
// state writer: Fast DDS's access control refuses it locally, and the host stops at its start
// (exit code 1) with an error naming the topic and the identity, rather than flying without
// agent 2. No secured subscriber of swarm/agent/2/state receives anything or matches any writer,
// neither from that host, nor from host0's certificate with the access-control plugin left out
// (the subscriber checks the writer's signed permissions). Positive controls, before that last
// check: the same host with --ids 0-1 runs and its agent 0's state is received; agent 2's own
// identity writes swarm/agent/2/state and the same subscriber receives it.
TEST(SecureHosts, HostCannotWriteTheStateOfAnAgentItsIdentityDoesNotGrant) {
  const int domain = 88;
  const std::string dir = TestDir("secure_host_refused");
  // What the subscriber's participant saw come and go, and its handshakes: the positive control
  // below waits on these events and, if it fails, says which stage did not happen. Declared
  // before the participant, so that its callbacks never outlive them.
  struct Seen {
    std::mutex mu;
    std::vector<std::string> alive, gone;
    int authorized = 0, refused = 0;
  } seen;
  auto ro = SecureOptions("server");
  ro.domain_id = domain;
  ro.name = "state_reader";
  dds::Participant reader(ro);
  reader.OnParticipantChange([&seen](const std::string& name, bool alive) {
    std::lock_guard<std::mutex> lock(seen.mu);
    (alive ? seen.alive : seen.gone).push_back(name);
  });
  reader.OnAuthentication([&seen](const std::string&, bool ok) {
    std::lock_guard<std::mutex> lock(seen.mu);
    ++(ok ? seen.authorized : seen.refused);
  });
  auto count = [&seen](const std::vector<std::string> Seen::*list, const std::string& name) {
    std::lock_guard<std::mutex> lock(seen.mu);
    const auto& v = seen.*list;
    return std::count(v.begin(), v.end(), name);
  };
  auto wait_until = [](auto done, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!done() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return done();
  };
  const dds::StateTiming timing{};  // the agents' defaults: QoS that would match theirs
  Counting<idl::AgentState> s2(reader, dds::StateTopic(2), dds::StateReaderQos(dds::Mode::kRealtime, timing));
  Counting<idl::AgentState> s0(reader, dds::StateTopic(0), dds::StateReaderQos(dds::Mode::kRealtime, timing));
  Swarm swarm(domain, dir);

  {
    Proc& host = swarm.StartHost({0, 1, 2}, SecureArgs("host0"));
    EXPECT_EQ(host.Wait(30), 1) << "a host whose identity does not grant one of its agents should not start";
    const std::string log = ReadText(dir + "/host0.log");
    EXPECT_NE(log.find("swarm_agent --ids 0,1,2: cannot create a data writer on 'swarm/agent/2/state'"),
              std::string::npos)
        << log;
    EXPECT_NE(log.find("identity 'host0' may not publish it"), std::string::npos) << log;
    EXPECT_NE(log.find("host0/permissions.p7s"), std::string::npos) << log;
    std::ofstream(dir + "/host0_refused.log") << log;  // host0.log is the next host's
  }
  EXPECT_EQ(s2.n.load(), 0) << "a subscriber received agent 2's state from host0";
  EXPECT_EQ(s2.r->matched(), 0);

  {
    // The same check in this process: host0's identity may write agents 0's and 1's state,
    // not agent 2's.
    auto o = SecureOptions("host0");
    o.domain_id = domain;
    o.name = "host0_in_test";
    dds::Participant p(o);
    try {
      dds::Writer<idl::AgentState> w(p, dds::StateTopic(2), "", dds::StateWriterQos(dds::Mode::kRealtime, timing));
      ADD_FAILURE() << "host0's identity created a writer on agent 2's state";
    } catch (const dds::DdsError& e) {
      EXPECT_NE(std::string(e.what()).find("'swarm/agent/2/state'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("'host0'"), std::string::npos) << e.what();
    }
    for (int id : {0, 1}) {
      EXPECT_NO_THROW(
          dds::Writer<idl::AgentState>(p, dds::StateTopic(id), "", dds::StateWriterQos(dds::Mode::kRealtime, timing)))
          << "host0 may write agent " << id << "'s state";
    }
  }
  // Positive controls (before the modified binary below: they show that this subscriber
  // matches and receives what is granted). First the refused host and host0_in_test are gone
  // from the subscriber's view (a clean exit removes a participant at once; otherwise its
  // 3 s lease): the next host has the same identity and a new participant.
  auto seen_now = [&](const std::string& name) { return count(&Seen::alive, name) > count(&Seen::gone, name); };
  EXPECT_TRUE(wait_until([&] { return !seen_now("swarm_host_0_2") && !seen_now("host0_in_test"); }, 10))
      << "the refused host or host0_in_test still seen by the subscriber";
  const int authorized_before = [&] {
    std::lock_guard<std::mutex> lock(seen.mu);
    return seen.authorized;
  }();
  swarm.StartHost({0, 1}, SecureArgs("host0"));
  // Which stage of the match did not happen, if it fails: discovery, the handshake, or SEDP.
  const bool discovered = wait_until([&] { return count(&Seen::alive, "swarm_host_0_1") > 0; }, 30);
  const bool authorized = wait_until(
      [&] {
        std::lock_guard<std::mutex> lock(seen.mu);
        return seen.authorized > authorized_before;
      },
      30);
  const bool matched = wait_until([&] { return s0.r->matched() > 0; }, 30);
  const int refused = [&] {
    std::lock_guard<std::mutex> lock(seen.mu);
    return seen.refused;
  }();
  EXPECT_TRUE(discovered && authorized && matched)
      << "the host of 0-1 under host0: participant discovered " << discovered << ", authenticated " << authorized
      << " (refused handshakes " << refused << "), state writer of agent 0 matched " << matched;
  auto wait_for = [](const std::atomic<int>& n, int at_least, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (n.load() < at_least && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return n.load() >= at_least;
  };
  EXPECT_TRUE(wait_for(s0.n, 50, 30)) << "the host of 0-1 under host0 did not deliver agent 0's state: " << s0.n.load()
                                      << " samples; see " << dir << "/host0.log";
  {
    auto o = SecureOptions("agent2");
    o.domain_id = domain;
    o.name = "agent2_in_test";
    dds::Participant p(o);
    dds::Writer<idl::AgentState> w(p, dds::StateTopic(2), "", dds::StateWriterQos(dds::Mode::kRealtime, timing));
    for (int i = 0; i < 500 && s2.n.load() < 20; ++i) {
      idl::AgentState st;
      st.agent_id(2);
      st.seq(static_cast<std::uint32_t>(i));
      w.Write(st);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_GE(s2.n.load(), 20) << "positive control: agent 2's identity reaches the subscriber of its state";
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const int granted = s2.n.load();
  // A modified binary: host0's certificate without the access-control plugin.
  EXPECT_EQ(WriteWithoutAccessControl(domain, "host0", dds::StateTopic(2), 2, 300), 0)
      << "a writer without a grant matched the secured subscriber of agent 2's state";
  EXPECT_EQ(s2.n.load(), granted) << "a subscriber received agent 2's state from host0's certificate";
  EXPECT_GE(swarm.StopAll(5.0), 0.0);
  EXPECT_EQ(swarm.exit_codes().at(0), 0);
}

// (c) A secured host of several agents must name its identity: there is no agent<N> that
// would be right for all of them. A CLI error (exit code 2) before any DDS entity.
TEST(SecureHosts, HostWithoutSecurityIdentityIsACliError) {
  const std::string dir = TestDir("secure_host_cli");
  Proc p({Bin("swarm_agent"), "--ids", "0-1", "--domain", "89", "--security-dir", Pki::Dir()}, dir + "/host.log");
  EXPECT_EQ(p.Wait(20), 2);
  const std::string log = ReadText(dir + "/host.log");
  EXPECT_NE(log.find("needs --security-identity"), std::string::npos) << log;
}

// make_pki.sh --host: the grant is each state topic of IDS plus what every agent has (the
// subscriptions exactly agent<N>'s), running it again changes nothing, and bad names and ids
// are refused with exit code 2 and a message. No DDS.
TEST(MakePkiHosts, HostGrantsAndBadArguments) {
  const std::string dir = TestDir("make_pki_hosts");
  auto run = [&](const std::vector<std::string>& args, const std::string& log) {
    std::vector<std::string> argv = {"/bin/bash", Src("scripts/make_pki.sh"), dir + "/pki"};
    argv.insert(argv.end(), args.begin(), args.end());
    Proc p(argv, dir + "/" + log);
    return p.Wait(120);
  };
  ASSERT_EQ(run({"--agents", "0", "--host", "h1=3,5-6"}, "ok.log"), 0) << ReadText(dir + "/ok.log");
  const std::string host = ReadText(dir + "/pki/h1/permissions.xml");
  const std::string agent = ReadText(dir + "/pki/agent0/permissions.xml");
  EXPECT_NE(
      host.find(
          "<publish>\n          <topics>"
          "<topic>swarm/agent/3/state</topic><topic>rt/swarm/agent_3/pose</topic><topic>rt/swarm/agent_3/odom</topic>"
          "<topic>swarm/agent/5/state</topic><topic>rt/swarm/agent_5/pose</topic><topic>rt/swarm/agent_5/odom</topic>"
          "<topic>swarm/agent/6/state</topic><topic>rt/swarm/agent_6/pose</topic><topic>rt/swarm/agent_6/odom</topic>"
          "<topic>swarm/announce</topic><topic>swarm/clock_ack</topic><topic>swarm/timesync/request</topic>"
          "<topic>swarm/host_states</topic><topic>rt/tf</topic></topics>\n        </publish>"),
      std::string::npos)
      << host;
  EXPECT_NE(host.find("<subject_name>CN=h1,O=quadswarm</subject_name>"), std::string::npos) << host;
  auto subscribe = [](const std::string& doc) { return doc.substr(doc.find("<subscribe>")); };
  EXPECT_EQ(subscribe(host).substr(0, subscribe(host).find("</subscribe>")),
            subscribe(agent).substr(0, subscribe(agent).find("</subscribe>")));
  const std::string cert = ReadText(dir + "/pki/h1/cert.pem"), signed_doc = ReadText(dir + "/pki/h1/permissions.p7s");
  ASSERT_EQ(run({"--agents", "0", "--host", "h1=3,5-6"}, "again.log"), 0);
  EXPECT_EQ(ReadText(dir + "/pki/h1/cert.pem"), cert) << "idempotent: the certificate is kept";
  EXPECT_EQ(ReadText(dir + "/pki/h1/permissions.p7s"), signed_doc) << "idempotent: the signed permissions are kept";
  EXPECT_EQ(ReadText(dir + "/again.log").find("signed"), std::string::npos) << ReadText(dir + "/again.log");

  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--host", "agent3=1"}, "clashes with the agent identities"},
      {{"--host", "server=1"}, "clashes with the fixed name 'server'"},
      {{"--host", "ctl=1"}, "clashes with the fixed name 'ctl'"},
      {{"--host", "extra_ca=1"}, "clashes with the fixed name 'extra_ca'"},
      {{"--host", "0h=1"}, "bad --host name '0h'"},
      {{"--host", "h1"}, "expected NAME=IDS"},
      {{"--host", "h1=3-1"}, "bad range '3-1' in --host h1"},
      {{"--host", "h1=70000"}, "out of range 0..65535 in --host h1"},
      {{"--host", "h1=x"}, "bad --host h1 'x'"},
      {{"--host", "h1=1", "--host", "h1=2"}, "--host 'h1' given twice"},
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const std::string log = "bad" + std::to_string(i) + ".log";
    EXPECT_EQ(run(bad[i].first, log), 2) << bad[i].second;
    EXPECT_NE(ReadText(dir + "/" + log).find(bad[i].second), std::string::npos) << ReadText(dir + "/" + log);
  }
}

}  // namespace
}  // namespace swarm::test
