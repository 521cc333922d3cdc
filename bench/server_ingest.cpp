// Mission server ingest at scale: a real swarm_server, N real agents in hosts of K
// (swarm_agent --ids, docs/agents.md "Agent hosts") flying a grid mission submitted over REST,
// and C SSE clients on that mission's telemetry. Reports the states the agents published (their
// own records, --record) against the states in the server's flight log
// (GET /missions/{id}/log?format=csv), the SSE batch-to-client lag (receive - built_ns), and the
// followers' steady formation RMS from the server's final metrics.
// "Published": the rows of the mission's span (t 0..duration, what the flight log covers).
// Results and how to reproduce them: docs/benchmarks.md "Mission server: ingest".
//
//   swarm_bench_server_ingest [--agents-per-process 50] [--clients 10] [--domain 126]
//                             [--mission missions/grid_200.json] [--out FILE.json]
//                             [--publish-queue N] [--server-profile FILE.xml]
// Exits 1 unless the targets hold: completed, >= 99.9 % recorded, SSE p99 <= 100 ms, every
// follower's steady RMS <= 10 mm.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "server_harness.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/flightlog/csv.hpp"

namespace {

using namespace swarm::servertest;

/// The (agent, seq) of every row of a sample CSV (agent record or flight log export).
/// `mission_span_s` > 0: only rows of a mission at mission time 0..span, the span the flight
/// log records (an agent keeps the mission's id for a moment after its end); `after` counts
/// the rows of the mission past it.
std::set<std::pair<int, std::uint32_t>> Keys(const std::string& text, const std::string& name,
                                             double mission_span_s = 0.0, std::size_t* after = nullptr) {
  std::istringstream in(text);
  std::set<std::pair<int, std::uint32_t>> out;
  for (const auto& r : swarm::flightlog::ReadCsv(in, name)) {
    if (mission_span_s > 0.0) {
      if (!r.mission_id || *r.mission_id == 0 || r.sample.t_s < 0.0) continue;
      if (r.sample.t_s > mission_span_s + 1e-9) {
        if (after != nullptr) ++*after;
        continue;
      }
    }
    out.insert({r.sample.agent_id, r.sample.seq});
  }
  return out;
}

/// CPU seconds (user + system) a running process has used so far, from /proc/PID/stat.
double ProcessCpuSeconds(int pid) {
  const std::string text = ReadText("/proc/" + std::to_string(pid) + "/stat");
  const auto close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return 0.0;
  std::istringstream in(text.substr(close + 2));
  std::string field;
  double utime = 0.0, stime = 0.0;
  for (int i = 3; i <= 15 && in >> field; ++i) {  // fields 14 and 15: utime, stime (ticks)
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// Sums of the hosts' publisher counters over every agent's --stats file (docs/agents.md).
struct PublisherCounts {
  std::uint64_t writes = 0, superseded = 0, failed = 0;
  double write_max_ms = 0.0, host_loop_max_ms = 0.0, host_cpu_s = 0.0, wall_s = 0.0;
};

PublisherCounts ReadPublisherCounts(const std::string& dir, const std::vector<int>& ids, std::size_t per_host) {
  PublisherCounts c;
  std::vector<double> host_cpu((ids.size() + per_host - 1) / per_host, 0.0);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    std::ifstream f(dir + "/agent" + std::to_string(ids[i]) + ".json");
    if (!f) continue;
    const json j = json::parse(f, nullptr, false);
    if (!j.is_object()) continue;
    c.writes += j.value("state_writes", 0ULL);
    c.superseded += j.value("state_samples_superseded", 0ULL);
    c.failed += j.value("state_write_failed", 0ULL);
    c.write_max_ms = std::max(c.write_max_ms, j.value("state_write_max_ms", 0.0));
    c.host_loop_max_ms = std::max(c.host_loop_max_ms, j.value("host_loop_work_max_ms", 0.0));
    c.wall_s = std::max(c.wall_s, j.value("wall_s", 0.0));
    // Every agent of a host reports the host's CPU, each when it wrote its file: the last.
    host_cpu[i / per_host] = std::max(host_cpu[i / per_host], j.value("host_cpu_s", 0.0));
  }
  for (const double s : host_cpu) c.host_cpu_s += s;
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Ingest benchmark of swarm_server with agent hosts (docs/benchmarks.md \"Mission server: ingest\")"};
  int per = 50, clients = 10, domain = 126, publish_queue = 0;
  std::string mission_file = Src("missions/grid_200.json"), out, server_profile;
  app.add_option("--agents-per-process", per, "agents per swarm_agent host")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--clients", clients, "SSE clients of the mission's telemetry")
      ->check(CLI::Range(0, 200))
      ->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--mission", mission_file, "mission to submit")->check(CLI::ExistingFile)->capture_default_str();
  app.add_option("--out", out, "also write the results as JSON here");
  app.add_option("--publish-queue", publish_queue, "the hosts' --publish-queue (0: their default)")
      ->check(CLI::Range(0, 64));
  app.add_option("--server-profile", server_profile, "the server's --profile (Fast DDS XML)")->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);

  const std::string mission_text = ReadText(mission_file);
  const swarm::core::Mission m = swarm::core::ParseMissionText(mission_text);
  const std::vector<int> ids = m.AgentIds();
  const std::string dir = TestDir("bench_ingest_" + std::to_string(ids.size()) + "_" + std::to_string(per));
  std::vector<std::string> server_args = {"--max-sse-clients", std::to_string(clients + 10)};
  if (!server_profile.empty()) server_args.insert(server_args.end(), {"--profile", server_profile});
  Server server(dir, domain, server_args);
  std::vector<std::unique_ptr<Proc>> hosts;
  for (std::size_t i = 0; i < ids.size(); i += static_cast<std::size_t>(per)) {
    std::string list;
    for (std::size_t k = i; k < std::min(ids.size(), i + static_cast<std::size_t>(per)); ++k) {
      list += (list.empty() ? "" : ",") + std::to_string(ids[k]);
    }
    const std::string pattern = dir + "/agent{id}";
    std::vector<std::string> cmd{AgentBin(),
                                 "--ids",
                                 list,
                                 "--domain",
                                 std::to_string(domain),
                                 "--record",
                                 pattern + ".csv",
                                 "--stats",
                                 pattern + ".json",
                                 "--rt-priority",
                                 "0",
                                 "--announce-period-s",
                                 "1"};
    if (publish_queue > 0) cmd.insert(cmd.end(), {"--publish-queue", std::to_string(publish_queue)});
    hosts.push_back(std::make_unique<Proc>(cmd, dir + "/host" + std::to_string(ids[i]) + ".log"));
  }
  std::printf("%zu agents in %zu hosts of %d, %d SSE clients, domain %d ...\n", ids.size(), hosts.size(), per, clients,
              domain);
  std::fflush(stdout);
  if (!WaitAgentsAlive(server, ids, 180.0)) {
    std::fprintf(stderr, "agents did not come up; see %s\n", dir.c_str());
    return 1;
  }
  auto c = server.Client(30.0);
  const Reply sub = PostJson(*c, "/api/v1/missions", mission_text);
  if (sub.status != 201) {
    std::fprintf(stderr, "mission refused (%d): %s\n", sub.status, sub.text.c_str());
    return 1;
  }
  const std::string id = sub.body["id"].get<std::string>();
  const std::string path = "/api/v1/missions/" + id + "/telemetry";
  SseLoadResult sse;
  std::thread readers([&] { sse = RunSseLoad(server, path, clients, m.duration_s + 10.0); });
  const json done = WaitMission(
      server, id, [](const json& j) { return j["status"] != "pending" && j["status"] != "running"; },
      m.duration_s + 180.0);
  readers.join();
  const json status_j = done.is_object() && done.contains("status") ? done["status"] : json("?");
  const std::string status = status_j.is_string() ? status_j.get_ref<const std::string&>() : "?";
  // The server's own counts (docs/server.md "Metrics"): received over DDS, and rejected.
  const double server_cpu_s = ProcessCpuSeconds(server.pid());
  std::vector<std::string> counters;
  {
    std::istringstream in(Get(*c, "/metrics").text);
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("swarm_samples_", 0) == 0) counters.push_back(line);
    }
  }
  for (auto& h : hosts) h->Signal(SIGTERM);
  for (auto& h : hosts) h->Stop(10.0);

  // Published: every row of the agents' own records of the mission. Recorded: the flight log.
  std::set<std::pair<int, std::uint32_t>> published;
  std::size_t after_end = 0;
  for (int a : ids) {
    const std::string f = dir + "/agent" + std::to_string(a) + ".csv";
    for (const auto& k : Keys(ReadText(f), f, m.duration_s, &after_end)) published.insert(k);
  }
  const PublisherCounts pubc = ReadPublisherCounts(dir, ids, static_cast<std::size_t>(per));
  const Reply log = Get(*c, "/api/v1/missions/" + id + "/log?format=csv");
  const auto logged = log.status == 200 ? Keys(log.text, "flight log") : std::set<std::pair<int, std::uint32_t>>{};
  std::size_t recorded = 0;
  for (const auto& k : published) recorded += logged.count(k);
  double worst_rms = 0.0, worst_max = 0.0;
  int worst_id = -1;
  if (done.contains("metrics") && done["metrics"].is_object()) {
    for (const auto& a : done["metrics"]["agents"]) {
      if (!a.contains("formation_rms_m") || !a["formation_rms_m"].is_number()) continue;
      if (a["formation_rms_m"].get<double>() > worst_rms) {
        worst_rms = a["formation_rms_m"].get<double>();
        worst_id = a["id"].get<int>();
      }
      if (a.contains("formation_max_m") && a["formation_max_m"].is_number())
        worst_max = std::max(worst_max, a["formation_max_m"].get<double>());
    }
  }
  const double pct =
      published.empty() ? 0.0 : 100.0 * static_cast<double>(recorded) / static_cast<double>(published.size());
  const json j = {{"agents", ids.size()},
                  {"hosts", hosts.size()},
                  {"clients", clients},
                  {"mission", m.name},
                  {"status", status},
                  {"published", published.size()},
                  {"published_after_end", after_end},
                  // The hosts' publisher threads over their whole life (idle time included):
                  // samples written to DDS, and samples dropped from a full queue before.
                  {"hosts_publisher",
                   {{"state_writes", pubc.writes},
                    {"superseded", pubc.superseded},
                    {"write_failed", pubc.failed},
                    {"write_max_ms", pubc.write_max_ms},
                    {"loop_work_max_ms", pubc.host_loop_max_ms},
                    {"cpu_s", pubc.host_cpu_s},
                    {"wall_s", pubc.wall_s}}},
                  {"flight_log_rows", logged.size()},
                  {"recorded", recorded},
                  {"recorded_pct", pct},
                  {"sse_clients_in_order", sse.clients_in_order},
                  {"sse_batches_per_client_min", sse.min_batches},
                  {"sse_gaps", sse.gaps},
                  {"sse_http_errors", sse.http_errors},
                  {"batch_to_client_ms",
                   {{"p50", Percentile(sse.fanout_latency_ms, 0.5)},
                    {"p99", Percentile(sse.fanout_latency_ms, 0.99)},
                    {"max", Percentile(sse.fanout_latency_ms, 1.0)},
                    {"n", sse.fanout_latency_ms.size()}}},
                  {"formation_rms_worst_mm", worst_rms * 1e3},
                  {"formation_rms_worst_id", worst_id},
                  {"formation_max_worst_mm", worst_max * 1e3},
                  {"server_cpu_s", server_cpu_s},
                  {"server_counters", counters}};
  std::printf("%s\n", j.dump(2).c_str());
  if (!out.empty()) std::ofstream(out) << j.dump(2) << "\n";
  // The targets (docs/benchmarks.md): each one missed is named.
  std::vector<std::string> missed;
  if (status != "completed") missed.push_back("the mission is " + status + ", not completed");
  if (pct < 99.9) missed.push_back("recorded " + std::to_string(pct) + " % < 99.9 %");
  if (clients > 0 && Percentile(sse.fanout_latency_ms, 0.99) > 100.0) missed.push_back("SSE batch lag p99 > 100 ms");
  if (worst_id < 0 || worst_rms > 0.010)
    missed.push_back("a follower's steady formation RMS > 10 mm (or none measured)");
  for (const auto& w : missed) std::fprintf(stderr, "target missed: %s\n", w.c_str());
  return missed.empty() ? 0 : 1;
}
