// swarm_agent: one quadrotor as its own process (docs/agents.md).
//   swarm_agent --id 1 [--domain 0] [--rate-hz 100] [--mode realtime|lockstep]
//               [--profile FILE.xml] [--discovery-server HOST:PORT] [--log-level info]
#include <sched.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <exception>
#include <map>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "swarm/dds/agent_runner.hpp"

namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnSignal(int /*sig*/) { g_stop.store(true); }

void InstallSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: let clock_nanosleep return EINTR
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace

namespace swarm {

int AgentMain(int argc, char** argv) {
  CLI::App app{"swarm_agent: one quadrotor (plant + NTST-SMC via core's AgentCore) over Fast DDS"};
  dds::AgentOptions o;
  std::string mode = "realtime";
  std::string level = "info";
  std::vector<double> start{0.0, 0.0, 0.0};
  app.add_option("--id", o.agent_id, "agent id (the mission names the leader and each slot's id)")
      ->required()
      ->check(CLI::Range(0, 65535));
  app.add_option("--domain", o.dds.domain_id, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--rate-hz", o.rate_hz, "state publish rate = loop wake rate [Hz]")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  app.add_option("--mode", mode, "realtime: paced on the monotonic clock; lockstep: driven by swarm/clock")
      ->check(CLI::IsMember({"realtime", "lockstep"}))
      ->capture_default_str();
  app.add_option("--profile", o.dds.profile_file, "Fast DDS XML profiles file (agent/profiles/*.xml)")
      ->check(CLI::ExistingFile);
  app.add_option("--discovery-server", o.dds.discovery_server,
                 "HOST:PORT of a Fast DDS Discovery Server (fastdds discovery -i ID -l HOST -p PORT)");
  app.add_option("--discovery-server-id", o.dds.discovery_server_id, "the server's id (-i), default 0")
      ->check(CLI::Range(0, 255));
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--start-m", start, "where to hover without a mission: X,Y,Z [m]")->expected(3)->delimiter(',');
  app.add_option("--deadline-periods", o.deadline_periods, "leader deadline [publish periods]")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--lease-periods", o.lease_periods, "state liveliness lease [publish periods]")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--announce-period-s", o.announce_period_s, "health announce period [s]")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  app.add_option("--lockstep-timeout-s", o.lockstep_timeout_s, "lockstep: max wait for the leader's sample [s]")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  int rt_priority = 0;
  app.add_option("--rt-priority", rt_priority,
                 "run under SCHED_FIFO at this priority (1-99; 0: normal scheduling). Needs CAP_SYS_NICE")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--record", o.record_path, "write every published sample to this CSV file");
  app.add_option("--stats", o.stats_path, "write counters, latency and CPU as JSON at exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  o.mode = mode == "lockstep" ? dds::Mode::kLockstep : dds::Mode::kRealtime;
  o.start_m = core::Vec3(start[0], start[1], start[2]);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e [%^%l%$] %v");

  InstallSignalHandlers();
  if (rt_priority > 0) {
    // Before any DDS thread exists, so that they all inherit the policy.
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      spdlog::warn("agent {}: cannot use SCHED_FIFO priority {} ({}); normal scheduling", o.agent_id, rt_priority,
                   std::strerror(errno));
    }
  }
  try {
    dds::AgentRunner runner(o);
    return runner.Run(g_stop);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "swarm_agent: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::critical("swarm_agent {}: {}", o.agent_id, e.what());
    return 1;
  }
}

}  // namespace swarm

int main(int argc, char** argv) { return swarm::AgentMain(argc, argv); }
