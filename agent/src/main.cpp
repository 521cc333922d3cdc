// swarm_agent: one quadrotor as its own process, or a host of many (docs/agents.md; every
// flag with its default: swarm_agent --help).
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "swarm/agent/agent_runner.hpp"
#include "swarm/agent/id_list.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/dds/cli.hpp"
#include "swarm/util/process.hpp"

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

/// Safety net for --rt-priority: a SCHED_FIFO process that keeps a core busy (a busy-wait on
/// a lock whose holder cannot run, or a bug) would starve the machine. If the process uses
/// more than 70 % of a core for 0.3 s, every thread goes back to normal scheduling.
class RtWatchdog {
 public:
  RtWatchdog(int agent_id, int rt_priority) : id_(agent_id), thread_([this, rt_priority] { Run(rt_priority); }) {}
  ~RtWatchdog() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  RtWatchdog(const RtWatchdog&) = delete;
  RtWatchdog& operator=(const RtWatchdog&) = delete;

 private:
  void Run(int rt_priority) {
    sched_param sp{};
    sp.sched_priority = std::min(rt_priority + 1, 99);
    pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // runs even when the others spin
    constexpr auto kPeriod = std::chrono::milliseconds(100);
    double last = swarm::util::ProcessCpuSeconds();
    int hot = 0;
    std::unique_lock<std::mutex> lock(mu_);
    while (!cv_.wait_for(lock, kPeriod, [this] { return stop_; })) {
      const double now = swarm::util::ProcessCpuSeconds();
      hot = (now - last > 0.07) ? hot + 1 : 0;
      last = now;
      if (hot < 3) continue;
      sched_param normal{};
      int n = 0;
      std::error_code ec;
      for (const auto& e : std::filesystem::directory_iterator("/proc/self/task", ec)) {
        const int tid = std::atoi(e.path().filename().c_str());
        if (tid > 0 && sched_setscheduler(tid, SCHED_OTHER, &normal) == 0) ++n;
      }
      spdlog::error(
          "agent {}: used over 70 % of a core for 0.3 s under SCHED_FIFO; {} threads back to normal "
          "scheduling",
          id_, n);
      return;
    }
  }

  int id_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace

namespace swarm {

int AgentMain(int argc, char** argv) {
  CLI::App app{"swarm_agent: one quadrotor (plant + NTST-SMC via core's AgentCore) over Fast DDS"};
  agent::AgentOptions o;
  std::string mode = "realtime";
  std::string level = "info";
  std::vector<double> start{0.0, 0.0, 0.0};
  std::string ids_text;
  auto* id_opt = app.add_option("--id", o.agent_id, "agent id (the mission names the leader and each slot's id)")
                     ->check(CLI::Range(0, 65535));
  auto* ids_opt = app.add_option("--ids", ids_text,
                                 "host several agents in this process: ids and ranges, e.g. 0,5,10-19 "
                                 "(docs/agents.md \"Agent hosts\")")
                      ->excludes(id_opt);
  id_opt->excludes(ids_opt);
  dds::SecurityFlags security;
  dds::AddParticipantFlags(app, o.dds, security, "default: agent<id>; a host of several agents must name one");
  app.add_option("--rate-hz", o.rate_hz, "state publish rate = loop wake rate [Hz]")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  app.add_option("--mode", mode, "realtime: paced on the monotonic clock; lockstep: driven by swarm/clock")
      ->check(CLI::IsMember({"realtime", "lockstep"}))
      ->capture_default_str();
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--start-m", start, "where to hover without a mission: X,Y,Z [m]")->expected(3)->delimiter(',');
  app.add_option("--deadline-periods", o.deadline_periods,
                 "leader deadline [publish periods]: older, a follower holds where it is")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--lease-periods", o.lease_periods,
                 "state liveliness lease [publish periods]: the leader is lost after deadline + lease")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--announce-period-s", o.announce_period_s, "health announce period [s]")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  app.add_option("--publish-queue", o.publish_queue,
                 "real time: state samples per agent that may wait for the publisher thread (the oldest is "
                 "dropped beyond; 1: latest sample wins)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--lockstep-timeout-s", o.lockstep_timeout_s,
                 "lockstep: max wait for a frame's inputs (the leader's sample; with avoidance, every agent's) [s]")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_option("--max-clock-offset-ms", o.max_clock_offset_ms,
                 "real time: refuse a mission whose issuer's clock is further off this host's clock [ms] "
                 "(docs/agents.md \"Clocks\")")
      ->check(CLI::Range(0.001, 3.6e6))
      ->capture_default_str();
  app.add_flag("--ros2", o.ros2,
               "real time: also publish ROS 2 topics: rt/swarm/agent_<id>/pose and odom per agent, rt/tf per "
               "process (docs/ros2.md)");
  app.add_option("--ros2-rate-hz", o.ros2_rate_hz, "rate of the ROS 2 topics [Hz], at most --rate-hz")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  int rt_priority = 0;
  int nice_value = 0;
  app.add_option("--nice", nice_value,
                 "scheduling niceness, -20 (most CPU share, prompt wake-ups) .. 19; below 0 needs CAP_SYS_NICE")
      ->check(CLI::Range(-20, 19))
      ->capture_default_str();
  app.add_option("--rt-priority", rt_priority,
                 "run under SCHED_FIFO at this priority (1-99; 0: off). Needs CAP_SYS_NICE. Caution: with "
                 "saturated CPUs, busy-waiting on Fast DDS shared-memory locks can starve the lock holder")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--record", o.record_path, "write every published sample to this CSV file");
  app.add_option("--stats", o.stats_path, "write counters, latency and CPU as JSON at exit");
  if (auto rc = dds::ParseCommandLine(app, argc, argv)) return *rc;
  auto usage_error = [](const std::string& m) {
    std::fprintf(stderr, "swarm_agent: %s\nRun with --help for more information.\n", m.c_str());
    return 2;
  };
  if (id_opt->count() == 0 && ids_opt->count() == 0) return usage_error("give --id N or --ids LIST");
  if (ids_opt->count() != 0) {
    try {
      o.agent_ids = agent::ParseIdList(ids_text, static_cast<std::size_t>(core::kMaxAgents));
    } catch (const std::invalid_argument& e) {
      return usage_error(std::string("--ids: ") + e.what());
    }
    o.agent_id = o.agent_ids.front();
    if (o.agent_ids.size() == 1) o.agent_ids.clear();  // a host of one is a standalone agent
  }
  if (o.agent_ids.size() > 1 && !security.dir.empty() && security.identity.empty()) {
    return usage_error(
        "--security-dir with several --ids needs --security-identity (a host identity, docs/security.md)");
  }
  o.mode = mode == "lockstep" ? dds::Mode::kLockstep : dds::Mode::kRealtime;
  dds::ApplySecurityFlags(security, o.dds, dds::AgentIdentity(o.agent_id));
  o.start_m = core::Vec3(start[0], start[1], start[2]);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e [%^%l%$] %v");

  InstallSignalHandlers();
  if (nice_value != 0 && setpriority(PRIO_PROCESS, 0, nice_value) != 0) {
    spdlog::warn("agent {}: cannot set nice {} ({})", o.agent_id, nice_value, std::strerror(errno));
  }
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
    agent::AgentRunner runner(o);
    std::optional<RtWatchdog> watchdog;
    if (rt_priority > 0 && sched_getscheduler(0) == SCHED_FIFO) watchdog.emplace(o.agent_id, rt_priority);
    return runner.Run(g_stop);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "swarm_agent: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    // A host is named by its --ids (a hosted agent's state writer the identity's permissions
    // do not grant fails the whole host, naming the topic and the identity).
    spdlog::critical("swarm_agent {}: {}", o.agent_ids.size() > 1 ? "--ids " + ids_text : std::to_string(o.agent_id),
                     e.what());
    return 1;
  }
}

}  // namespace swarm

int main(int argc, char** argv) { return swarm::AgentMain(argc, argv); }
