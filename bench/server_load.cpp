// Mission server under load (issue 7 "Load"): a real swarm_server (default options) with N real
// swarm_agent processes publishing at 100 Hz, M concurrent SSE clients of the live telemetry
// stream, and mission submissions at a fixed rate (open loop: the k-th request is due at
// t0 + k / rate, whether or not the previous one has answered) for a while. Reports the
// submissions' status codes and latency, what the SSE clients saw (every batch in order,
// publish-to-client and batch-to-client latency), and the server's resident memory
// (VmRSS from /proc/<pid>/status, sampled every second) at the start, the end and its
// slope. Results and the command: docs/benchmarks.md "Mission server: load".
//
// The submitted missions are short (--mission-s, default 1 s) and use every agent. The server
// flies missions one at a time in submission order (docs/server.md), each with a 2 s start
// delay, so at 20 submissions/s nearly all of them queue (201, status pending): the load
// measured is the submission path (validation, a durable SQLite commit, the queue) next to
// the flights and the SSE fan-out, not 20 flights per second. --abort-queued aborts each
// accepted mission right away (one more mutating request each), which keeps the queue empty.
//
//   swarm_bench_server_load [--sse-clients 100] [--rate 20] [--duration-s 60] [--agents 10]
//                           [--mission-s 1] [--abort-queued] [--prime-s 0] [--domain D] [--out FILE.json]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "server_harness.hpp"

namespace {

using namespace swarm::servertest;

/// kB from a /proc/<pid>/status line ("VmRSS:", "VmHWM:"); -1 if the process is gone.
long ProcStatusKb(int pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::strtol(line.c_str() + key.size(), nullptr, 10);
  }
  return -1;
}

/// Leader 0 on paper mission 1's spiral, followers 1..n-1 in rows of 3 behind it.
std::string LoadMission(int agents, double duration_s) {
  json j = json::parse(ReadText(Src("missions/paper_mission1.json")));
  j["name"] = "load";
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2;
  json slots = json::array();
  for (int i = 1; i < agents; ++i) {
    const int row = (i - 1) / 3, col = (i - 1) % 3;
    slots.push_back({{"id", i}, {"offset_m", {-1.5 * (row + 1), 1.5 * (col - 1)}}});
  }
  j["formation"] = {{"law", "ismc"}, {"slots", slots}};
  return j.dump();
}

json Pct(const std::vector<double>& v) {
  return {{"p50", Percentile(v, 0.5)},
          {"p90", Percentile(v, 0.9)},
          {"p99", Percentile(v, 0.99)},
          {"max", Percentile(v, 1.0)},
          {"n", v.size()}};
}

/// Least-squares slope of y over x.
double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<double>(x.size());
  if (x.size() < 2) return 0.0;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double d = n * sxx - sx * sx;
  return d != 0.0 ? (n * sxy - sx * sy) / d : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Load benchmark of swarm_server: SSE clients + mission submissions + live agents "
      "(docs/benchmarks.md \"Mission server: load\")"};
  int sse_clients = 100, agents = 10, domain = -1, submitters = 4;
  double rate = 20.0, duration_s = 60.0, mission_s = 1.0, warmup_s = 65.0, prime_s = 0.0;
  bool abort_queued = false;
  std::string out;
  app.add_option("--sse-clients", sse_clients, "concurrent clients of /api/v1/telemetry")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--rate", rate, "mission submissions per second")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  app.add_option("--duration-s", duration_s, "how long the load lasts")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--agents", agents, "swarm_agent processes, ids 0..N-1 (normal scheduling)")
      ->check(CLI::Range(2, 64))
      ->capture_default_str();
  app.add_option("--warmup-s", warmup_s,
                 "SSE clients and agents only, before the submissions (the live stream's 60 s ring fills)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  app.add_option("--prime-s", prime_s,
                 "submit (and abort) at --rate during the last PRIME_S seconds of the warm-up too, so that "
                 "every HTTP connection thread has served requests before the measured window")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  app.add_option("--mission-s", mission_s, "duration of each submitted mission")
      ->check(CLI::Range(0.1, 60.0))
      ->capture_default_str();
  app.add_option("--submitters", submitters, "client threads sharing the submission schedule")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_flag("--abort-queued", abort_queued, "abort each accepted mission at once (keeps the queue empty)");
  app.add_option("--domain", domain, "DDS domain id (default: a free one in 100-229)")->check(CLI::Range(0, 232));
  app.add_option("--out", out, "also write the results as JSON here");
  CLI11_PARSE(app, argc, argv);
  if (prime_s > warmup_s) {
    std::fprintf(stderr, "--prime-s %.0f must not exceed --warmup-s %.0f\n", prime_s, warmup_s);
    return 2;
  }

  // Normal scheduling for the agents (bench/dds_scale.cpp): ten SCHED_FIFO processes would
  // take this 2-core machine from everything else.
  setenv("SWARM_TEST_AGENT_RT", "0", 1);
  if (domain < 0) domain = TestDomain(3);
  const std::string dir = TestDir("bench_load");
  Server server(dir, domain);
  Agents procs(dir, domain);
  std::vector<int> ids;
  for (int id = 0; id < agents; ++id) {
    procs.Start(id, {"--rt-priority", "0"});
    ids.push_back(id);
  }
  if (!WaitAgentsAlive(server, ids, 90.0)) {
    std::fprintf(stderr, "agents did not come up; see %s\n", dir.c_str());
    return 1;
  }
  const std::string mission = LoadMission(agents, mission_s);
  {
    auto c = server.Client();
    const Reply r = PostJson(*c, "/api/v1/missions", mission);  // warm-up, and a check of the mission
    if (r.status != 201) {
      std::fprintf(stderr, "the load mission was refused: %s\n", r.text.c_str());
      return 1;
    }
  }
  std::printf("%d SSE clients, %.1f submissions/s of %.1f s missions for %.0f s, %d agents at 100 Hz%s ...\n",
              sse_clients, rate, mission_s, duration_s, agents, abort_queued ? ", each aborted at once" : "");
  std::fflush(stdout);

  // SSE clients: connected before the submissions start, reading until after they end.
  const double lead_s = std::max(3.0, warmup_s), tail_s = 3.0;
  SseLoadResult sse;
  std::thread sse_thread([&] {
    if (sse_clients > 0) sse = RunSseLoad(server, "/api/v1/telemetry", sse_clients, lead_s + duration_s + tail_s);
  });
  // Server memory, every second, from the warm-up on (t = 0: the submissions start).
  std::atomic<bool> sampling{true};
  std::vector<double> rss_t, rss_kb;
  long hwm_kb = 0;
  const auto load_start =
      std::chrono::steady_clock::now() +
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(lead_s));
  std::thread sampler([&] {
    const auto t0 = load_start;
    while (sampling.load()) {
      const long kb = ProcStatusKb(server.pid(), "VmRSS:");
      if (kb > 0) {
        rss_t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        rss_kb.push_back(static_cast<double>(kb));
      }
      SleepS(1.0);
    }
    hwm_kb = ProcStatusKb(server.pid(), "VmHWM:");
  });

  // Submissions, open loop: `n` of them from t0 on at `rate`; recorded only if `record`.
  std::mutex mu;
  std::map<int, int> codes;
  std::map<int, int> abort_codes;
  std::map<int, int> prime_codes;
  std::vector<double> submit_ms, abort_ms;
  auto submit = [&](std::chrono::steady_clock::time_point t0, long n, bool record) {
    std::vector<std::thread> subs;
    for (int w = 0; w < submitters; ++w) {
      subs.emplace_back([&, w] {
        auto c = server.Client(30.0);
        for (long k = w; k < n; k += submitters) {
          std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                 std::chrono::duration<double>(static_cast<double>(k) / rate)));
          const auto a = std::chrono::steady_clock::now();
          const Reply r = PostJson(*c, "/api/v1/missions", mission);
          const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
          int ac = 0;
          double ams = 0.0;
          if (abort_queued && r.status == 201) {
            const auto b = std::chrono::steady_clock::now();
            ac = PostJson(*c, "/api/v1/missions/" + r.body["id"].get<std::string>() + "/abort", "").status;
            ams = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b).count();
          }
          std::lock_guard<std::mutex> lock(mu);
          if (!record) {
            ++prime_codes[r.status];
            if (ac != 0) ++prime_codes[ac];
            continue;
          }
          ++codes[r.status];
          submit_ms.push_back(ms);
          if (ac != 0) {
            ++abort_codes[ac];
            abort_ms.push_back(ams);
          }
        }
      });
    }
    for (auto& t : subs) t.join();
  };
  if (prime_s > 0.0) {
    const auto p0 = load_start - std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(prime_s));
    std::this_thread::sleep_until(p0);
    submit(p0, std::llround(rate * prime_s) - 1, false);
  }
  std::this_thread::sleep_until(load_start);
  const auto total = static_cast<long>(std::llround(rate * duration_s));
  const auto t0 = load_start;
  submit(t0, total, true);
  const double submit_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sse_thread.join();
  sampling.store(false);
  sampler.join();

  json health, missions;
  std::string metrics;
  {
    auto c = server.Client();
    health = Get(*c, "/api/v1/health").body;
    metrics = Get(*c, "/metrics").text;
    for (const char* st : {"pending", "running", "completed", "aborted", "failed"}) {
      missions[st] = Get(*c, std::string("/api/v1/missions?limit=1&status=") + st).body["total"];
    }
  }
  auto metric = [&](const std::string& name) -> json {
    const std::size_t p = metrics.find("\n" + name + " ");
    if (p == std::string::npos) return nullptr;
    return std::strtod(metrics.c_str() + p + name.size() + 2, nullptr);
  };
  json codes_j = json::object(), abort_j = json::object();
  int errors = 0;
  for (const auto& [code, n] : codes) {
    codes_j[std::to_string(code)] = n;
    if (code != 201) errors += n;
  }
  for (const auto& [code, n] : abort_codes) {
    abort_j[std::to_string(code)] = n;
    if (code != 200) errors += n;
  }
  // Memory during the load (t in [0, duration]): first, last, highest, slope; and at the
  // start of the warm-up.
  std::vector<double> late_t, late_kb;
  for (std::size_t i = 0; i < rss_t.size(); ++i) {
    if (rss_t[i] >= 0.0 && rss_t[i] <= duration_s + 0.5) {
      late_t.push_back(rss_t[i]);
      late_kb.push_back(rss_kb[i]);
    }
  }
  json rss_series = json::array();
  for (std::size_t i = 0; i < rss_t.size(); ++i) rss_series.push_back({std::round(rss_t[i]), rss_kb[i]});
  const json j = {
      {"sse_clients", sse_clients},
      {"rate_per_s", rate},
      {"duration_s", duration_s},
      {"agents", agents},
      {"mission_s", mission_s},
      {"abort_queued", abort_queued},
      {"prime_s", prime_s},
      {"prime_codes",
       [&] {
         json pj = json::object();
         for (const auto& [code, n] : prime_codes) pj[std::to_string(code)] = n;
         return pj;
       }()},
      {"submissions", {{"sent", total}, {"wall_s", submit_wall_s}, {"codes", codes_j}, {"latency_ms", Pct(submit_ms)}}},
      {"aborts", {{"codes", abort_j}, {"latency_ms", Pct(abort_ms)}}},
      {"errors", errors},
      {"sse",
       {{"clients_in_order", sse.clients_in_order},
        {"http_errors", sse.http_errors},
        {"gaps", sse.gaps},
        {"batches_per_client_min", sse.min_batches},
        {"batches_per_client_max", sse.max_batches},
        {"publish_to_client_ms", Pct(sse.sample_latency_ms)},
        {"publish_to_client_publishing_ms", Pct(sse.sample_latency_publishing_ms)},
        {"batch_to_client_ms", Pct(sse.fanout_latency_ms)}}},
      {"server_rss_kb",
       {{"warmup_start", rss_kb.empty() ? json(nullptr) : json(rss_kb.front())},
        {"load_start", late_kb.empty() ? json(nullptr) : json(late_kb.front())},
        {"load_end", late_kb.empty() ? json(nullptr) : json(late_kb.back())},
        {"load_max", late_kb.empty() ? json(nullptr) : json(*std::max_element(late_kb.begin(), late_kb.end()))},
        {"hwm", hwm_kb},
        {"load_slope_kb_per_min", Slope(late_t, late_kb) * 60.0},
        {"series_t_s_kb", rss_series}}},
      {"missions_by_status", missions},
      {"server",
       {{"missions_dispatched_total", metric("swarm_missions_dispatched_total")},
        {"sse_dropped_clients_total", metric("swarm_sse_dropped_clients_total")},
        {"samples_received_total", metric("swarm_samples_received_total")},
        {"leader_losses_total", metric("swarm_leader_losses_total")},
        {"health", health.is_object() ? health["status"] : json(nullptr)}}}};
  std::printf("%s\n", j.dump(2).c_str());
  if (!out.empty()) std::ofstream(out) << j.dump(2) << "\n";
  const bool sse_ok =
      sse_clients == 0 || (sse.clients_in_order == sse_clients && sse.gaps == 0 && sse.http_errors == 0);
  return errors == 0 && sse_ok ? 0 : 1;
}
