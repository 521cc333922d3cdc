// The neighbour exchange of collision avoidance (docs/MATH.md §11, issue 29), measured before
// it is built: every agent must know the states of the agents around it. Two designs, each
// flown by H host processes of N/H agents publishing at RATE Hz on the benchmark's own topics
// (no AgentCore, no mission: the DDS cost only):
//   per-agent  every agent writes its own state topic (idl::AgentState, as today) and every
//              host reads every other host's agents' topics: N (H - 1) reader-writer pairs
//              (N (N - 1) when every agent is its own process);
//   per-host   every host writes one sample per period with all of its agents
//              (idl::HostStates, the agents' swarm/host_states type) on one topic keyed by
//              host, and reads the others': H^2 matched pairs; a host's own agents need no DDS.
// Reports per design: discovery (until every host's endpoints are matched), matched
// endpoints, CPU per agent over the publishing window, the states delivered of those
// expected, and latency (stamp at write to the reader's listener, CLOCK_REALTIME).
// Results and how to reproduce them: docs/benchmarks.md "DDS neighbour exchange".
//
//   swarm_bench_dds_neighbors [--agents 200] [--hosts 2] [--design both|per-agent|per-host]
//                             [--rate-hz 100] [--duration-s 10] [--domain 76] [--out FILE.json]
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "swarm/dds/clock.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::bench {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;
using json = nlohmann::json;
using eprosima::fastrtps::types::ReturnCode_t;

double CpuSelf() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// What a host's readers saw (listener threads).
struct Received {
  std::mutex mu;
  std::uint64_t states = 0;
  std::vector<std::int64_t> latency_ns;
  void Add(std::int64_t stamp_ns, std::uint64_t n) {
    const std::int64_t now = dds::RealNs();
    std::lock_guard<std::mutex> lock(mu);
    states += n;
    if (latency_ns.size() < latency_ns.capacity()) latency_ns.push_back(now - stamp_ns);
  }
};

template <typename T>
struct Listener : fdds::DataReaderListener {
  Received* rx = nullptr;
  int own_host = -1;
  std::atomic<bool>* counting = nullptr;
  T buf{};
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    while (r->take_next_sample(&buf, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || !counting->load()) continue;
      if constexpr (std::is_same_v<T, idl::HostStates>) {
        if (static_cast<int>(buf.host()) == own_host) continue;  // its own agents need no DDS
        rx->Add(buf.stamp_ns(), buf.agents().size());
      } else {
        rx->Add(buf.stamp_ns(), 1);
      }
    }
  }
};

struct HostArgs {
  std::string design, dir;
  int agents = 200, hosts = 2, index = 0, domain = 76;
  double rate_hz = 100.0, duration_s = 10.0;
};

bool Exists(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p, ec);
}

/// One host process: its participant and endpoints, discovery, then RATE Hz for DURATION.
int RunHost(const HostArgs& a) {
  const bool per_host = a.design == "per-host";
  const int k = a.agents / a.hosts, first = a.index * k;
  auto* f = fdds::DomainParticipantFactory::get_instance();
  const std::int64_t t0 = dds::MonoNs();
  fdds::DomainParticipant* p =
      f->create_participant(static_cast<fdds::DomainId_t>(a.domain), fdds::PARTICIPANT_QOS_DEFAULT);
  if (p == nullptr) return 2;
  fdds::TypeSupport state_type(new idl::AgentStatePubSubType()), host_type(new idl::HostStatesPubSubType());
  state_type.register_type(p);
  host_type.register_type(p);
  fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  dds::StateTiming timing;
  timing.publish_period_s = 1.0 / a.rate_hz;
  const fdds::DataWriterQos wq = dds::StateWriterQos(dds::Mode::kRealtime, timing);
  const fdds::DataReaderQos rq = dds::StateReaderQos(dds::Mode::kRealtime, timing);

  Received rx;
  rx.latency_ns.reserve(1 << 20);
  std::atomic<bool> counting{false};
  std::vector<fdds::Topic*> topics;
  std::vector<fdds::DataWriter*> writers;
  std::vector<fdds::DataReader*> readers;
  std::vector<std::unique_ptr<Listener<idl::AgentState>>> state_listeners;
  Listener<idl::HostStates> host_listener;
  host_listener.rx = &rx;
  host_listener.own_host = a.index;
  host_listener.counting = &counting;
  if (per_host) {
    fdds::Topic* t = p->create_topic("bench/host_states", host_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    topics.push_back(t);
    writers.push_back(pub->create_datawriter(t, wq));
    readers.push_back(sub->create_datareader(t, rq, &host_listener));
  } else {
    for (int id = 0; id < a.agents; ++id) {
      fdds::Topic* t = p->create_topic("bench/agent/" + std::to_string(id) + "/state", state_type.get_type_name(),
                                       fdds::TOPIC_QOS_DEFAULT);
      topics.push_back(t);
      if (id >= first && id < first + k) {
        writers.push_back(pub->create_datawriter(t, wq));
      } else {
        auto l = std::make_unique<Listener<idl::AgentState>>();
        l->rx = &rx;
        l->counting = &counting;
        readers.push_back(sub->create_datareader(t, rq, l.get()));
        state_listeners.push_back(std::move(l));
      }
    }
  }
  for (auto* w : writers) {
    if (w == nullptr) return 2;
  }
  for (auto* r : readers) {
    if (r == nullptr) return 2;
  }

  // Discovery: every reader matched its writer(s), every writer its remote reader(s).
  const int want_reader = per_host ? a.hosts : 1, want_writer = per_host ? a.hosts : a.hosts - 1;
  auto matched = [&](int& endpoints) {
    bool all = true;
    endpoints = 0;
    for (auto* r : readers) {
      fdds::SubscriptionMatchedStatus s;
      r->get_subscription_matched_status(s);
      endpoints += s.current_count;
      all = all && s.current_count >= want_reader;
    }
    for (auto* w : writers) {
      fdds::PublicationMatchedStatus s;
      w->get_publication_matched_status(s);
      endpoints += s.current_count;
      all = all && s.current_count >= want_writer;
    }
    return all;
  };
  int endpoints = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!matched(endpoints) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const bool discovered = matched(endpoints);
  const double discovery_s = static_cast<double>(dds::MonoNs() - t0) * 1e-9;
  std::ofstream(fs::path(a.dir) / ("ready." + std::to_string(a.index))) << discovery_s << "\n";
  while (!Exists(fs::path(a.dir) / "go")) std::this_thread::sleep_for(std::chrono::milliseconds(5));

  // Publishing: RATE Hz on the monotonic grid for DURATION.
  std::vector<idl::AgentState> states(static_cast<std::size_t>(k));
  idl::HostStates batch;
  batch.host(static_cast<std::uint64_t>(a.index));
  batch.agents().resize(static_cast<std::size_t>(k));
  const auto period_ns = static_cast<std::int64_t>(1e9 / a.rate_hz);
  const auto periods = static_cast<std::uint64_t>(a.duration_s * a.rate_hz);
  counting.store(true);
  const double cpu0 = CpuSelf();
  const std::int64_t w0 = dds::MonoNs();
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (std::uint64_t n = 0; n < periods; ++n) {
    next.tv_nsec += period_ns;
    while (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    const std::int64_t stamp = dds::RealNs();
    const double t = static_cast<double>(n) / a.rate_hz;
    if (per_host) {
      for (int i = 0; i < k; ++i) {
        idl::NeighborState& s = batch.agents()[static_cast<std::size_t>(i)];
        s.agent_id(static_cast<std::uint16_t>(first + i));
        s.mission_time_s(t);
        s.position_m()[0] = t;
      }
      batch.seq(static_cast<std::uint32_t>(n));
      batch.stamp_ns(stamp);
      writers[0]->write(&batch);
    } else {
      for (int i = 0; i < k; ++i) {
        idl::AgentState& s = states[static_cast<std::size_t>(i)];
        s.agent_id(static_cast<std::uint16_t>(first + i));
        s.seq(static_cast<std::uint32_t>(n));
        s.mission_time_s(t);
        s.stamp_ns(stamp);
        writers[static_cast<std::size_t>(i)]->write(&s);
      }
    }
  }
  const double window_s = static_cast<double>(dds::MonoNs() - w0) * 1e-9;
  const double cpu_s = CpuSelf() - cpu0;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last samples in flight
  counting.store(false);

  json out;
  {
    std::lock_guard<std::mutex> lock(rx.mu);
    std::sort(rx.latency_ns.begin(), rx.latency_ns.end());
    auto pct = [&](double q) {
      const auto& v = rx.latency_ns;
      return v.empty() ? 0.0
                       : static_cast<double>(
                             v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]) *
                             1e-3;
    };
    out = {{"host", a.index},
           {"discovered", discovered},
           {"discovery_s", discovery_s},
           {"matched_endpoints", endpoints},
           {"readers", readers.size()},
           {"writers", writers.size()},
           {"cpu_s", cpu_s},
           {"window_s", window_s},
           {"states_received", rx.states},
           {"states_expected", static_cast<double>(a.agents - k) * static_cast<double>(periods)},
           {"latency_us_p50", pct(0.5)},
           {"latency_us_p99", pct(0.99)}};
  }
  for (auto* r : readers) sub->delete_datareader(r);
  for (auto* w : writers) pub->delete_datawriter(w);
  p->delete_subscriber(sub);
  p->delete_publisher(pub);
  for (auto* t : topics) p->delete_topic(t);
  f->delete_participant(p);
  std::ofstream(fs::path(a.dir) / ("host." + std::to_string(a.index) + ".json")) << out.dump() << "\n";
  return discovered ? 0 : 1;
}

/// Runs one design: H host processes of this program, then their reports summed up.
json RunDesign(const std::string& self, HostArgs a) {
  a.dir = (fs::temp_directory_path() / ("swarm_bench_neighbors." + std::to_string(getpid()) + "." + a.design)).string();
  fs::remove_all(a.dir);
  fs::create_directories(a.dir);
  std::vector<pid_t> pids;
  for (int i = 0; i < a.hosts; ++i) {
    const pid_t pid = fork();
    if (pid == 0) {
      const std::vector<std::string> args = {self,
                                             "--host-index",
                                             std::to_string(i),
                                             "--design",
                                             a.design,
                                             "--agents",
                                             std::to_string(a.agents),
                                             "--hosts",
                                             std::to_string(a.hosts),
                                             "--rate-hz",
                                             std::to_string(a.rate_hz),
                                             "--duration-s",
                                             std::to_string(a.duration_s),
                                             "--domain",
                                             std::to_string(a.domain),
                                             "--dir",
                                             a.dir};
      std::vector<char*> argv;
      for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
      argv.push_back(nullptr);
      execv(self.c_str(), argv.data());
      _exit(127);
    }
    pids.push_back(pid);
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < a.hosts; ++i) {
    while (!Exists(fs::path(a.dir) / ("ready." + std::to_string(i))) &&
           std::chrono::steady_clock::now() - t0 < std::chrono::seconds(150)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  std::ofstream(fs::path(a.dir) / "go") << "go\n";
  int failed = 0;
  for (const pid_t pid : pids) {
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) ++failed;
  }
  json hosts = json::array();
  double discovery = 0.0, cpu = 0.0, window = 0.0, received = 0.0, expected = 0.0;
  int endpoints = 0;
  std::vector<double> p50, p99;
  for (int i = 0; i < a.hosts; ++i) {
    std::ifstream in(fs::path(a.dir) / ("host." + std::to_string(i) + ".json"));
    if (!in) continue;
    const json h = json::parse(in);
    hosts.push_back(h);
    discovery = std::max(discovery, h["discovery_s"].get<double>());
    cpu += h["cpu_s"].get<double>();
    window = std::max(window, h["window_s"].get<double>());
    received += h["states_received"].get<double>();
    expected += h["states_expected"].get<double>();
    endpoints += h["matched_endpoints"].get<int>();
    p50.push_back(h["latency_us_p50"].get<double>());
    p99.push_back(h["latency_us_p99"].get<double>());
  }
  fs::remove_all(a.dir);
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  return {{"design", a.design},
          {"agents", a.agents},
          {"hosts", a.hosts},
          {"rate_hz", a.rate_hz},
          {"failed_hosts", failed},
          {"discovery_s", discovery},
          {"matched_endpoints", endpoints},
          {"cpu_percent_of_a_core", window > 0.0 ? 100.0 * cpu / window : 0.0},
          {"cpu_us_per_agent_period", window > 0.0 ? 1e6 * cpu / (window * a.rate_hz * a.agents) : 0.0},
          {"delivered", expected > 0.0 ? received / expected : 0.0},
          {"latency_us_p50", median(p50)},
          {"latency_us_p99", median(p99)},
          {"per_host", hosts}};
}

}  // namespace
}  // namespace swarm::bench

int main(int argc, char** argv) {
  using namespace swarm::bench;
  CLI::App app{"The neighbour exchange's two designs over DDS (docs/benchmarks.md \"DDS neighbour exchange\")"};
  HostArgs a;
  std::string design = "both", out;
  int index = -1;
  app.add_option("--agents", a.agents, "agents in all (split evenly over the hosts)")->check(CLI::Range(2, 1024));
  app.add_option("--hosts", a.hosts, "host processes")->check(CLI::Range(2, 64));
  app.add_option("--design", design, "both, per-agent or per-host")
      ->check(CLI::IsMember({"both", "per-agent", "per-host"}));
  app.add_option("--rate-hz", a.rate_hz, "publish rate")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--duration-s", a.duration_s, "publishing window")->check(CLI::Range(1.0, 600.0));
  app.add_option("--domain", a.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--out", out, "also write the results as JSON");
  app.add_option("--host-index", index, "internal: run as host INDEX")->group("");
  app.add_option("--dir", a.dir, "internal: the run's directory")->group("");
  CLI11_PARSE(app, argc, argv);
  if (a.agents % a.hosts != 0) {
    std::fprintf(stderr, "swarm_bench_dds_neighbors: --agents %d is not a multiple of --hosts %d\n", a.agents, a.hosts);
    return 2;
  }
  if (index >= 0) {
    a.index = index;
    a.design = design;
    return RunHost(a);
  }
  const std::string self = std::filesystem::canonical("/proc/self/exe").string();
  nlohmann::json results = nlohmann::json::array();
  std::printf(
      "| design | agents | hosts | discovery | matched endpoints | CPU (all hosts) | CPU per agent-period | "
      "delivered | latency p50 / p99 |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const std::string d : {"per-agent", "per-host"}) {
    if (design != "both" && design != d) continue;
    a.design = d;
    const nlohmann::json r = RunDesign(self, a);
    results.push_back(r);
    std::printf("| %s | %d | %d | %.2f s | %d | %.1f %% of a core | %.2f us | %.2f %% | %.0f / %.0f us |%s\n",
                d.c_str(), a.agents, a.hosts, r["discovery_s"].get<double>(), r["matched_endpoints"].get<int>(),
                r["cpu_percent_of_a_core"].get<double>(), r["cpu_us_per_agent_period"].get<double>(),
                100.0 * r["delivered"].get<double>(), r["latency_us_p50"].get<double>(),
                r["latency_us_p99"].get<double>(), r["failed_hosts"].get<int>() > 0 ? " (a host failed)" : "");
    std::fflush(stdout);
  }
  if (!out.empty()) std::ofstream(out) << results.dump(2) << "\n";
  return 0;
}
