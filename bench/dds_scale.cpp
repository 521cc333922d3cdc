// DDS agents at scale on one machine: N agents (1 leader + N-1 followers in a grid formation
// on paper mission 1's spiral, formation frame "reference") at 100 Hz in real time, one
// process per agent or K agents per process (agent hosts). Reports CPU per agent, deadline
// misses, loop overruns, the worst loop iteration, latency and the followers' steady
// formation RMS. Results and how to reproduce them: docs/benchmarks.md "DDS agents".
//
//   swarm_bench_dds_scale [--agents 10,25,50] [--agents-per-process 1,1,50] [--duration-s 30]
//                         [--domain 71] [--out FILE.json] [--agent-args "--announce-period-s 5"] [--idle]
//                         [--avoidance]
// --idle: no mission; the CPU the N agents take while they only hover and announce (the
// part of the cost that does not come from flying in formation).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <thread>

#include "../tests/agent/agent_harness.hpp"

namespace swarm::bench {
namespace {

/// Paper mission 1 with `followers` slots in rows of 7, 1 m apart (1.4 m with avoidance), behind
/// the leader.
std::string GridMission(const std::string& dir, int followers, double duration_s, bool avoidance) {
  auto j = nlohmann::json::parse(test::ReadText(test::Src("missions/paper_mission1.json")));
  j["name"] = "scale-" + std::to_string(followers + 1);
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2;
  nlohmann::json slots = nlohmann::json::array();
  for (int i = 0; i < followers; ++i) {
    const int row = i / 7, col = i % 7;
    slots.push_back({{"id", i + 1}, {"offset_m", {-1.0 * (row + 1), 1.0 * (col - 3)}}});
  }
  j["formation"] = {{"law", "ismc"}, {"frame", "reference"}, {"slots", slots}};
  if (avoidance) {
    // 1.4 m apart: 8 to 12 neighbours within radius_m (3 m) inside the grid. Slots 1 m apart
    // (0.2 m beyond the filter's keep-out distance) break down with 100 Hz neighbour samples
    // (docs/MATH.md §11 "Neighbours").
    for (auto& s : slots) s["offset_m"] = {1.4 * s["offset_m"][0].get<double>(), 1.4 * s["offset_m"][1].get<double>()};
    j["formation"]["slots"] = slots;
    j["safety"] = {{"avoidance", {{"enabled", true}}}};
  }
  const std::string path = dir + "/mission.json";
  std::ofstream(path) << j.dump(2);
  return path;
}

/// utime + stime of a process [s] (/proc/PID/stat fields 14 and 15).
double CpuOf(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  std::getline(in, text);
  const auto close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return 0.0;
  // After ") ": field 3 (state) onwards; utime and stime are fields 14 and 15.
  std::vector<std::string> f;
  std::string w;
  for (std::istringstream rest(text.substr(close + 2)); rest >> w;) f.push_back(w);
  if (f.size() < 13) return 0.0;
  return (std::stod(f[11]) + std::stod(f[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

std::vector<std::string> AgentArgs(const std::string& extra) {
  std::vector<std::string> args{"--announce-period-s", "1", "--rt-priority", "0"};
  std::istringstream in(extra);
  for (std::string a; in >> a;) {
    // A flag given here replaces the default's value.
    auto it = std::find(args.begin(), args.end(), a);
    if (it != args.end() && a.rfind("--", 0) == 0 && in >> a) {
      *(it + 1) = a;
      continue;
    }
    args.push_back(a);
  }
  return args;
}

/// N agents without a mission: CPU over duration_s once all have announced and 5 s passed.
nlohmann::json RunIdle(int n, double duration_s, int domain, const std::vector<std::string>& args) {
  const std::string dir = test::TestDir("bench_dds_idle_" + std::to_string(n) + "_d" + std::to_string(domain));
  test::Swarm swarm(domain, dir);
  test::Watcher watch(domain);
  std::vector<int> pids;
  for (int id = 0; id < n; ++id) pids.push_back(swarm.StartAgent(id, args).pid());
  const bool all = watch.WaitFor([n](const auto& a) { return static_cast<int>(a.size()) >= n; }, 120);
  std::this_thread::sleep_for(std::chrono::seconds(5));
  auto total = [&] {
    double c = 0.0;
    for (int pid : pids) c += CpuOf(pid);
    return c;
  };
  const double c0 = total();
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  const double c1 = total();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  swarm.StopAll(10.0);
  const double pct = 100.0 * (c1 - c0) / wall;
  return {{"agents", n}, {"all_announced", all}, {"cpu_total_pct", pct}, {"cpu_per_agent_mean_pct", pct / n}};
}

/// Starts `ids` as hosts of `per_process` agents each (1: one process per agent).
void StartAgents(test::Swarm& swarm, const std::vector<int>& ids, int per_process,
                 const std::vector<std::string>& args) {
  for (std::size_t i = 0; i < ids.size(); i += static_cast<std::size_t>(per_process)) {
    const std::vector<int> chunk(
        ids.begin() + static_cast<std::ptrdiff_t>(i),
        ids.begin() + static_cast<std::ptrdiff_t>(std::min(ids.size(), i + static_cast<std::size_t>(per_process))));
    if (chunk.size() == 1) {
      swarm.StartAgent(chunk.front(), args);
    } else {
      swarm.StartHost(chunk, args);
    }
  }
}

/// Mission time 0 on CLOCK_REALTIME as an agent's samples place it (stamp minus mission time:
/// plus its publish latency), the earliest of each whole second of mission time from t = 3 s.
std::map<int, double> MissionOriginsNs(const std::vector<agent::RecordRow>& rows) {
  std::map<int, double> by_second;
  for (const auto& r : rows) {
    if (r.s.t_s < 3.0 || r.stamp_ns == 0) continue;
    const double origin = static_cast<double>(r.stamp_ns) - r.s.t_s * 1e9;
    const auto [it, fresh] = by_second.emplace(static_cast<int>(r.s.t_s), origin);
    if (!fresh) it->second = std::min(it->second, origin);
  }
  return by_second;
}

/// The largest disagreement of a follower's mission clock with its leader's, in any second:
/// each agent slews mission time toward its issuer's clock (docs/agents.md "Clocks"), and a
/// follower whose mission time runs ahead of its leader's sees the leader's samples older.
double ClockSpreadMs(const std::map<int, double>& leader, const std::map<int, double>& follower) {
  double worst = 0.0;
  for (const auto& [sec, origin] : follower) {
    const auto it = leader.find(sec);
    if (it != leader.end()) worst = std::max(worst, std::abs(origin - it->second) * 1e-6);
  }
  return worst;
}

nlohmann::json RunOne(int n, int per_process, double duration_s, int domain, const std::vector<std::string>& args,
                      bool avoidance) {
  // One directory per domain: two runs side by side (a variant against a baseline) keep apart.
  const std::string dir = test::TestDir("bench_dds_scale_" + std::to_string(n) + "_d" + std::to_string(domain));
  const std::string file = GridMission(dir, n - 1, duration_s, avoidance);
  const core::Mission m = core::ParseMissionText(test::ReadText(file));
  test::Swarm swarm(domain, dir);
  test::Watcher watch(domain);
  // Normal scheduling: N SCHED_FIFO processes would together take the whole machine while
  // they discover each other (and this is a benchmark of the shared 2-core box as it is).
  StartAgents(swarm, m.AgentIds(), per_process, args);
  if (!watch.WaitFor([n](const auto& a) { return static_cast<int>(a.size()) >= n; }, 120)) {
    std::fprintf(stderr, "N=%d: only %zu agents announced\n", n, watch.Agents().size());
  }
  const auto mid = swarm.StartMission(file, 3 + n / 10);
  const bool done = watch.WaitMissionTime(m.AgentIds(), duration_s + 0.3, duration_s + 60, mid);
  swarm.StopAll(10.0);

  const auto L = agent::ReadRecord(swarm.Record(m.leader_id));
  const auto leader_origin = MissionOriginsNs(L);
  double clock_spread_ms = 0.0;
  double cpu_sum = 0, cpu_max = 0, worst_rms = 0, loop_max_ms = 0;
  std::uint64_t wakes = 0, overruns = 0, misses = 0, dds_missed = 0, losses = 0;
  std::uint64_t steps = 0, active_steps = 0, infeasible = 0, neighbors = 0;
  std::vector<double> p50, p99;
  for (int id : m.AgentIds()) {
    const auto st = test::ReadJson(swarm.Stats(id));
    const double cpu = st["cpu_s"].get<double>() / st["wall_s"].get<double>();
    cpu_sum += cpu;
    cpu_max = std::max(cpu_max, cpu);
    wakes += st["wakes"].get<std::uint64_t>();
    overruns += st["loop_overruns"].get<std::uint64_t>();
    loop_max_ms = std::max(loop_max_ms, st["host_loop_work_max_ms"].get<double>());
    steps += st["steps"].get<std::uint64_t>();
    active_steps += st["safety"]["active_steps"].get<std::uint64_t>();
    infeasible += st["safety"]["infeasible_steps"].get<std::uint64_t>();
    neighbors += st["safety"]["neighbors"].get<std::uint64_t>();
    if (id == m.leader_id) continue;
    misses += st["deadline_misses"].get<std::uint64_t>();
    dds_missed += st["dds_deadline_missed"].get<std::uint64_t>();
    for (const auto& ev : st["leader_loss_events"]) {  // in flight (stopping may end the leader first)
      if (ev["t_s"].get<double>() < duration_s) ++losses;
    }
    p50.push_back(st["latency_us"]["p50"].get<double>());
    p99.push_back(st["latency_us"]["p99"].get<double>());
    const core::SlotSpec* slot = m.SlotOf(id);
    const auto rows = agent::ReadRecord(swarm.Record(id));
    clock_spread_ms = std::max(clock_spread_ms, ClockSpreadMs(leader_origin, MissionOriginsNs(rows)));
    // In the mission's frame ("reference": the slot turns with the reference yaw).
    const auto e = test::FormationErrors(rows, L, m, *slot, m.steady_from_s, m.duration_s);
    worst_rms = std::max(worst_rms, e.empty() ? 1e9 : test::Rms(e));
  }
  std::sort(p50.begin(), p50.end());
  const double followers = n - 1;
  // DDS deadline windows a follower had during the mission (deadline = 3 periods).
  const double windows = followers * duration_s / 0.03;
  // Leader samples each follower stepped with: one per publish period.
  const double leader_samples = followers * duration_s * 100.0;
  nlohmann::json r = {
      {"agents", n},
      {"agents_per_process", per_process},
      {"completed", done},
      {"loop_work_max_ms", loop_max_ms},
      {"cpu_per_agent_mean_pct", 100.0 * cpu_sum / n},
      {"cpu_per_agent_max_pct", 100.0 * cpu_max},
      {"cpu_total_pct", 100.0 * cpu_sum},
      {"wakes", wakes},
      {"loop_overruns", overruns},
      {"loop_overrun_pct", wakes ? 100.0 * static_cast<double>(overruns) / static_cast<double>(wakes) : 0.0},
      {"deadline_misses", misses},
      {"deadline_miss_pct", 100.0 * static_cast<double>(misses) / leader_samples},
      {"dds_deadline_missed", dds_missed},
      {"dds_deadline_missed_pct", 100.0 * static_cast<double>(dds_missed) / windows},
      {"leader_losses", losses},
      {"latency_p50_us_median", p50.empty() ? 0.0 : p50[p50.size() / 2]},
      {"latency_p99_us_max", p99.empty() ? 0.0 : *std::max_element(p99.begin(), p99.end())},
      {"formation_rms_worst_mm", worst_rms * 1e3},
      {"mission_clock_spread_ms", clock_spread_ms},
      {"avoidance", avoidance},
      {"safety_active_step_pct", steps ? 100.0 * static_cast<double>(active_steps) / static_cast<double>(steps) : 0.0},
      {"safety_infeasible_steps", infeasible},
      {"neighbors_mean", static_cast<double>(neighbors) / n}};
  return r;
}

}  // namespace
}  // namespace swarm::bench

int main(int argc, char** argv) {
  CLI::App app{"DDS agents at scale: N agent processes at 100 Hz on this machine"};
  std::vector<int> agents{10, 25, 50};
  std::vector<int> per_process{1};
  double duration_s = 30.0;
  int domain = 71;
  std::string out, agent_args;
  bool idle = false, avoidance = false;
  app.add_option("--agents", agents, "agent counts to run")->delimiter(',');
  app.add_option("--agents-per-process", per_process,
                 "agents per process (agent hosts): one value for every run, or one per --agents entry")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024));
  app.add_option("--agent-args", agent_args,
                 "extra flags for every agent, e.g. \"--announce-period-s 5\" (default: --announce-period-s 1 "
                 "--rt-priority 0)");
  app.add_flag("--idle", idle, "no mission: only the CPU of N hovering, announcing agents");
  app.add_flag("--avoidance", avoidance,
               "fly with collision avoidance on (safety.avoidance): also reports the share of steps with an active "
               "constraint, infeasible steps and the neighbours constrained against");
  app.add_option("--duration-s", duration_s)->check(CLI::Range(5.0, 600.0));
  app.add_option("--domain", domain)->check(CLI::Range(0, 232));
  app.add_option("--out", out, "also write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  if (per_process.size() != 1 && per_process.size() != agents.size()) {
    std::fprintf(stderr, "--agents-per-process: give one value or one per --agents entry (%zu)\n", agents.size());
    return 2;
  }
  auto per = [&](std::size_t i) { return per_process.size() == 1 ? per_process[0] : per_process[i]; };
  nlohmann::json all = nlohmann::json::array();
  const auto args = swarm::bench::AgentArgs(agent_args);
  std::string shown;
  for (const auto& a : args) shown += " " + a;
  std::printf("agent flags:%s\n", shown.c_str());
  if (idle) {
    std::printf("| agents (idle) | CPU total [%% core] | CPU/agent mean [%% core] |\n|---|---|---|\n");
    for (int n : agents) {
      const auto r = swarm::bench::RunIdle(n, duration_s, domain, args);
      all.push_back(r);
      std::printf("| %d%s | %.1f | %.2f |\n", n, r["all_announced"].get<bool>() ? "" : " (not all announced)",
                  r["cpu_total_pct"].get<double>(), r["cpu_per_agent_mean_pct"].get<double>());
      std::fflush(stdout);
    }
    if (!out.empty()) std::ofstream(out) << all.dump(2) << "\n";
    return 0;
  }
  std::printf(
      "| agents | per process | CPU total [%% core] | CPU/agent mean [%% core] | CPU/agent max | deadline misses | "
      "DDS deadline missed | loop overruns | worst loop [ms] | leader losses | latency p50 / p99 [us] | "
      "worst formation RMS [mm] |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (std::size_t i = 0; i < agents.size(); ++i) {
    const int n = agents[i];
    const auto r = swarm::bench::RunOne(n, per(i), duration_s, domain, args, avoidance);
    all.push_back(r);
    std::printf(
        "| %d%s | %d | %.1f | %.2f | %.2f | %llu (%.3f %%) | %llu (%.3f %%) | %llu (%.3f %%) | %.1f | %llu | %.0f / "
        "%.0f "
        "| %.2f |\n",
        n, r["completed"].get<bool>() ? "" : " (incomplete)", per(i), r["cpu_total_pct"].get<double>(),
        r["cpu_per_agent_mean_pct"].get<double>(), r["cpu_per_agent_max_pct"].get<double>(),
        r["deadline_misses"].get<unsigned long long>(), r["deadline_miss_pct"].get<double>(),
        r["dds_deadline_missed"].get<unsigned long long>(), r["dds_deadline_missed_pct"].get<double>(),
        r["loop_overruns"].get<unsigned long long>(), r["loop_overrun_pct"].get<double>(),
        r["loop_work_max_ms"].get<double>(), r["leader_losses"].get<unsigned long long>(),
        r["latency_p50_us_median"].get<double>(), r["latency_p99_us_max"].get<double>(),
        r["formation_rms_worst_mm"].get<double>());
    std::printf("  mission clocks: a follower's at most %.2f ms from its leader's (any second from t = 3 s)\n",
                r["mission_clock_spread_ms"].get<double>());
    if (avoidance) {
      std::printf(
          "  avoidance: %.2f %% of the steps with an active constraint, %llu infeasible steps, %.1f neighbours "
          "constrained against per agent (at the end)\n",
          r["safety_active_step_pct"].get<double>(), r["safety_infeasible_steps"].get<unsigned long long>(),
          r["neighbors_mean"].get<double>());
    }
    std::fflush(stdout);
  }
  if (!out.empty()) std::ofstream(out) << all.dump(2) << "\n";
  return 0;
}
