// Faults with real processes (ARCHITECTURE.md "Faults the design expects"): kill -9 of the
// leader under each leader-loss policy, a follower joining 5 s late, and a rogue publisher on
// the leader's state topic. Domains 60-64.
#include <gtest/gtest.h>

#include <atomic>
#include <limits>
#include <thread>

#include "../common/announces.hpp"
#include "agent_harness.hpp"

namespace swarm::test {
namespace {

constexpr double kPeriod_s = 0.01;  // --rate-hz 100
constexpr double kDeadline_s = 3 * kPeriod_s;
constexpr double kLease_s = 50 * kPeriod_s;  // the agent's default --lease-periods

struct KillRun {
  core::Mission mission;
  std::unique_ptr<Swarm> swarm;
  double kill_t_s = 0.0;  // mission time when the leader was killed (as announced, approx.)
};

/// Flies paper mission 1 with the given policy, kill -9 the leader at t >= kill_at_s, keeps
/// the followers running until t >= kill_at_s + run_after_s, then stops them.
KillRun FlyAndKillLeader(int domain, const std::string& policy, double kill_at_s, double run_after_s) {
  KillRun r;
  r.swarm = std::make_unique<Swarm>(domain, TestDir("kill_leader_" + policy));
  Swarm& swarm = *r.swarm;
  CleanZombieShm(swarm.dir() + "/shm_clean_before.log");
  const std::string file = MissionVariant("missions/paper_mission1.json", swarm.dir(), "mission.json",
                                          {{"on_leader_loss", "\"" + policy + "\""}});
  r.mission = core::ParseMissionText(ReadText(file));
  Watcher watch(domain);
  for (int id : r.mission.AgentIds()) swarm.StartAgent(id);
  EXPECT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30));
  const auto mid = swarm.StartMission(file, 2);
  EXPECT_TRUE(watch.WaitMissionTime({0}, kill_at_s, 60, mid));
  swarm.agent(0).Signal(SIGKILL);
  swarm.agent(0).Wait(5.0);
  r.kill_t_s = kill_at_s;
  EXPECT_TRUE(watch.WaitMissionTime({1, 2}, kill_at_s + run_after_s, run_after_s + 30, mid));
  swarm.StopAll(5.0);
  // The killed leader's segments are zombies now; Fast DDS's own tool removes them.
  CleanZombieShm(swarm.dir() + "/shm_clean_after.log");
  for (const auto& [id, rc] : swarm.exit_codes()) {
    if (id != 0) {
      EXPECT_EQ(rc, 0) << "agent " << id;
    }
  }
  return r;
}

/// Checks each follower's first leader-loss event: detected within 3 periods + the lease of
/// the leader's last sample, and never after flying an estimate older than the deadline.
std::vector<nlohmann::json> CheckDetection(const KillRun& r) {
  std::vector<nlohmann::json> events;
  for (int id : {1, 2}) {
    const auto st = ReadJson(r.swarm->Stats(id));
    EXPECT_GE(st["leader_losses"].get<int>(), 1) << "agent " << id << " did not detect the loss";
    if (st["leader_loss_events"].empty()) {
      events.emplace_back();
      continue;
    }
    const auto& ev = st["leader_loss_events"][0];
    const double delay = ev["t_s"].get<double>() - ev["last_leader_sample_t_s"].get<double>();
    std::printf("agent %d: leader loss (%s) %.1f ms after the leader's last sample -> %s\n", id,
                ev["cause"].get<std::string>().c_str(), delay * 1e3, ev["status"].get<std::string>().c_str());
    // Committed (policy applied) within 3 periods + the lease; t_s is a control step (1 ms).
    EXPECT_LE(delay, 3 * kPeriod_s + kLease_s + 0.001 + 1e-9) << "agent " << id;
    // hold_t_s is the first step that no longer flew the leader estimate: the last one flown
    // was at most one deadline old, so this is at most one control step (1 ms) later.
    const double hold = ev["hold_t_s"].get<double>() - ev["last_leader_sample_t_s"].get<double>();
    std::printf("agent %d: holding %.1f ms after the leader's last sample\n", id, hold * 1e3);
    EXPECT_LE(hold, kDeadline_s + 0.001 + 1e-9) << "agent " << id << " flew a stale estimate past the deadline";
    EXPECT_LE(ev["hold_t_s"].get<double>(), ev["t_s"].get<double>()) << "agent " << id;
    EXPECT_GT(ev["last_leader_sample_t_s"].get<double>(), r.kill_t_s - 1.0);
    events.push_back(ev);
  }
  return events;
}

TEST(AgentLeaderLoss, PromoteReformsOnTheNextFollower) {
  const KillRun r = FlyAndKillLeader(60, "promote", 8.0, 12.0);
  const auto ev = CheckDetection(r);
  ASSERT_EQ(ev.size(), 2U);
  // Slot order: agent 1 takes over, agent 2 re-slots on it.
  const auto s1 = ReadJson(r.swarm->Stats(1)), s2 = ReadJson(r.swarm->Stats(2));
  EXPECT_EQ(s1["role"], "leader");
  EXPECT_EQ(s2["role"], "follower");
  EXPECT_EQ(s2["leader_id"], 1);
  const double t_loss = ev[1].value("t_s", r.kill_t_s);
  const auto L = agent::ReadRecord(r.swarm->Record(1));
  const auto F = agent::ReadRecord(r.swarm->Record(2));
  const core::SlotSpec* a = r.mission.SlotOf(1);
  const core::SlotSpec* b = r.mission.SlotOf(2);
  const auto e = FormationErrors(F, L, b->offset_m - a->offset_m, b->dz_m - a->dz_m, t_loss + 10.0);
  ASSERT_GT(e.size(), 100U);
  std::printf("after promotion: max error from t_loss + 10 s: %.1f mm (RMS %.1f mm)\n", MaxOf(e) * 1e3, Rms(e) * 1e3);
  EXPECT_LT(MaxOf(e), 0.05) << "formation not re-formed within 10 s";
}

TEST(AgentLeaderLoss, HoverHoldsWhereTheFollowersWere) {
  const KillRun r = FlyAndKillLeader(61, "hover", 8.0, 8.0);
  const auto ev = CheckDetection(r);
  for (int id : {1, 2}) {
    const auto st = ReadJson(r.swarm->Stats(id));
    EXPECT_EQ(st["status"], "hovering") << "agent " << id;
    const auto rows = agent::ReadRecord(r.swarm->Record(id));
    ASSERT_FALSE(rows.empty());
    // From the first step that stopped following the silent leader.
    const double t_loss = ev[static_cast<std::size_t>(id - 1)].value("hold_t_s", r.kill_t_s);
    // Where it was when it lost its leader ...
    core::Vec3 p_loss = rows.front().s.p_W;
    for (const auto& row : rows) {
      if (row.s.t_s <= t_loss) p_loss = row.s.p_W;
    }
    const auto& last = rows.back().s;
    std::printf("agent %d: %.3f m from where it lost its leader, speed %.3f m/s\n", id, (last.p_W - p_loss).norm(),
                last.v_W.norm());
    // ... is where it holds (it brakes from ~3 m/s, then returns to the hold point).
    EXPECT_LT((last.p_W - p_loss).norm(), 0.10) << "agent " << id;
    EXPECT_LT(last.v_W.norm(), 0.10) << "agent " << id;
    EXPECT_EQ(last.status, core::AgentStatus::kHovering);
  }
}

TEST(AgentLeaderLoss, LandBringsTheFollowersDown) {
  const KillRun r = FlyAndKillLeader(62, "land", 8.0, 9.0);
  CheckDetection(r);
  for (int id : {1, 2}) {
    const auto st = ReadJson(r.swarm->Stats(id));
    EXPECT_EQ(st["status"], "landed") << "agent " << id;
    const auto rows = agent::ReadRecord(r.swarm->Record(id));
    ASSERT_FALSE(rows.empty());
    EXPECT_LT(rows.back().s.p_W.z(), 0.10) << "agent " << id;
  }
}

TEST(AgentLeaderLoss, PromotionSkipsAFollowerThatIsGone) {
  const int domain = 65;
  Swarm swarm(domain, TestDir("promote_skips_lost"));
  CleanZombieShm(swarm.dir() + "/shm_clean_before.log");
  const std::string file =
      MissionVariant("missions/paper_mission1.json", swarm.dir(), "mission.json", {{"on_leader_loss", "\"promote\""}});
  Watcher watch(domain);
  for (int id : {0, 1, 2}) swarm.StartAgent(id);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30));
  const auto mid = swarm.StartMission(file, 1);
  ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2}, 2.0, 40, mid));
  swarm.agent(1).Signal(SIGKILL);  // the first in slot order
  // Agent 2 learns that 1 is gone when 1's participant lease (3 s) expires.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (ReadText(swarm.dir() + "/agent2.log").find("agent 1 left") == std::string::npos) {
    ASSERT_LT(std::chrono::steady_clock::now(), until) << "agent 2 never noticed that agent 1 left";
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  swarm.agent(0).Signal(SIGKILL);
  EXPECT_TRUE(watch.WaitFor([](const auto& a) { return a.count(2) && a.at(2).role == core::AgentRole::kLeader; }, 10))
      << "agent 2 did not take over";
  swarm.StopAll(5.0);
  CleanZombieShm(swarm.dir() + "/shm_clean_after.log");
  const auto st = ReadJson(swarm.Stats(2));
  ASSERT_FALSE(st["leader_loss_events"].empty());
  EXPECT_EQ(st["leader_loss_events"][0]["new_leader"], 2) << "promotion went to the lost agent 1 first";
  EXPECT_EQ(st["leader_losses"], 1);
}

// A leader that announces itself but whose state never arrives (its state writer not matched
// yet, as when endpoint discovery is slow on a lossy link) is waited for, not declared lost by
// the 3 s no-sample timeout; once its announces stop too, the timeout commits the loss. The
// "leader" here is this test process announcing agent 0 flying the mission, with no state topic.
TEST(AgentLeaderLoss, AnnouncingLeaderWithoutStateIsAwaitedThenLostWhenSilent) {
  const int domain = 66;
  Swarm swarm(domain, TestDir("announcing_leader"));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission1.json");
  swarm.StartAgent(1);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.count(1) > 0; }, 30));
  const auto mid = swarm.StartMission(file, 1);
  auto w = std::make_unique<dds::Writer<idl::AgentAnnounce>>(watch.participant(), std::string(dds::kAnnounceTopic), "",
                                                             dds::AnnounceWriterQos());
  std::atomic<bool> stop{false};
  std::thread announcer([&] {
    while (!stop.load()) {
      idl::AgentAnnounce msg = dds::ToIdl(testannounce::Flying(0, core::AgentRole::kLeader, mid, "paper-mission-1"));
      w->Write(msg);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  // Past the 3 s grace, twice over: still waiting (no loss), holding its start.
  const bool reached = watch.WaitMissionTime({1}, 7.0, 40, mid);
  const dds::AgentHealth waiting = watch.Agents().at(1);
  stop.store(true);
  announcer.join();
  ASSERT_TRUE(reached) << "agent 1 did not fly the mission to t = 7 s";
  EXPECT_EQ(waiting.leader_losses, 0U) << "a leader that announces itself was declared lost";
  EXPECT_EQ(waiting.role, core::AgentRole::kFollower);
  // Silent now: lost by the timeout within the grace (3 s) of its last announce, plus a margin.
  EXPECT_TRUE(watch.WaitFor([](const auto& a) { return a.count(1) && a.at(1).leader_losses >= 1; }, 8))
      << "the silent leader was never declared lost";
  swarm.StopAll(5.0);
  const auto st = ReadJson(swarm.Stats(1));
  ASSERT_FALSE(st["leader_loss_events"].empty());
  EXPECT_EQ(st["leader_loss_events"][0]["cause"], "timeout");
  EXPECT_GT(st["leader_loss_events"][0]["t_s"].get<double>(), 7.0);
  EXPECT_NE(ReadText(swarm.dir() + "/agent1.log").find("but it announces itself"), std::string::npos);
}

TEST(AgentLateJoiner, FollowerStarted5sLateGetsTheMissionAndConverges) {
  const int domain = 63;
  Swarm swarm(domain, TestDir("late_joiner"));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission1.json");
  const core::Mission m = core::ParseMissionText(ReadText(file));
  swarm.StartAgent(0);
  swarm.StartAgent(1);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 2; }, 30));
  const auto mid = swarm.StartMission(file, 1);
  ASSERT_TRUE(watch.WaitMissionTime({0, 1}, 5.0, 40, mid));
  swarm.StartAgent(2);
  ASSERT_TRUE(watch.WaitFor(
      [](const auto& a) { return a.count(2) && a.count(0) && a.at(2).mission_id == a.at(0).mission_id; }, 30))
      << "the late joiner did not get the mission (transient-local)";
  ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2}, 25.0, 40, mid));
  swarm.StopAll(5.0);
  const auto L = agent::ReadRecord(swarm.Record(0));
  const auto F = MissionRows(swarm.Record(2), mid);
  ASSERT_FALSE(F.empty());
  EXPECT_GE(F.front().s.t_s, 4.9) << "the late joiner flew from mission time 0?";
  const core::SlotSpec* slot = m.SlotOf(2);
  const auto all = FormationErrors(F, L, slot->offset_m, slot->dz_m);
  const auto end = FormationErrors(F, L, slot->offset_m, slot->dz_m, 20.0);
  ASSERT_GT(end.size(), 100U);
  std::printf("late joiner: first sample t=%.2f s, initial error %.2f m, max error after t=20 s %.1f mm\n",
              F.front().s.t_s, all.empty() ? -1.0 : all.front().error_m, MaxOf(end) * 1e3);
  EXPECT_LT(MaxOf(end), 0.05) << "did not converge to its slot";
  for (const auto& ev : ReadJson(swarm.Stats(2))["leader_loss_events"]) {
    EXPECT_GT(ev["t_s"].get<double>(), 25.0) << "the late joiner lost its leader in flight";
  }
}

TEST(AgentRogue, NonFiniteAndJumpingLeaderStatesAreRejected) {
  const int domain = 64;
  Swarm swarm(domain, TestDir("rogue"));
  Watcher watch(domain);
  const std::string file = Src("missions/paper_mission1.json");
  const core::Mission m = core::ParseMissionText(ReadText(file));
  const auto mid = FlyMission(swarm, watch, file, 3.0);
  ASSERT_NE(mid, 0U) << "the swarm did not announce or start the mission";
  {
    // The rogue: a second writer on the leader's topic echoing each real sample corrupted.
    dds::Participant& p = watch.participant();
    // The agents' timing (a reader asking for a shorter lease than the writer offers does
    // not match it).
    const dds::StateTiming timing{kPeriod_s, 3, static_cast<int>(kLease_s / kPeriod_s + 0.5)};
    dds::Writer<idl::AgentState> rogue(p, dds::StateTopic(0), dds::kProfileStateWriter,
                                       dds::StateWriterQos(dds::Mode::kRealtime, timing));
    std::mutex mu;
    std::atomic<int> written{0};
    int n = 0;
    dds::Reader<idl::AgentState> spy(p, dds::StateTopic(0), dds::kProfileStateReader,
                                     dds::StateReaderQos(dds::Mode::kRealtime, timing),
                                     [&](const idl::AgentState& s, const eprosima::fastdds::dds::SampleInfo& info) {
                                       if (!info.valid_data || s.stamp_ns() == 0)
                                         return;  // our own echoes carry stamp 0
                                       std::lock_guard<std::mutex> lock(mu);
                                       idl::AgentState bad = s;
                                       bad.stamp_ns(0);
                                       switch (n++ % 4) {
                                         case 0:
                                           bad.position_m()[0] = std::numeric_limits<double>::quiet_NaN();
                                           break;
                                         case 1:  // a 3 m jump, just after the real sample
                                           bad.mission_time_s(s.mission_time_s() + 0.0005);
                                           bad.position_m()[1] += 3.0;
                                           break;
                                         case 2:
                                           bad.mission_time_s(s.mission_time_s() - 0.5);
                                           break;  // out of order
                                         case 3:
                                           bad.velocity_m_s()[2] = std::numeric_limits<double>::infinity();
                                           break;
                                       }
                                       rogue.Write(bad);
                                       ++written;
                                     });
    ASSERT_TRUE(watch.WaitMissionTime({0, 1, 2}, 14.0, 40, mid));
    std::printf("rogue wrote %d corrupted samples\n", written.load());
    EXPECT_GT(written.load(), 500);
  }
  swarm.StopAll(5.0);
  const double tilt_max = core::CommandLimits{}.tilt_max_rad;
  const auto L = agent::ReadRecord(swarm.Record(0));
  for (const auto& slot : m.slots) {
    const auto st = ReadJson(swarm.Stats(slot.id));
    std::printf("agent %d rejected: non-finite %d, implausible %d, out-of-order %d; accepted %d\n", slot.id,
                st["leader_non_finite"].get<int>(), st["leader_implausible"].get<int>(),
                st["leader_out_of_order"].get<int>(), st["leader_accepted"].get<int>());
    EXPECT_GT(st["leader_non_finite"].get<int>(), 100);
    EXPECT_GT(st["leader_implausible"].get<int>(), 50);
    EXPECT_GT(st["leader_out_of_order"].get<int>(), 50);
    for (const auto& ev : st["leader_loss_events"]) {  // the leader stops first at the end
      EXPECT_GT(ev["t_s"].get<double>(), 14.0) << "agent " << slot.id << " lost its leader under attack";
    }
    const auto rows = agent::ReadRecord(swarm.Record(slot.id));
    ASSERT_FALSE(rows.empty());
    for (const auto& r : rows) {
      ASSERT_TRUE(r.s.euler_cmd_rad.allFinite()) << "t=" << r.s.t_s;
      ASSERT_LE(std::abs(r.s.euler_cmd_rad.x()), tilt_max + 1e-9) << "agent " << slot.id << " t=" << r.s.t_s;
      ASSERT_LE(std::abs(r.s.euler_cmd_rad.y()), tilt_max + 1e-9) << "agent " << slot.id << " t=" << r.s.t_s;
    }
    const auto e = FormationErrors(rows, L, slot.offset_m, slot.dz_m, 10.0);
    EXPECT_LT(MaxOf(e), 0.05) << "agent " << slot.id << " was pulled off its slot";
  }
}

}  // namespace
}  // namespace swarm::test
