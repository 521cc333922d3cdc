// Mission server SSE fan-out: N concurrent clients of the live telemetry stream (or of a
// mission's stream) of a real swarm_server with real agents publishing at 100 Hz, for a
// while. Reports, per run: batches per client, gaps, clients that saw every batch in order,
// publish-to-client latency (client receive - agent publish stamp, per agent per batch) and
// batch-to-client latency (client receive - batch built), p50/p90/p99/max.
// Results and how to reproduce them: docs/benchmarks.md "Mission server".
//
//   swarm_bench_server_sse [--clients 50] [--duration-s 60] [--agents 5] [--domain D]
//                          [--mission FILE.json] [--out FILE.json]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "server_harness.hpp"

int main(int argc, char** argv) {
  using namespace swarm::servertest;
  CLI::App app{"SSE fan-out benchmark of swarm_server (docs/benchmarks.md \"Mission server\")"};
  int clients = 50, agents = 5, domain = -1;
  double duration_s = 60.0;
  std::string mission, out;
  app.add_option("--clients", clients, "concurrent SSE clients")->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--duration-s", duration_s, "how long each client reads")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--agents", agents, "swarm_agent processes, ids 0..N-1")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id (default: a free one in 100-229)")->check(CLI::Range(0, 232));
  app.add_option("--mission", mission, "fly this mission and read its stream instead of /api/v1/telemetry")
      ->check(CLI::ExistingFile);
  app.add_option("--out", out, "also write the results as JSON here");
  CLI11_PARSE(app, argc, argv);

  if (domain < 0) domain = TestDomain(4);
  const std::string dir = TestDir("bench_sse");
  Server server(dir, domain,
                {"--max-sse-clients", std::to_string(clients + 10), "--threads", std::to_string(clients + 64)});
  Agents procs(dir, domain);
  std::vector<int> ids;
  for (int id = 0; id < agents; ++id) {
    procs.Start(id);
    ids.push_back(id);
  }
  if (!WaitAgentsAlive(server, ids, 60.0)) {
    std::fprintf(stderr, "agents did not come up; see %s\n", dir.c_str());
    return 1;
  }
  std::string path = "/api/v1/telemetry";
  if (!mission.empty()) {
    auto c = server.Client();
    const Reply r = PostJson(*c, "/api/v1/missions", ReadText(mission));
    if (r.status != 201) {
      std::fprintf(stderr, "mission refused: %s\n", r.text.c_str());
      return 1;
    }
    path = "/api/v1/missions/" + r.body["id"].get<std::string>() + "/telemetry";
  }
  std::printf("%d clients x %.0f s on %s, %d agents at 100 Hz ...\n", clients, duration_s, path.c_str(), agents);
  std::fflush(stdout);
  const SseLoadResult r = RunSseLoad(server, path, clients, duration_s);
  auto pct = [](const std::vector<double>& v) {
    return json{{"p50", Percentile(v, 0.5)},
                {"p90", Percentile(v, 0.9)},
                {"p99", Percentile(v, 0.99)},
                {"max", Percentile(v, 1.0)},
                {"n", v.size()}};
  };
  const json j = {{"clients", clients},
                  {"duration_s", duration_s},
                  {"agents", agents},
                  {"path", path},
                  {"clients_in_order", r.clients_in_order},
                  {"batches_per_client_min", r.min_batches},
                  {"batches_per_client_max", r.max_batches},
                  {"gaps", r.gaps},
                  {"http_errors", r.http_errors},
                  {"publish_to_client_ms", pct(r.sample_latency_ms)},
                  {"batch_to_client_ms", pct(r.fanout_latency_ms)}};
  std::printf("%s\n", j.dump(2).c_str());
  if (!out.empty()) std::ofstream(out) << j.dump(2) << "\n";
  return r.clients_in_order == clients && r.gaps == 0 ? 0 : 1;
}
