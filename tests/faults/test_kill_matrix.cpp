// kill -9 fault matrix (issue "Fault tolerance and security", ctest label `faults`): a real
// swarm_server and three real swarm_agent processes (leader 0, followers 1 and 2, paper
// mission 1 shortened to 26 s, on_leader_loss promote) on their own DDS domain (30-38, one per
// case). One process -- a follower (2), the leader (0) or the server -- is killed with SIGKILL
// in one mission phase -- before the start (after dispatch, about 2.5 s before mission time
// 0), converging (t = 2 s) or steady (t = 8 s) -- and restarted 1.5 s later. One more row kills
// an agent host (docs/agents.md "Agent hosts"): the leader and follower 1 in one process
// (--ids 0,1), followers 2 and 3 standalone (a third slot behind the leader), killed steady on
// domain 39; promotion must skip the host's follower 1, so 2 leads and 3 re-slots on it. Checked:
//   * the survivors: no leader loss when the leader lives; the policy (promotion of agent 1,
//     agent 2 re-slotted on it) when it was killed in flight; every follower back within
//     5 cm of its slot (against its actual leader's recorded state) at the end;
//   * the restarted agent rejoins: it gets the mission from the transient-local mission topic
//     (served by the server) and a restarted follower converges to its slot;
//   * the server: the mission completes, the registry holds it with its history, its flight
//     log reads back with every agent's samples; after a server crash the log as it was at the
//     crash is readable and loses at most a second, and the restarted server resumes tracking.
// A restarted ex-leader after a promotion must hover, not lead a second time (docs/reliability.md
// "Faults").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <vector>

#include "../agent/agent_harness.hpp"
#include "../server/flightlog_summary.hpp"
#include "../server/server_harness.hpp"

namespace swarm::faults {
namespace {

namespace at = swarm::test;
namespace st = swarm::servertest;
using nlohmann::json;

// kFollowerThenLeader: follower 2 killed, the leader killed while it is down (not restarted),
// follower 2 restarted once agent 1 leads: it must follow the promoted agent 1.
enum class Victim { kFollower, kLeader, kServer, kHost, kFollowerThenLeader };
enum class Phase { kBeforeStart, kConverging, kSteady };

const char* Name(Victim v) {
  switch (v) {
    case Victim::kFollower:
      return "Follower";
    case Victim::kLeader:
      return "Leader";
    case Victim::kServer:
      return "Server";
    case Victim::kHost:
      return "Host";
    case Victim::kFollowerThenLeader:
      return "FollowerThenLeader";
  }
  return "?";
}
const char* Name(Phase p) {
  return p == Phase::kBeforeStart ? "BeforeStart" : p == Phase::kConverging ? "Converging" : "Steady";
}

constexpr double kDuration_s = 26.0;
constexpr double kStartDelay_s = 5.0;    // server --start-delay-s: room for a kill before the start
constexpr double kRestartAfter_s = 1.5;  // the victim is restarted this long after the kill
constexpr double kSlotBound_m = 0.05;    // back within 5 cm of the slot ...
constexpr double kEndFrom_s = 22.0;      // ... over mission time [22, 25.5] s
constexpr double kEndTo_s = 25.5;
constexpr double kRejoinBound_m = 0.02;  // the rejoin row: within 20 mm of its slot at the end

double KillTime(Phase p) { return p == Phase::kBeforeStart ? -2.5 : p == Phase::kConverging ? 2.0 : 8.0; }

struct Case {
  Victim victim;
  Phase phase;
  int domain;
};

std::string CaseName(const testing::TestParamInfo<Case>& i) {
  return std::string(Name(i.param.victim)) + "Killed" + Name(i.param.phase);
}

std::vector<agent::RecordRow> Concat(std::vector<agent::RecordRow> a, const std::vector<agent::RecordRow>& b) {
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end(), [](const auto& x, const auto& y) { return x.s.t_s < y.s.t_s; });
  return a;
}

/// First mission time from which every later error sample is within `bound`.
double SettledFrom(const std::vector<at::ErrorSample>& e, double bound) {
  double t = NAN;
  for (auto it = e.rbegin(); it != e.rend(); ++it) {
    if (it->error_m > bound) break;
    t = it->t_s;
  }
  return t;
}

/// Extra swarm_agent flags: $SWARM_FAULTS_AGENT_ARGS (space-separated), none by default (the
/// agents' defaults: deadline 3 periods, then a reversible hold; loss committed at the lease).
std::vector<std::string> AgentArgs() {
  const char* env = std::getenv("SWARM_FAULTS_AGENT_ARGS");
  std::istringstream in(env != nullptr ? env : "");
  std::vector<std::string> out;
  for (std::string a; in >> a;) out.push_back(a);
  return out;
}

/// On a failure, what every process of the case logged: its warnings and errors, then its last
/// lines. ctest's rerun of a failed attempt overwrites the logs, so this output is all that is
/// left of it.
struct DumpLogsOnFailure {
  std::string dir;
  explicit DumpLogsOnFailure(std::string d) : dir(std::move(d)) {}
  DumpLogsOnFailure(const DumpLogsOnFailure&) = delete;
  DumpLogsOnFailure& operator=(const DumpLogsOnFailure&) = delete;
  ~DumpLogsOnFailure() {
    if (!testing::Test::HasFailure()) return;
    std::vector<std::filesystem::path> logs;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() == ".log" && e.path().filename().string().rfind("shm_clean", 0) != 0) {
        logs.push_back(e.path());
      }
    }
    std::sort(logs.begin(), logs.end());
    for (const auto& path : logs) {
      std::vector<std::string> lines;
      std::istringstream in(at::ReadText(path.string()));
      for (std::string l; std::getline(in, l);) lines.push_back(l);
      std::printf("---- %s: warnings and errors (first 40), then the last 8 lines\n", path.filename().c_str());
      int shown = 0;
      for (const auto& l : lines) {
        const bool bad = l.find("[warning]") != std::string::npos || l.find("[error]") != std::string::npos ||
                         l.find("[critical]") != std::string::npos;
        if (bad && shown++ < 40) std::printf("%s\n", l.c_str());
      }
      std::printf("  ...\n");
      for (std::size_t i = lines.size() > 8 ? lines.size() - 8 : 0; i < lines.size(); ++i) {
        std::printf("%s\n", lines[i].c_str());
      }
    }
  }
};

class KillMatrix : public testing::TestWithParam<Case> {};

TEST_P(KillMatrix, SurvivorsCopeAndTheVictimRejoins) {
  const Case c = GetParam();
  const std::string tag = std::string(Name(c.victim)) + Name(c.phase);
  const std::string dir = at::TestDir("faults_" + tag);
  const DumpLogsOnFailure dump{dir};  // destroyed last: after every process has stopped
  at::CleanZombieShm(dir + "/shm_clean_before.log");
  const double t_kill = KillTime(c.phase);

  // The mission: paper mission 1, shorter, promote on leader loss.
  json mj = json::parse(at::ReadText(at::Src("missions/paper_mission1.json")));
  mj.erase("$schema");
  mj["name"] = "faults-" + tag;
  mj["duration_s"] = kDuration_s;
  mj["steady_from_s"] = 15.0;
  mj["on_leader_loss"] = "promote";
  const bool host_case = c.victim == Victim::kHost;
  if (host_case) mj["formation"]["slots"].push_back({{"id", 3}, {"distance_m", 2.0}, {"angle_rad", M_PI}});
  const std::vector<int> ids = host_case ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{0, 1, 2};
  const core::Mission mission = core::ParseMissionText(mj.dump());

  st::Server server(dir, c.domain, {"--start-delay-s", std::to_string(kStartDelay_s), "--recover-timeout-s", "10"});
  std::map<int, std::unique_ptr<at::Proc>> agents;
  auto record = [&](int id, int run) {
    return dir + "/agent" + std::to_string(id) + "_" + std::to_string(run) + ".csv";
  };
  auto stats = [&](int id, int run) {
    return dir + "/agent" + std::to_string(id) + "_" + std::to_string(run) + ".json";
  };
  // One process per agent, keyed by its (first) id; in the host case agent 0's process hosts 1.
  auto start_agent = [&](int id, int run) {
    const std::string n = std::to_string(id) + "_" + std::to_string(run);
    const bool host = host_case && id == 0;
    const std::string per_agent = dir + "/agent{id}_" + std::to_string(run);
    std::vector<std::string> argv{at::Bin("swarm_agent"),
                                  host ? "--ids" : "--id",
                                  host ? "0,1" : std::to_string(id),
                                  "--domain",
                                  std::to_string(c.domain),
                                  "--announce-period-s",
                                  "0.2",
                                  "--rt-priority",
                                  "10",
                                  "--record",
                                  host ? per_agent + ".csv" : record(id, run),
                                  "--stats",
                                  host ? per_agent + ".json" : stats(id, run)};
    for (const auto& a : AgentArgs()) argv.push_back(a);
    agents[id] = std::make_unique<at::Proc>(argv, dir + "/agent" + n + ".log");
  };
  for (int id : ids) {
    if (!(host_case && id == 1)) start_agent(id, 0);
  }
  at::Watcher watch(c.domain);
  ASSERT_TRUE(st::WaitAgentsAlive(server, ids, 30.0)) << "the server does not see the agents";

  auto http = server.Client();
  const st::Reply sub = st::PostJson(*http, "/api/v1/missions", mj.dump());
  ASSERT_EQ(sub.status, 201) << sub.text;
  const std::string mid = sub.body["id"];
  // Dispatched: every agent holds the DDS mission.
  ASSERT_TRUE(watch.WaitFor(
      [&](const auto& a) {
        for (int id : ids) {
          if (!a.count(id) || a.at(id).mission_id == 0 || a.at(id).mission_id != a.at(0).mission_id) return false;
        }
        return true;
      },
      20.0))
      << "the mission did not reach every agent";
  const std::uint64_t dds_mid = watch.Agents().at(0).mission_id;

  // Wait for the phase, then kill -9.
  ASSERT_TRUE(watch.WaitFor(
      [&](const auto& a) { return a.count(1) && a.at(1).mission_id == dds_mid && a.at(1).mission_time_s >= t_kill; },
      30.0));
  // The victim process, by its first agent id (the host's is 0).
  const bool rejoin_case = c.victim == Victim::kFollowerThenLeader;
  const int victim_id = c.victim == Victim::kFollower || rejoin_case ? 2 : c.victim == Victim::kServer ? -1 : 0;
  const std::string log_path = dir + "/data/logs/" + mid + ".swarmlog";
  st::FlightLogSummary crash;
  double t_seen = -1e9;
  if (c.victim == Victim::kServer) {
    const st::Reply before = st::Get(*http, "/api/v1/missions/" + mid);
    t_seen = before.body.value("mission_time_s", -1e9);
    server.Kill9();
    if (std::filesystem::exists(log_path)) {
      const std::string copy = dir + "/crash_copy.swarmlog";
      std::filesystem::copy_file(log_path, copy, std::filesystem::copy_options::overwrite_existing);
      crash = st::SummarizeFlightLog(copy);
      std::printf("server killed at t >= %.2f s; its log at the crash: %zu samples up to t = %.2f s%s\n", t_seen,
                  crash.states, crash.states ? crash.t_max : 0.0, crash.truncated ? " (last message cut)" : "");
      if (t_seen > 1.0) {
        EXPECT_GE(crash.t_max, t_seen - 1.0) << "the flight log lost more than a second before the crash";
      }
    } else {
      EXPECT_LT(t_seen, 0.5) << "no flight log although the mission was running";
    }
  } else {
    agents[victim_id]->Signal(SIGKILL);
    agents[victim_id]->Wait(5.0);
  }
  std::printf("%s: killed %s at mission time %.2f s\n", tag.c_str(), Name(c.victim), t_kill);
  std::this_thread::sleep_for(std::chrono::duration<double>(rejoin_case ? 0.5 : kRestartAfter_s));
  if (rejoin_case) {
    // The leader dies while follower 2 is down; follower 1 takes over. Follower 2 comes back
    // only then, so that it cannot learn of the promotion from the loss itself.
    agents[0]->Signal(SIGKILL);
    agents[0]->Wait(5.0);
    std::printf("%s: killed the leader, follower 2 still down\n", tag.c_str());
    ASSERT_TRUE(watch.WaitFor(
        [&](const auto& a) {
          return a.count(1) && a.at(1).role == core::AgentRole::kLeader && a.at(1).status == core::AgentStatus::kFlying;
        },
        15.0))
        << "agent 1 was not promoted";
  }

  // Restart the victim.
  if (c.victim == Victim::kServer) {
    server.Start("server2");
    http = server.Client();
    const st::Reply list = st::Get(*http, "/api/v1/missions");
    ASSERT_EQ(list.status, 200);
    EXPECT_EQ(list.body["total"], 1) << "the registry lost or invented a mission";
  } else {
    start_agent(victim_id, 1);
    // The announce must come from the restarted process: the watcher keeps the killed one's
    // last announce, which named the mission.
    const int restarted_pid = agents[victim_id]->pid();
    EXPECT_TRUE(watch.WaitFor(
        [&](const auto& a) {
          return a.count(victim_id) && a.at(victim_id).pid == restarted_pid && a.at(victim_id).mission_id == dds_mid;
        },
        15.0))
        << "the restarted agent (pid " << restarted_pid
        << ") did not announce the mission within 15 s (transient-local, served by the server)";
    EXPECT_TRUE(st::WaitAgentsAlive(server, ids, 15.0)) << "the server does not see the restarted agent";
  }

  // To the end of the mission; then the server's verdict.
  const json done = st::WaitMission(
      server, mid,
      [](const json& m) {
        const std::string s = m["status"];
        return s != "pending" && s != "running";
      },
      kDuration_s + kStartDelay_s + 30.0);
  for (auto& [id, p] : agents) p->Signal(SIGTERM);
  for (auto& [id, p] : agents) {
    if (p->Wait(5.0) < 0) p->Signal(SIGKILL);
  }
  at::CleanZombieShm(dir + "/shm_clean_after.log");
  EXPECT_EQ(done["status"], "completed") << done.dump().substr(0, 2000);
  if (c.victim == Victim::kServer && t_seen > 0.0) {
    bool resumed = false;
    for (const auto& h : done["history"]) {
      if (h["reason"].get<std::string>().find("resumed") != std::string::npos) resumed = true;
    }
    EXPECT_TRUE(resumed) << done["history"].dump();
  }
  // The flight log: every agent's samples, up to the end.
  st::FlightLogSummary fin = st::SummarizeFlightLog(log_path);
  std::printf("server log: %zu samples up to t = %.2f s;", fin.states, fin.t_max);
  for (int id : ids) std::printf(" agent %d: %zu", id, fin.per_agent[id]);
  std::printf("\n");
  EXPECT_FALSE(fin.truncated);
  EXPECT_GE(fin.t_max, kDuration_s - 1.0);
  for (int id : ids) EXPECT_GT(fin.per_agent[id], 500U) << "agent " << id;
  if (c.victim == Victim::kServer) {
    EXPECT_GE(fin.states + 3, crash.states) << "samples recorded before the crash are gone";
  }

  // The agents' own view. Killed: the victim process's agents; promoted: the first follower
  // by rank that was not killed with the leader.
  const std::vector<int> killed = host_case                       ? std::vector<int>{0, 1}
                                  : c.victim == Victim::kFollower ? std::vector<int>{2}
                                  : c.victim == Victim::kLeader   ? std::vector<int>{0}
                                  : rejoin_case                   ? std::vector<int>{2, 0}
                                                                  : std::vector<int>{};
  auto was_killed = [&](int id) { return std::find(killed.begin(), killed.end(), id) != killed.end(); };
  auto stat = [&](int id, int run) { return at::ReadJson(stats(id, run)); };
  const bool promoted = (c.victim == Victim::kLeader || host_case || rejoin_case) && c.phase != Phase::kBeforeStart;
  const int new_leader = !promoted ? 0 : host_case ? 2 : 1;
  std::vector<int> survivors;  // followers that were not killed
  for (int id : ids) {
    if (id != 0 && !was_killed(id)) survivors.push_back(id);
  }
  for (int id : survivors) {
    const json s = stat(id, 0);
    // Losses in flight: at the end of the mission the leader stops publishing first.
    int in_flight = 0;
    for (const auto& ev : s["leader_loss_events"]) {
      std::printf("  loss event %s\n", ev.dump().c_str());
      if (ev["t_s"].get<double>() < kDuration_s - 0.05) ++in_flight;
    }
    std::printf("agent %d: leader losses in flight %d (all %d), deadline misses %d, role %s, leader %d\n", id,
                in_flight, s["leader_losses"].get<int>(), s["deadline_misses"].get<int>(),
                s["role"].get<std::string>().c_str(), s["leader_id"].get<int>());
    if (promoted) {
      EXPECT_GE(in_flight, 1) << "agent " << id << " missed the leader's death";
      if (id == new_leader) {
        EXPECT_EQ(s["role"], "leader") << "agent " << id << " was not promoted";
      } else {
        EXPECT_EQ(s["leader_id"], new_leader) << "agent " << id << " did not re-slot on the new leader";
      }
    } else {
      EXPECT_EQ(in_flight, 0) << "agent " << id << " declared a live leader lost";
    }
  }

  // Formation at the end, against the actual leader's record.
  std::map<int, std::vector<agent::RecordRow>> rows;
  for (int id : ids) {
    rows[id] = at::MissionRows(record(id, 0), dds_mid);
    if (was_killed(id)) rows[id] = Concat(rows[id], at::MissionRows(record(id, 1), dds_mid));
  }
  struct Check {
    int id;
    const std::vector<agent::RecordRow>* leader;
    core::Vec2 offset;
    double dz;
    double bound;
  };
  std::vector<Check> checks;
  for (int id : ids) {
    if (id == 0 || id == new_leader || (promoted && was_killed(id))) continue;
    const core::SlotSpec* s = mission.SlotOf(id);
    if (promoted) {
      const core::SlotSpec* l = mission.SlotOf(new_leader);
      checks.push_back({id, &rows[new_leader], s->offset_m - l->offset_m, s->dz_m - l->dz_m, kSlotBound_m});
    } else {
      checks.push_back({id, &rows[0], s->offset_m, s->dz_m, kSlotBound_m});
    }
  }
  if (rejoin_case) {
    // The restarted follower, in its slot behind the promoted leader (docs/reliability.md
    // "A rejoining follower").
    const core::SlotSpec* s = mission.SlotOf(2);
    const core::SlotSpec* l = mission.SlotOf(new_leader);
    checks.push_back({2, &rows[new_leader], s->offset_m - l->offset_m, s->dz_m - l->dz_m, kRejoinBound_m});
  }
  for (const Check& k : checks) {
    const auto& F = rows[k.id];
    const auto all = at::FormationErrors(F, *k.leader, k.offset, k.dz);
    const auto end = at::FormationErrors(F, *k.leader, k.offset, k.dz, kEndFrom_s, kEndTo_s);
    const double settled = SettledFrom(all, kSlotBound_m);
    std::printf("agent %d: end error max %.1f mm, RMS %.1f mm (%zu samples); within 5 cm from t = %.2f s\n", k.id,
                at::MaxOf(end) * 1e3, at::Rms(end) * 1e3, end.size(), settled);
    if (end.size() <= 200U && was_killed(k.id)) {
      // Seen in sessions 4 and 5 (fresh-clone CI, FollowerKilledSteady, passed on the rerun):
      // the restarted follower had no sample of the mission at the end. Its log is printed
      // below with the others'.
      std::printf("restarted agent %d: %zu mission rows in its second record\n", k.id,
                  at::MissionRows(record(k.id, 1), dds_mid).size());
    }
    ASSERT_GT(end.size(), 200U) << "agent " << k.id << ": too few samples at the end";
    EXPECT_LT(at::MaxOf(end), k.bound) << "agent " << k.id << " not back in its slot";
  }
  if (rejoin_case) {
    const json s = stat(2, 1);
    std::printf("restarted agent 2: role %s, status %s, leader %d\n", s["role"].get<std::string>().c_str(),
                s["status"].get<std::string>().c_str(), s["leader_id"].get<int>());
    EXPECT_EQ(s["leader_id"], new_leader) << "the restarted follower does not follow the promoted leader";
    EXPECT_EQ(s["role"], "follower");
  } else if (promoted) {
    // The restarted ex-leader (docs/reliability.md "A restarted ex-leader") and, in the host
    // case, its restarted co-hosted follower.
    for (int id : killed) {
      const json s = stat(id, 1);
      const auto E = at::MissionRows(record(id, 1), dds_mid);
      double dmin = 1e9;
      for (const auto& r : E) {
        const auto l = at::LeaderAt(rows[new_leader], r.s.t_s);
        if (l) dmin = std::min(dmin, (r.s.p_W - l->p_W).norm());
      }
      std::printf(
          "restarted agent %d: role %s, status %s, leader %d, %zu samples, closest approach to the new "
          "leader %.2f m\n",
          id, s["role"].get<std::string>().c_str(), s["status"].get<std::string>().c_str(), s["leader_id"].get<int>(),
          E.size(), dmin);
    }
    // It joined late as the mission's leader while another agent led: it must not lead too.
    EXPECT_EQ(stat(0, 1)["status"], "hovering") << "the restarted ex-leader flew as a second leader";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Faults, KillMatrix,
    testing::Values(Case{Victim::kFollower, Phase::kBeforeStart, 30}, Case{Victim::kFollower, Phase::kConverging, 31},
                    Case{Victim::kFollower, Phase::kSteady, 32}, Case{Victim::kLeader, Phase::kBeforeStart, 33},
                    Case{Victim::kLeader, Phase::kConverging, 34}, Case{Victim::kLeader, Phase::kSteady, 35},
                    Case{Victim::kServer, Phase::kBeforeStart, 36}, Case{Victim::kServer, Phase::kConverging, 37},
                    Case{Victim::kServer, Phase::kSteady, 38}, Case{Victim::kHost, Phase::kSteady, 39},
                    Case{Victim::kFollowerThenLeader, Phase::kSteady, 41}),
    CaseName);

}  // namespace
}  // namespace swarm::faults
