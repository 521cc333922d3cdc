// swarm_sim predicts a leader kill of the distributed swarm (ARCHITECTURE.md "Faults the
// design expects": the rule lives in AgentCore's LeaderSupervisor, both transports feed it the
// same signals). Paper mission 1, shortened, on_leader_loss promote: the leader is killed at
// mission time 8.005 s, once over DDS (three real-time swarm_agent processes, domain 67) and
// once in process (swarm_sim's Simulation with the agents' deadline, lease and publish
// period). Compared for each follower: when it started to hold, when it committed the loss,
// and who leads afterwards -- within one publish period (10 ms at 100 Hz).
//
// Why real time and not lockstep: a kill is a transport event (samples stop, then liveliness
// expires after the lease), which the lockstep clock cannot express (it waits for every
// sample). What keeps real time deterministic enough on a loaded 2-core machine:
//   * the kill is timed on CLOCK_REALTIME from the leader's announce (mission time and stamp),
//     mid-period, so its last sample is the one stamped 8.000 s (a wake up to 5 ms late still
//     publishes it); both sides are compared relative to that last sample, and its time too;
//   * the hold depends only on sample stamps and the follower's mission time (the first step
//     whose estimate is older than the deadline), so it agrees to the control step;
//   * the commit follows the liveliness event, which core applies from the event's own mission
//     time (not from when the follower next wakes); the sim models it at the last delivery +
//     the lease. The slack is Fast DDS's timer thread: a late event delays the DDS commit, and
//     deadline + lease (30 ms later) bounds it. Observed: a few ms (see the printed numbers).
#include <gtest/gtest.h>
#include <time.h>

#include "agent_harness.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::test {
namespace {

constexpr double kPeriod_s = 0.01;    // swarm_agent --rate-hz 100 (default)
constexpr double kDeadline_s = 0.03;  // --deadline-periods 3 (default)
constexpr double kLease_s = 0.5;      // --lease-periods 50 (default)
constexpr double kGrace_s = 3.0;      // first_sample_grace_s (default)
constexpr double kKill_s = 8.005;     // mid-period: the leader's last sample is t = 8.000 s
constexpr double kDuration_s = 14.0;

struct Loss {
  double last_sample_t = NAN, hold_t = NAN, commit_t = NAN;
  int new_leader = -1;
  std::string cause;
};

/// Sleeps until the CLOCK_REALTIME instant (ns).
void SleepUntilReal(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

TEST(AgentLeaderLoss, SwarmSimPredictsTheKillWithinOnePublishPeriod) {
  const int domain = 67;
  Swarm swarm(domain, TestDir("leader_kill_prediction"));
  CleanZombieShm(swarm.dir() + "/shm_clean_before.log");
  const std::string file = MissionVariant(
      "missions/paper_mission1.json", swarm.dir(), "mission.json",
      {{"on_leader_loss", "\"promote\""}, {"duration_s", std::to_string(kDuration_s)}, {"steady_from_s", "6"}});
  const core::Mission mission = core::ParseMissionText(ReadText(file));
  ASSERT_EQ(mission.leader_id, 0);
  ASSERT_EQ(mission.slots.at(0).id, 1);

  // ---- over DDS ----
  Watcher watch(domain);
  for (int id : mission.AgentIds()) swarm.StartAgent(id);
  ASSERT_TRUE(watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30));
  const auto mid = swarm.StartMission(file, 2);
  ASSERT_TRUE(watch.WaitMissionTime({0}, 1.0, 60, mid));
  // Mission time 0 on CLOCK_REALTIME, from the leader's announce (its mission time and stamp
  // are taken together).
  const dds::AgentHealth h0 = watch.Agents().at(0);
  const auto t0_ns = h0.stamp_ns - static_cast<std::int64_t>(std::llround(h0.mission_time_s * 1e9));
  SleepUntilReal(t0_ns + static_cast<std::int64_t>(std::llround(kKill_s * 1e9)));
  swarm.agent(0).Signal(SIGKILL);
  swarm.agent(0).Wait(5.0);
  EXPECT_TRUE(watch.WaitMissionTime({1, 2}, kKill_s + 3.0, 30, mid));
  swarm.StopAll(5.0);
  CleanZombieShm(swarm.dir() + "/shm_clean_after.log");
  std::map<int, Loss> dds;
  for (int id : {1, 2}) {
    const auto st = ReadJson(swarm.Stats(id));
    ASSERT_FALSE(st["leader_loss_events"].empty()) << "agent " << id << " did not commit the loss";
    const auto& ev = st["leader_loss_events"][0];
    dds[id] = {ev["last_leader_sample_t_s"].get<double>(), ev["hold_t_s"].get<double>(), ev["t_s"].get<double>(),
               ev["new_leader"].get<int>(), ev["cause"].get<std::string>()};
  }

  // ---- in process: the same mission, kill, deadline, lease and publish period ----
  sim::SimOptions o;
  o.delivery.publish_period_s = kPeriod_s;
  o.delivery.latency_s = 0.001;  // real time: a follower steps with a sample within a step of its stamp
  o.agent.supervision.deadline_s = kDeadline_s;
  o.agent.supervision.lease_s = kLease_s;
  o.agent.supervision.first_sample_grace_s = kGrace_s;
  o.kills.push_back({0, kKill_s});
  o.record = false;
  const sim::SimResult r = sim::Simulation(mission, o).Run();
  std::map<int, Loss> sim;
  for (const auto& l : r.leader_losses) {
    if (sim.count(l.agent_id)) continue;  // the first loss of each follower
    sim[l.agent_id] = {l.event.last_sample_t_s, l.event.hold_t_s, l.event.t_s, l.new_leader,
                       std::string(core::ToString(l.event.cause))};
  }

  for (int id : {1, 2}) {
    ASSERT_TRUE(sim.count(id)) << "agent " << id << " committed no loss in swarm_sim";
    const Loss& d = dds[id];
    const Loss& s = sim[id];
    std::printf("agent %d: last leader sample  sim %.3f s  dds %.3f s\n", id, s.last_sample_t, d.last_sample_t);
    std::printf("agent %d: hold    sim %.3f s (+%.1f ms)  dds %.3f s (+%.1f ms)\n", id, s.hold_t,
                (s.hold_t - s.last_sample_t) * 1e3, d.hold_t, (d.hold_t - d.last_sample_t) * 1e3);
    std::printf("agent %d: commit  sim %.3f s (+%.1f ms, %s)  dds %.3f s (+%.1f ms, %s)\n", id, s.commit_t,
                (s.commit_t - s.last_sample_t) * 1e3, s.cause.c_str(), d.commit_t, (d.commit_t - d.last_sample_t) * 1e3,
                d.cause.c_str());
    std::printf("agent %d: new leader  sim %d  dds %d\n", id, s.new_leader, d.new_leader);
    const double slack = 1e-6;
    // The kill lands between the same two samples on both sides.
    EXPECT_NEAR(d.last_sample_t, s.last_sample_t, kPeriod_s + slack) << "agent " << id;
    // Relative to the leader's last sample: the model's prediction.
    EXPECT_NEAR(d.hold_t - d.last_sample_t, s.hold_t - s.last_sample_t, kPeriod_s + slack) << "agent " << id;
    EXPECT_NEAR(d.commit_t - d.last_sample_t, s.commit_t - s.last_sample_t, kPeriod_s + slack) << "agent " << id;
    // In mission time.
    EXPECT_NEAR(d.hold_t, s.hold_t, kPeriod_s + slack) << "agent " << id;
    EXPECT_NEAR(d.commit_t, s.commit_t, kPeriod_s + slack) << "agent " << id;
    EXPECT_EQ(d.new_leader, s.new_leader) << "agent " << id;
  }
  // The promotion: the first slot's follower leads, the other re-slots on it.
  EXPECT_EQ(sim[1].new_leader, 1);
  EXPECT_EQ(sim[2].new_leader, 1);
}

}  // namespace
}  // namespace swarm::test
