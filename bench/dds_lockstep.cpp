// Lockstep at scale: N agents over DDS in hosts of K (swarm_agent --ids --mode lockstep),
// driven by swarm_ctl clock through a grid formation on mission 1's spiral, every published
// sample compared with swarm_sim's (the same delivery model: lockstep_compare.hpp). Reports
// the wall time per mission second and the largest |p_dds - p_sim| over all agents and samples.
// Results and how to reproduce them: docs/benchmarks.md "DDS agents".
//
//   swarm_bench_dds_lockstep [--agents 1000] [--agents-per-process 100] [--duration-s 5] [--domain 93]
//                            [--announce-period-s 1]   (30 for 1000 agents: docs/benchmarks.md)
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "../tests/agent/agent_harness.hpp"
#include "../tests/agent/lockstep_compare.hpp"

namespace swarm::bench {
namespace {

/// Paper mission 1's spiral with a grid preset of `followers` behind the leader.
std::string GridMission(const std::string& dir, int followers, double duration_s) {
  auto j = nlohmann::json::parse(test::ReadText(test::Src("missions/paper_mission1.json")));
  j["name"] = "lockstep-" + std::to_string(followers + 1);
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2;
  j["formation"] = {
      {"law", "ismc"}, {"frame", "reference"}, {"preset", "grid"}, {"spacing_m", 1.5}, {"count", followers}};
  const std::string path = dir + "/mission.json";
  std::ofstream(path) << j.dump(2);
  return path;
}

}  // namespace
}  // namespace swarm::bench

int main(int argc, char** argv) {
  using namespace swarm;
  CLI::App app{"Lockstep at scale: N agents in hosts of K over DDS against swarm_sim"};
  int n = 1000, per = 100, domain = 93;
  double duration_s = 5.0, announce_s = 1.0;
  app.add_option("--agents", n, "agents (leader + followers in a grid)")->check(CLI::Range(2, core::kMaxAgents));
  app.add_option("--agents-per-process", per, "agents per host")->check(CLI::Range(1, core::kMaxAgents));
  app.add_option("--duration-s", duration_s, "mission duration")->check(CLI::Range(1.0, 60.0));
  app.add_option("--domain", domain)->check(CLI::Range(0, 232));
  app.add_option("--announce-period-s", announce_s, "the agents' --announce-period-s")->check(CLI::Range(0.1, 3600.0));
  CLI11_PARSE(app, argc, argv);

  const std::string dir = test::TestDir("bench_dds_lockstep_" + std::to_string(n) + "_d" + std::to_string(domain));
  const std::string file = bench::GridMission(dir, n - 1, duration_s);
  const core::Mission m = core::ParseMissionText(test::ReadText(file));
  test::Swarm swarm(domain, dir);
  test::Watcher watch(domain);
  const std::vector<int> ids = m.AgentIds();
  int hosts = 0;
  for (std::size_t i = 0; i < ids.size(); i += static_cast<std::size_t>(per), ++hosts) {
    const std::vector<int> chunk(
        ids.begin() + static_cast<std::ptrdiff_t>(i),
        ids.begin() + static_cast<std::ptrdiff_t>(std::min(ids.size(), i + static_cast<std::size_t>(per))));
    swarm.StartHost(chunk,
                    {"--mode", "lockstep", "--rt-priority", "0", "--announce-period-s", std::to_string(announce_s)});
  }
  const auto t_start = std::chrono::steady_clock::now();
  if (!watch.WaitFor([n](const auto& a) { return static_cast<int>(a.size()) >= n; }, 300)) {
    std::fprintf(stderr, "only %zu of %d agents announced\n", watch.Agents().size(), n);
    return 1;
  }
  const double discovery_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  swarm.StartMission(file, 0);
  const auto t0 = std::chrono::steady_clock::now();
  test::Proc& clock = swarm.StartCtl("ctl_clock", {"clock", "--period-steps", "10", "--timeout-s", "300"});
  const int rc = clock.Wait(1800.0);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  swarm.StopAll(30.0);
  if (rc != 0) {
    std::fprintf(stderr, "swarm_ctl clock failed (%d):\n%s", rc, test::ReadText(clock.log()).c_str());
    return 1;
  }
  const auto cmp = test::CompareLockstepWithSim(m, swarm);
  const std::size_t expected = test::ExpectedLockstepSamples(m);
  std::size_t compared = 0, short_agents = 0, time_mismatches = 0;
  double worst = 0.0;
  int worst_id = -1;
  for (const auto& [id, c] : cmp) {
    compared += c.compared;
    time_mismatches += c.time_mismatches;
    if (c.compared != expected) ++short_agents;
    if (c.worst_m >= worst) {
      worst = c.worst_m;
      worst_id = id;
    }
  }
  std::printf(
      "| agents | hosts | mission [s] | discovery [s] | wall (clock start to end) [s] | wall per mission second [s] | "
      "samples compared | agents with missing samples | max |p_dds - p_sim| [m] "
      "|\n|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| %d | %d | %.1f | %.1f | %.1f | %.2f | %zu of %zu | %zu | %.3g (agent %d) |\n", n, hosts, duration_s,
              discovery_s, wall_s, wall_s / duration_s, compared, expected * ids.size(), short_agents, worst, worst_id);
  if (time_mismatches != 0) std::printf("%zu samples with another time stamp than the simulator's\n", time_mismatches);
  return (short_agents == 0 && worst <= 1e-6 && time_mismatches == 0) ? 0 : 1;
}
