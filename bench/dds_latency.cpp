// DDS agents: leader-to-follower one-way latency, p50 and p99, from the timestamps in the
// samples (stamp_ns at write, CLOCK_REALTIME at the follower's listener), beside a raw
// Fast DDS probe that publishes the same payload type at the same rate in the same run.
// Results and how to reproduce them: docs/benchmarks.md "DDS agents".
//
//   swarm_bench_dds_latency [--domain 70] [--duration-s 20] [--out FILE.json]
//   swarm_bench_dds_latency --security [--domain 70] [--duration-s 20] [--out FILE.json]
// --security: the same 3-agent mission flown twice at once, without DDS Security on DOMAIN and
// with it (scripts/make_pki.sh, docs/security.md) on DOMAIN+1, side by side under the same
// machine load; no raw probe.
#include <sched.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "../tests/agent/agent_harness.hpp"
#include "swarm/dds/clock.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::bench {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;
using test::Proc;

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop.store(true); }

using dds::RealNs;  // swarm/dds/clock.hpp

constexpr const char* kProbeTopic = "bench/probe";

/// The raw probe: plain Fast DDS entities (no swarm::dds wrappers, no AgentCore), the same
/// payload type and state QoS as the agents. Publisher at `rate_hz`, or subscriber that
/// records recv - stamp and writes p50/p99 to `out` at exit.
int Probe(bool publisher, int domain, double rate_hz, const std::string& out) {
  // The same scheduling as the agents of the benchmark (test::Swarm starts them with
  // --rt-priority 10), so that the comparison is about the code path only.
  sched_param sp{};
  sp.sched_priority = 10;
  sched_setscheduler(0, SCHED_FIFO, &sp);
  auto* f = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* p =
      f->create_participant(static_cast<fdds::DomainId_t>(domain), fdds::PARTICIPANT_QOS_DEFAULT);
  fdds::TypeSupport type(new idl::AgentStatePubSubType());
  type.register_type(p);
  fdds::Topic* topic = p->create_topic(kProbeTopic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  dds::StateTiming timing;  // the agents' default deadline and lease
  timing.publish_period_s = 1.0 / rate_hz;
  int rc = 0;
  if (publisher) {
    fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    fdds::DataWriter* w = pub->create_datawriter(topic, dds::StateWriterQos(dds::Mode::kRealtime, timing));
    idl::AgentState s;
    s.agent_id(999);
    const auto period = static_cast<std::int64_t>(1e9 / rate_hz);
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    std::uint32_t seq = 0;
    while (!g_stop.load()) {
      next.tv_nsec += period;
      while (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
      s.seq(seq++);
      s.mission_time_s(seq * 1e-2);
      s.position_m()[0] = seq;
      s.stamp_ns(RealNs());
      w->write(&s);
    }
    pub->delete_datawriter(w);
    p->delete_publisher(pub);
  } else {
    struct Listener : fdds::DataReaderListener {
      std::mutex mu;
      std::vector<std::int64_t> lat;
      idl::AgentState buf;
      void on_data_available(fdds::DataReader* r) override {
        fdds::SampleInfo info;
        while (r->take_next_sample(&buf, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;
          const std::int64_t now = RealNs();
          std::lock_guard<std::mutex> lock(mu);
          lat.push_back(now - buf.stamp_ns());
        }
      }
    } listener;
    listener.lat.reserve(1 << 20);
    fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    fdds::DataReader* r = sub->create_datareader(topic, dds::StateReaderQos(dds::Mode::kRealtime, timing), &listener);
    while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    r->set_listener(nullptr);
    sub->delete_datareader(r);
    p->delete_subscriber(sub);
    std::vector<std::int64_t> lat;
    {
      std::lock_guard<std::mutex> lock(listener.mu);
      lat = listener.lat;
    }
    std::sort(lat.begin(), lat.end());
    auto pct = [&](double q) {
      return lat.empty()
                 ? 0.0
                 : static_cast<double>(
                       lat[std::min(lat.size() - 1, static_cast<std::size_t>(q * static_cast<double>(lat.size())))]) *
                       1e-3;
    };
    nlohmann::json j = {{"latency_us",
                         {{"samples", lat.size()},
                          {"p50", pct(0.5)},
                          {"p90", pct(0.9)},
                          {"p99", pct(0.99)},
                          {"max", lat.empty() ? 0.0 : static_cast<double>(lat.back()) * 1e-3}}}};
    std::ofstream(out) << j.dump(2) << "\n";
    rc = lat.empty() ? 1 : 0;
  }
  p->delete_topic(topic);
  f->delete_participant(p);
  return rc;
}

/// Plain vs secured swarm, flown at the same time (docs/benchmarks.md "DDS Security overhead").
int RunSecurity(int domain, double duration_s, const std::string& out_path) {
  const std::string dir = test::TestDir("bench_dds_latency_security");
  const std::string pki = dir + "/pki";
  const std::string cmd = "bash " + test::Src("scripts/make_pki.sh") + " " + pki + " --agents 0-2 >/dev/null";
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "make_pki.sh failed\n");
    return 1;
  }
  const std::string mission = test::MissionVariant(
      "missions/paper_mission1.json", dir, "mission.json",
      {{"duration_s", std::to_string(duration_s)}, {"steady_from_s", std::to_string(duration_s / 2)}});
  const std::vector<std::string> sec = {"--security-dir", pki};
  fs::create_directories(dir + "/plain");
  fs::create_directories(dir + "/secure");
  int rc = 0;
  nlohmann::json result = {
      {"duration_s", duration_s}, {"plain", nlohmann::json::object()}, {"secure", nlohmann::json::object()}};
  {
    test::Swarm plain(domain, dir + "/plain");
    test::Swarm secure(domain + 1, dir + "/secure");
    dds::ParticipantOptions so;
    so.security = dds::SecurityFilesIn(pki, "server");
    test::Watcher wp(domain);
    test::Watcher ws(domain + 1, "", so);
    for (int id : {0, 1, 2}) {
      plain.StartAgent(id);
      secure.StartAgent(id, sec);
    }
    if (!wp.WaitFor([](const auto& a) { return a.size() >= 3; }, 40) ||
        !ws.WaitFor([](const auto& a) { return a.size() >= 3; }, 40)) {
      std::fprintf(stderr, "agents did not come up\n");
      return 1;
    }
    const auto mp = plain.StartMission(mission, 2);
    const auto ms = secure.StartMission(mission, 2, sec);
    if (!wp.WaitMissionTime({0, 1, 2}, duration_s + 0.2, duration_s + 40, mp) ||
        !ws.WaitMissionTime({0, 1, 2}, duration_s + 0.2, duration_s + 40, ms)) {
      std::fprintf(stderr, "mission did not finish\n");
      return 1;
    }
    plain.StopAll(5.0);
    secure.StopAll(5.0);
    std::printf(
        "| agent 0 -> agent N | DDS Security | samples | p50 [us] | p90 [us] | p99 [us] | max [us] |\n"
        "|---|---|---|---|---|---|---|\n");
    std::map<std::string, std::pair<double, double>> worst;  // p50, p99 of the worst follower
    for (const auto& [name, sw] : {std::pair<std::string, test::Swarm*>{"plain", &plain}, {"secure", &secure}}) {
      for (int id : {1, 2}) {
        const auto l = test::ReadJson(sw->Stats(id))["latency_us"];
        result[name][std::to_string(id)] = l;
        worst[name].first = std::max(worst[name].first, l["p50"].get<double>());
        worst[name].second = std::max(worst[name].second, l["p99"].get<double>());
        std::printf("| agent 0 -> agent %d | %s | %zu | %.0f | %.0f | %.0f | %.0f |\n", id,
                    name == "plain" ? "off" : "on (PKI-DH, Access-Permissions, AES-GCM)",
                    l["samples"].get<std::size_t>(), l["p50"].get<double>(), l["p90"].get<double>(),
                    l["p99"].get<double>(), l["max"].get<double>());
        if (l["samples"].get<std::size_t>() == 0) rc = 1;
      }
    }
    const double r50 = worst["secure"].first / worst["plain"].first;
    const double r99 = worst["secure"].second / worst["plain"].second;
    result["ratio_p50"] = r50;
    result["ratio_p99"] = r99;
    std::printf("\nsecured / plain (worst follower of each): p50 %.2fx, p99 %.2fx\n", r50, r99);
  }
  fs::remove_all(pki);
  if (!out_path.empty()) std::ofstream(out_path) << result.dump(2) << "\n";
  return rc;
}

int Run(int domain, double duration_s, const std::string& out_path) {
  const std::string dir = test::TestDir("bench_dds_latency");
  const std::string mission = test::MissionVariant(
      "missions/paper_mission1.json", dir, "mission.json",
      {{"duration_s", std::to_string(duration_s)}, {"steady_from_s", std::to_string(duration_s / 2)}});
  test::Swarm swarm(domain, dir);
  test::Watcher watch(domain);
  for (int id : {0, 1, 2}) swarm.StartAgent(id);
  const std::string self = "/proc/self/exe";
  char exe[4096] = {};
  const ssize_t n = readlink(self.c_str(), exe, sizeof exe - 1);
  if (n <= 0) return 1;
  // Same fan-out as the leader's state (two followers): two probe subscribers.
  Proc sub1({exe, "--probe-sub", dir + "/probe1.json", "--domain", std::to_string(domain)}, dir + "/probe_sub1.log");
  Proc sub2({exe, "--probe-sub", dir + "/probe2.json", "--domain", std::to_string(domain)}, dir + "/probe_sub2.log");
  Proc pub({exe, "--probe-pub", "--domain", std::to_string(domain)}, dir + "/probe_pub.log");
  if (!watch.WaitFor([](const auto& a) { return a.size() >= 3; }, 30)) {
    std::fprintf(stderr, "agents did not come up\n");
    return 1;
  }
  const auto mid = swarm.StartMission(mission, 2);
  if (!watch.WaitMissionTime({0, 1, 2}, duration_s + 0.2, duration_s + 40, mid)) {
    std::fprintf(stderr, "mission did not finish\n");
    return 1;
  }
  pub.Signal(SIGTERM);
  sub1.Signal(SIGTERM);
  sub2.Signal(SIGTERM);
  pub.Wait(5);
  sub1.Wait(5);
  sub2.Wait(5);
  swarm.StopAll(5.0);
  nlohmann::json result = {
      {"duration_s", duration_s}, {"probe", nlohmann::json::object()}, {"agents", nlohmann::json::object()}};
  std::printf("| path | samples | p50 [us] | p90 [us] | p99 [us] | max [us] |\n|---|---|---|---|---|---|\n");
  double raw50 = 0, raw99 = 0;
  for (int i : {1, 2}) {
    const auto probe = test::ReadJson(dir + "/probe" + std::to_string(i) + ".json")["latency_us"];
    result["probe"][std::to_string(i)] = probe;
    raw50 = std::max(raw50, probe["p50"].get<double>());
    raw99 = std::max(raw99, probe["p99"].get<double>());
    std::printf("| raw Fast DDS probe -> subscriber %d (same payload and QoS) | %zu | %.0f | %.0f | %.0f | %.0f |\n", i,
                probe["samples"].get<std::size_t>(), probe["p50"].get<double>(), probe["p90"].get<double>(),
                probe["p99"].get<double>(), probe["max"].get<double>());
  }
  double worst50 = 0, worst99 = 0;
  for (int id : {1, 2}) {
    const auto st = test::ReadJson(swarm.Stats(id));
    const auto& l = st["latency_us"];
    result["agents"][std::to_string(id)] = l;
    worst50 = std::max(worst50, l["p50"].get<double>());
    worst99 = std::max(worst99, l["p99"].get<double>());
    std::printf("| agent 0 -> agent %d (swarm_agent) | %zu | %.0f | %.0f | %.0f | %.0f |\n", id,
                l["samples"].get<std::size_t>(), l["p50"].get<double>(), l["p90"].get<double>(), l["p99"].get<double>(),
                l["max"].get<double>());
  }
  const double r50 = worst50 / raw50, r99 = worst99 / raw99;
  result["ratio_p50"] = r50;
  result["ratio_p99"] = r99;
  std::printf("\nagent / raw (worst subscriber of each): p50 %.2fx, p99 %.2fx (target <= 1.5x)\n", r50, r99);
  if (!out_path.empty()) std::ofstream(out_path) << result.dump(2) << "\n";
  return 0;
}

}  // namespace
}  // namespace swarm::bench

int main(int argc, char** argv) {
  CLI::App app{"DDS agents: leader-to-follower latency vs a raw Fast DDS probe"};
  int domain = 70;
  double duration_s = 20.0;
  std::string out, probe_sub;
  bool probe_pub = false;
  bool security = false;
  app.add_option("--domain", domain)->check(CLI::Range(0, 232));
  app.add_option("--duration-s", duration_s)->check(CLI::Range(5.0, 600.0));
  app.add_option("--out", out, "also write the results as JSON");
  app.add_flag("--security", security, "compare a plain and a secured swarm (DOMAIN and DOMAIN+1) instead");
  app.add_flag("--probe-pub", probe_pub, "(internal) run the raw probe publisher");
  app.add_option("--probe-sub", probe_sub, "(internal) run the raw probe subscriber, write stats here");
  CLI11_PARSE(app, argc, argv);
  struct sigaction sa {};
  sa.sa_handler = swarm::bench::OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  if (probe_pub) return swarm::bench::Probe(true, domain, 100.0, "");
  if (!probe_sub.empty()) return swarm::bench::Probe(false, domain, 100.0, probe_sub);
  if (security) return swarm::bench::RunSecurity(domain, duration_s, out);
  return swarm::bench::Run(domain, duration_s, out);
}
