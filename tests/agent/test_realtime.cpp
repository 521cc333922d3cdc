// Real-time multi-process runs: paper mission 1 with three agent processes at 100 Hz, clean
// shutdown, mission validation over DDS, CLI errors, Discovery Server and UDP-only profile,
// the participant id choice. Domains 50-54.
#include <fastdds/rtps/common/PortParameters.h>
#include <gtest/gtest.h>

#include "agent_harness.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::test {
namespace {

core::Mission LoadMission(const std::string& path) { return core::ParseMissionText(ReadText(path)); }

double IdealRms(const core::Mission& m, int id) {
  // The in-process ideal: every step delivered, no latency (sim::DeliveryModel defaults).
  static std::map<std::string, sim::SimResult> cache;
  auto it = cache.find(m.name);
  if (it == cache.end()) {
    sim::SimOptions o;
    o.record = false;
    it = cache.emplace(m.name, sim::Simulation(m, o).Run()).first;
  }
  for (const auto& a : it->second.metrics.agents) {
    if (a.id == id) return a.rms_m;
  }
  return NAN;
}

TEST(AgentRealtime, PaperMission1ThreeProcessesHoldTheFormation) {
  const int domain = 50;
  Swarm swarm(domain, TestDir("realtime_mission1"));
  Watcher watch(domain);
  const std::string mission_file = Src("missions/paper_mission1.json");
  const core::Mission m = LoadMission(mission_file);
  for (int id : m.AgentIds()) swarm.StartAgent(id);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30)) << "agents did not announce";
  const auto mid = swarm.StartMission(mission_file, 2);
  ASSERT_TRUE(watch.WaitMissionTime(m.AgentIds(), m.duration_s + 0.3, m.duration_s + 40, mid))
      << "mission did not run to its end";

  // Shutdown: SIGTERM ends every agent within a second and leaves nothing in /dev/shm.
  const auto shm = swarm.ShmFiles();
  const double stop_s = swarm.StopAll(5.0);
  EXPECT_GE(stop_s, 0.0) << "an agent had to be killed";
  EXPECT_LT(stop_s, 1.0) << "agents took " << stop_s << " s to stop";
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0) << "agent " << id;
  for (const auto& f : LeftoverShm(shm)) ADD_FAILURE() << "left behind: " << f;

  // Formation: steady-state RMS against the leader's recorded truth (MATH.md §9 window).
  const auto L = agent::ReadRecord(swarm.Record(m.leader_id));
  for (const auto& slot : m.slots) {
    const auto F = agent::ReadRecord(swarm.Record(slot.id));
    const auto e = FormationErrors(F, L, slot.offset_m, slot.dz_m, m.steady_from_s, m.duration_s);
    ASSERT_GT(e.size(), 1000U) << "agent " << slot.id;
    const double rms = Rms(e), ideal = IdealRms(m, slot.id);
    const auto st = ReadJson(swarm.Stats(slot.id));
    std::printf(
        "agent %d: steady RMS %.2f mm (ideal in-process %.2f mm), max %.2f mm; overruns %llu, "
        "deadline misses %llu, latency p50 %.0f us p99 %.0f us\n",
        slot.id, rms * 1e3, ideal * 1e3, MaxOf(e) * 1e3, st["loop_overruns"].get<unsigned long long>(),
        st["deadline_misses"].get<unsigned long long>(), st["latency_us"]["p50"].get<double>(),
        st["latency_us"]["p99"].get<double>());
    // Tolerances from the issue: within 2x the in-process ideal, and <= 20 mm.
    EXPECT_LE(rms, 2.0 * ideal) << "agent " << slot.id;
    EXPECT_LE(rms, 0.020) << "agent " << slot.id;
    // Stopping everyone at once may end the leader first; only losses in flight count.
    for (const auto& ev : st["leader_loss_events"]) {
      EXPECT_GT(ev["t_s"].get<double>(), m.duration_s) << "agent " << slot.id << " lost its leader in flight";
    }
    EXPECT_EQ(
        st["leader_non_finite"].get<int>() + st["leader_implausible"].get<int>() + st["leader_out_of_order"].get<int>(),
        0);
  }
}

TEST(AgentRealtime, InvalidMissionOverDdsIsRejectedWithItsPathAndTheAgentKeepsFlying) {
  const int domain = 51;
  Swarm swarm(domain, TestDir("realtime_bad_mission"));
  Watcher watch(domain);
  const std::string good = Src("missions/paper_mission1.json");
  auto j = nlohmann::json::parse(ReadText(good));
  j["formation"]["slots"][1]["id"] = 1;  // duplicate slot id
  const std::string bad = swarm.dir() + "/bad_mission.json";
  std::ofstream(bad) << j.dump(2);

  swarm.StartAgent(0);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.count(0) != 0; }, 30));
  swarm.StartCtl("ctl_good", {"mission", good, "--start-in", "0.5", "--mission-id", "1001"});
  ASSERT_TRUE(watch.WaitMissionTime({0}, 1.0, 30));
  swarm.StartCtl("ctl_bad", {"mission", bad, "--no-validate", "--mission-id", "1002"});
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.count(0) && a.at(0).missions_rejected >= 1; }, 30))
      << "the invalid mission was not reported in health";
  const dds::AgentHealth h = watch.Agents().at(0);
  EXPECT_EQ(h.mission_id, 1001U) << "the agent must keep the mission it had";
  EXPECT_EQ(h.status, core::AgentStatus::kFlying);
  EXPECT_NE(h.last_error.find("/formation/slots/1/id"), std::string::npos) << h.last_error;
  swarm.StopAll(5.0);
  const std::string log = ReadText(swarm.dir() + "/agent0.log");
  EXPECT_NE(log.find("rejected mission 1002 (path '/formation/slots/1/id'"), std::string::npos) << log;
}

TEST(AgentCommand, PromoteThenLandAll) {
  const int domain = 56;
  Swarm swarm(domain, TestDir("commands"));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission1.json");
  const core::Mission m = core::ParseMissionText(ReadText(file));
  const auto mid = FlyMission(swarm, watch, file, 3.0);
  ASSERT_NE(mid, 0U) << "the swarm did not announce or start the mission";
  // Promote agent 2: it takes over the trajectory, 0 and 1 re-slot on it.
  Proc& promote = swarm.StartCtl("ctl_promote", {"command", "promote", "--target", "2"});
  ASSERT_EQ(promote.Wait(30), 0) << ReadText(promote.log());
  EXPECT_TRUE(watch.WaitFor(
      [](const auto& a) {
        return a.count(0) && a.count(1) && a.count(2) && a.at(2).role == core::AgentRole::kLeader &&
               a.at(0).role == core::AgentRole::kFollower && a.at(0).leader_id == 2 && a.at(1).leader_id == 2;
      },
      10))
      << "promotion by command did not take effect";
  Proc& land = swarm.StartCtl("ctl_land", {"command", "land", "--target", "all"});
  ASSERT_EQ(land.Wait(30), 0) << ReadText(land.log());
  // swarm_ctl waited for every announced agent's command reader before writing.
  EXPECT_NE(ReadText(land.log()).find("sent to 3 agents"), std::string::npos) << ReadText(land.log());
  EXPECT_TRUE(watch.WaitFor(
      [](const auto& a) {
        for (int id : {0, 1, 2}) {
          if (!a.count(id)) return false;
          const auto st = a.at(id).status;
          if (st != core::AgentStatus::kLanding && st != core::AgentStatus::kLanded) return false;
        }
        return true;
      },
      10))
      << "land --target all did not reach every agent";
  swarm.StopAll(5.0);
  for (const auto& [id, rc] : swarm.exit_codes()) EXPECT_EQ(rc, 0) << "agent " << id;
}

TEST(AgentCli, BadFlagsExitWithCode2) {
  const std::string dir = TestDir("cli");
  const std::vector<std::vector<std::string>> cases = {
      {Bin("swarm_agent")},                                 // --id missing
      {Bin("swarm_agent"), "--id", "1", "--rate-hz", "0"},  // out of range
      {Bin("swarm_agent"), "--id", "1", "--mode", "warp"},  // not a mode
      {Bin("swarm_agent"), "--id", "1", "--bogus"},         // unknown flag
      {Bin("swarm_agent"), "--id", "1", "--profile", "/nonexistent.xml"},
      {Bin("swarm_ctl"), "command", "explode"},
      {Bin("swarm_ctl"), "mission"},
  };
  int i = 0;
  for (const auto& argv : cases) {
    Proc p(argv, dir + "/case" + std::to_string(i++) + ".log");
    EXPECT_EQ(p.Wait(20.0), 2) << argv.back();
  }
}

TEST(AgentDiscovery, DiscoveryServerClients) {
  const int domain = 52;
  const std::string port = "24052";
  Swarm swarm(domain, TestDir("discovery_server"));
  Proc server({"/usr/bin/fastdds", "discovery", "-i", "0", "-l", "127.0.0.1", "-p", port},
              swarm.dir() + "/discovery_server.log");
  const std::vector<std::string> ds = {"--discovery-server", "127.0.0.1:" + port};
  swarm.StartAgent(0, ds);
  swarm.StartAgent(1, ds);
  // The watcher is a client too: with a Discovery Server nobody is found by multicast.
  dds::ParticipantOptions o;
  o.domain_id = domain;
  o.discovery_server = "127.0.0.1:" + port;
  Watcher watch(domain, "", o);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 2; }, 30)) << "no announce through the server";
  std::vector<std::string> args = {"mission", Src("missions/paper_mission1.json"), "--start-in", "1"};
  args.insert(args.end(), ds.begin(), ds.end());
  swarm.StartCtl("ctl_mission", args);
  EXPECT_TRUE(watch.WaitFor([](const auto& a) { return a.count(1) && a.at(1).leader_accepted > 200; }, 40))
      << "the follower did not get its leader's samples through Discovery Server discovery";
  swarm.StopAll(5.0);
  server.Signal(SIGINT);
  if (server.Wait(5.0) < 0) server.Signal(SIGKILL);
}

TEST(AgentDiscovery, UdpOnlyProfileUsesNoSharedMemory) {
  const int domain = 53;
  Swarm swarm(domain, TestDir("udp_only"));
  const std::string profile = std::string(SWARM_BINARY_DIR) + "/dds/profiles/udp_only.xml";
  const std::vector<std::string> prof = {"--profile", profile};
  swarm.StartAgent(0, prof);
  swarm.StartAgent(1, prof);
  Watcher watch(domain, profile);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 2; }, 30));
  std::vector<std::string> args = {"mission", Src("missions/paper_mission1.json"), "--start-in", "1"};
  args.insert(args.end(), prof.begin(), prof.end());
  swarm.StartCtl("ctl_mission", args);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.count(1) && a.at(1).leader_accepted > 200; }, 40))
      << "the follower did not get its leader's samples over UDP";
  const auto shm = swarm.ShmFiles();
  for (const auto& f : shm) ADD_FAILURE() << "UDP-only agent maps shared memory: " << f;
  swarm.StopAll(5.0);
}

TEST(AgentDiscovery, ParticipantIdSkipsPortsThatALiveOrKilledListenerHolds) {
  // docs/agents.md "Restarts and shared memory": a participant does not take the id of a
  // killed one (its shared-memory lock file left behind) nor of a live one, and takes the id
  // of one that left cleanly.
  const int domain = 54;
  const eprosima::fastrtps::rtps::PortParameters port;  // Fast DDS's defaults, as the agents'
  auto lock_file = [&](int id, bool user) {
    const auto meta = port.getUnicastPort(static_cast<std::uint32_t>(domain), static_cast<std::uint32_t>(id));
    return "/dev/shm/fastrtps_port" + std::to_string(user ? meta + 1 : meta) + "_el";
  };
  // What a killed process leaves: the lock file of one port of id 0 and of the other of id 1.
  const std::vector<std::string> left = {lock_file(0, false), lock_file(1, true)};
  CleanZombieShm(TestDir("participant_id") + "/shm_clean.log");
  for (const auto& f : left) std::ofstream(f).put('\n');
  struct RemoveAtEnd {
    const std::vector<std::string>& files;
    ~RemoveAtEnd() {
      for (const auto& f : files) std::remove(f.c_str());
    }
  } remove_at_end{left};

  dds::ParticipantOptions o;
  o.domain_id = domain;
  auto a = std::make_unique<dds::Participant>(o);
  EXPECT_EQ(a->participant_id(), 2);
  EXPECT_EQ(a->skipped_participant_ids(), (std::vector<int>{0, 1}));
  EXPECT_EQ(dds::ParticipantIdText(*a),
            " (id 2 asked; ids 0-1 skipped: shared-memory port locked or left by a killed process)");
  EXPECT_TRUE(std::filesystem::exists(lock_file(2, false))) << "Fast DDS did not open id 2's ports";
  auto b = std::make_unique<dds::Participant>(o);  // a is live: its lock is held
  EXPECT_EQ(b->participant_id(), 3);
  a.reset();  // a clean exit removes its lock files: id 2 is free again
  EXPECT_FALSE(std::filesystem::exists(lock_file(2, false)));
  dds::Participant c(o);
  EXPECT_EQ(c.participant_id(), 2);
  for (const auto& f : left) EXPECT_TRUE(std::filesystem::exists(f)) << f << " was touched";
}

}  // namespace
}  // namespace swarm::test
