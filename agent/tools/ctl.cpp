// swarm_ctl: publishes missions, commands and the lockstep clock; watches announce/health.
//   swarm_ctl mission FILE.json [--start-in 2] [--until-acked]   (serves it until Ctrl-C)
//   swarm_ctl command abort|land|hover|promote --target ID|all
//   swarm_ctl clock [--frames N] [--period-steps 10]              (lockstep driver)
//   swarm_ctl watch [--duration-s S] [--json]
//   swarm_ctl ids FILE.json [--duration]                          (for scripts; no DDS)
// Common: --domain D --profile FILE.xml --discovery-server HOST:PORT --log-level LEVEL
//         --security-dir PKI_DIR [--security-identity ctl]  (DDS Security, docs/security.md)
#include <spdlog/spdlog.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "swarm/core/mission.hpp"
#include "swarm/dds/cli.hpp"
#include "swarm/dds/clock.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/dds/timesync.hpp"

namespace swarm {
namespace {

using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int /*sig*/) { g_stop.store(true); }

using dds::RealNs;

struct Common {
  dds::ParticipantOptions dds;
  std::string log_level = "warn";
  dds::SecurityFlags security{"", "ctl"};
};

/// Announces seen so far, by agent id.
struct AnnounceBoard {
  std::mutex mu;
  std::condition_variable cv;
  std::map<int, dds::AgentHealth> agents;
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> ids;
  std::set<int> gone;
  /// The participant that announces each agent: a host announces many (docs/agents.md "Agent hosts").
  std::map<int, eprosima::fastrtps::rtps::GuidPrefix_t> process_of;
};

std::unique_ptr<dds::Reader<idl::AgentAnnounce>> WatchAnnounces(dds::Participant& p, AnnounceBoard& b,
                                                                std::function<void(const dds::AgentHealth&)> f = {}) {
  dds::EndpointEvents ev;
  ev.on_incompatible_qos = [](std::string_view pol) { spdlog::error("incompatible QoS on swarm/announce: {}", pol); };
  return std::make_unique<dds::Reader<idl::AgentAnnounce>>(
      p, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceReader, dds::AnnounceReaderQos(),
      [&b, f](const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info) {
        std::optional<dds::AgentHealth> h;
        {
          std::lock_guard<std::mutex> lock(b.mu);
          if (info.valid_data) {
            h = dds::FromIdl(a);
            if (!h) return;
            b.agents[h->agent_id] = *h;
            b.ids[info.instance_handle] = h->agent_id;
            b.process_of[h->agent_id] = eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle).guidPrefix;
            b.gone.erase(h->agent_id);
          } else if (auto it = b.ids.find(info.instance_handle); it != b.ids.end()) {
            b.gone.insert(it->second);
          }
          b.cv.notify_all();
        }
        if (h && f) f(*h);
      },
      ev);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- mission ----

struct MissionArgs {
  std::string file;
  double start_in_s = 2.0;
  std::uint64_t mission_id = 0;
  bool no_validate = false;
  bool until_acked = false;
  double timeout_s = 30.0;
};

int RunMission(const Common& c, const MissionArgs& a) {
  const std::string text = ReadFile(a.file);
  idl::MissionSpec spec;
  std::vector<int> ids;
  const std::int64_t start_ns = RealNs() + static_cast<std::int64_t>(std::llround(a.start_in_s * 1e9));
  const std::uint64_t mission_id = a.mission_id != 0 ? a.mission_id : static_cast<std::uint64_t>(start_ns);
  std::string name = "(unvalidated)";
  // The start time is on this process's clock: it answers the agents' clock offset requests
  // while it runs (docs/agents.md "Clocks").
  const std::string issuer = dds::IssuerName("swarm_ctl");
  if (a.no_validate) {
    // For testing the agents' validation: the document goes out exactly as written.
    spec.mission_id(mission_id);
    spec.start_time_ns(start_ns);
    spec.mission_json(text);
    spec.issuer(issuer);
  } else {
    dds::MissionMessage m;
    try {
      m.mission = core::ParseMissionText(text);
    } catch (const core::MissionError& e) {
      std::fprintf(stderr, "swarm_ctl: %s: %s\n", a.file.c_str(), e.what());
      return 1;
    }
    m.mission_id = mission_id;
    m.start_time_ns = start_ns;
    m.issuer = issuer;
    ids = m.mission.AgentIds();
    name = m.mission.name;
    spec = dds::ToIdl(m);
  }
  dds::Participant p(c.dds);
  const dds::TimesyncServer timesync(p, issuer);
  AnnounceBoard board;
  auto announces = WatchAnnounces(p, board);
  dds::EndpointEvents ev;
  ev.on_incompatible_qos = [](std::string_view pol) { spdlog::error("incompatible QoS on swarm/mission: {}", pol); };
  dds::Writer<idl::MissionSpec> w(p, std::string(dds::kMissionTopic), dds::kProfileMissionWriter,
                                  dds::MissionWriterQos(), ev);
  if (!w.Write(spec)) {
    std::fprintf(stderr, "swarm_ctl: cannot publish the mission\n");
    return 1;
  }
  std::printf("mission '%s' id %llu published on domain %d, start in %.1f s; serving it to late joiners%s\n",
              name.c_str(), static_cast<unsigned long long>(mission_id), c.dds.domain_id, a.start_in_s,
              a.until_acked ? " until every agent has it" : " until Ctrl-C");
  std::fflush(stdout);
  const auto until = Clock::now() + std::chrono::milliseconds(static_cast<std::int64_t>(a.timeout_s * 1e3));
  std::set<int> acked;
  std::set<int> refused;
  while (!g_stop.load()) {
    std::unique_lock<std::mutex> lock(board.mu);
    board.cv.wait_for(lock, std::chrono::milliseconds(100));
    for (const auto& [id, h] : board.agents) {
      // An agent has it once it flies it on this clock; one that refuses it for its clock is
      // reported (and never acknowledges it).
      const bool clock_ok = h.clock_state == dds::ClockState::kSynced || h.clock_state == dds::ClockState::kUnused;
      if (h.mission_id == mission_id && clock_ok && acked.insert(id).second) {
        std::printf("agent %d has the mission (%s)\n", id, std::string(core::ToString(h.role)).c_str());
        std::fflush(stdout);
      }
      if (h.mission_id == mission_id && h.clock_state == dds::ClockState::kRefused && refused.insert(id).second) {
        std::printf("agent %d refuses the mission: its clock is %+.1f ms off this one (its --max-clock-offset-ms)\n",
                    id, static_cast<double>(h.clock_offset_ns) * 1e-6);
        std::fflush(stdout);
      }
      if (h.mission_id != mission_id && h.missions_rejected > 0 && !h.last_error.empty() &&
          acked.insert(-1 - id).second) {
        std::printf("agent %d rejected a mission: %s\n", id, h.last_error.c_str());
        std::fflush(stdout);
      }
    }
    if (a.until_acked && !ids.empty() &&
        std::all_of(ids.begin(), ids.end(), [&](int id) { return acked.count(id) != 0; })) {
      return 0;
    }
    if (a.until_acked && !refused.empty() &&
        std::all_of(ids.begin(), ids.end(), [&](int id) { return acked.count(id) + refused.count(id) != 0; })) {
      std::fprintf(stderr, "swarm_ctl: %zu agent(s) refused the mission for their clock\n", refused.size());
      return 1;
    }
    if (a.until_acked && Clock::now() > until) {
      std::fprintf(stderr, "swarm_ctl: not every agent acknowledged the mission within %.0f s\n", a.timeout_s);
      return 1;
    }
  }
  return 0;
}

// ---- command ----

int RunCommand(const Common& c, const std::string& kind_text, const std::string& target, double wait_s) {
  const auto kind = dds::ParseCommandKind(kind_text);
  if (!kind) {
    std::fprintf(stderr, "swarm_ctl: unknown command '%s' (abort, land, hover, promote)\n", kind_text.c_str());
    return 2;
  }
  dds::CommandMessage m;
  m.kind = *kind;
  if (target == "all") {
    if (*kind == dds::CommandKind::kPromote) {
      std::fprintf(stderr, "swarm_ctl: promote needs --target ID (the new leader)\n");
      return 2;
    }
    m.target_id = -1;
  } else {
    try {
      m.target_id = std::stoi(target);
    } catch (const std::exception&) {
      std::fprintf(stderr, "swarm_ctl: --target must be an agent id or 'all', got '%s'\n", target.c_str());
      return 2;
    }
  }
  m.stamp_ns = RealNs();
  m.command_id = static_cast<std::uint64_t>(m.stamp_ns);
  dds::Participant p(c.dds);
  dds::Writer<idl::Command> w(p, std::string(dds::kCommandTopic), dds::kProfileCommandWriter, dds::CommandWriterQos());
  // The command topic is volatile: an agent whose reader has not matched yet when the command
  // is written never gets it. So wait until every agent that announces itself (transient
  // local: the roster arrives with discovery) has a matched command reader, and both counts
  // have held still for 200 ms. Commands are idempotent (land twice is land), so a reader that
  // matches after the write gets the command written again.
  AnnounceBoard board;
  auto roster = WatchAnnounces(p, board);
  auto alive_agents = [&board] {
    std::lock_guard<std::mutex> lock(board.mu);
    int n = 0;
    for (const auto& [id, h] : board.agents) n += board.gone.count(id) == 0 ? 1 : 0;
    return n;
  };
  // One command reader per process: a host's agents share theirs.
  auto alive_processes = [&board] {
    std::lock_guard<std::mutex> lock(board.mu);
    std::set<eprosima::fastrtps::rtps::GuidPrefix_t> prefixes;
    for (const auto& [id, h] : board.agents) {
      if (board.gone.count(id) == 0 && board.process_of.count(id) != 0) prefixes.insert(board.process_of.at(id));
    }
    return static_cast<int>(prefixes.size());
  };
  auto target_announced = [&board, &m] {
    std::lock_guard<std::mutex> lock(board.mu);
    return m.target_id == -1 || board.agents.count(m.target_id) > 0;
  };
  const auto until = Clock::now() + std::chrono::milliseconds(static_cast<std::int64_t>(wait_s * 1e3));
  std::pair<int, int> last{-1, -1};
  while (Clock::now() < until && !g_stop.load()) {
    const std::pair<int, int> now{w.matched(), alive_processes()};
    if (now.first > 0 && now.first >= now.second && target_announced() && now == last) break;
    last = now;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (w.matched() == 0) {
    std::fprintf(stderr, "swarm_ctl: no agent listens on %s (domain %d)\n", std::string(dds::kCommandTopic).c_str(),
                 c.dds.domain_id);
    return 1;
  }
  if (w.matched() < alive_processes()) {
    std::fprintf(stderr,
                 "swarm_ctl: %d agents in %d processes announce themselves but only %d command readers matched "
                 "within %.1f s\n",
                 alive_agents(), alive_processes(), w.matched(), wait_s);
  }
  if (!target_announced()) {
    std::fprintf(stderr, "swarm_ctl: agent %d has not announced itself; sending anyway\n", m.target_id);
  }
  idl::Command cmd = dds::ToIdl(m);
  int sent_to = w.matched();
  w.Write(cmd);
  bool acked = false;
  const auto ack_until = Clock::now() + std::chrono::milliseconds(static_cast<std::int64_t>(wait_s * 1e3));
  while (!g_stop.load()) {
    const double left_s = std::chrono::duration<double>(ack_until - Clock::now()).count();
    acked = w.WaitForAcks(std::clamp(left_s, 0.0, 0.5));
    if (w.matched() > sent_to) {  // a reader matched after the write: write again
      sent_to = w.matched();
      w.Write(cmd);
      continue;
    }
    if (acked || left_s <= 0.0) break;
  }
  std::printf("command %s target %s sent to %d agents in %d processes%s\n", kind_text.c_str(), target.c_str(),
              alive_agents(), w.matched(), acked ? "" : " (not all acknowledged)");
  return acked ? 0 : 1;
}

// ---- clock ----

struct ClockArgs {
  long long frames = -1;  ///< -1: the whole mission
  unsigned period_steps = 10;
  double timeout_s = 60.0;
};

int RunClock(const Common& c, const ClockArgs& a) {
  dds::Participant p(c.dds);
  std::mutex mu;
  std::condition_variable cv;
  std::optional<dds::MissionMessage> mission;
  std::string mission_error;
  std::map<int, std::uint64_t> acks;  // agent -> frames done (last acked frame + 1)
  dds::Reader<idl::MissionSpec> mr(p, std::string(dds::kMissionTopic), dds::kProfileMissionReader,
                                   dds::MissionReaderQos(),
                                   [&](const idl::MissionSpec& s, const eprosima::fastdds::dds::SampleInfo& info) {
                                     if (!info.valid_data) return;
                                     std::lock_guard<std::mutex> lock(mu);
                                     try {
                                       mission = dds::FromIdl(s);
                                     } catch (const core::MissionError& e) {
                                       mission_error = e.what();
                                     }
                                     cv.notify_all();
                                   });
  AnnounceBoard board;
  auto announces = WatchAnnounces(p, board, [&](const dds::AgentHealth&) { cv.notify_all(); });
  std::uint64_t mission_id = 0;
  dds::Reader<idl::ClockAck> ar(p, std::string(dds::kClockAckTopic), dds::kProfileClockAckReader,
                                dds::ClockAckReaderQos(),
                                [&](const idl::ClockAck& k, const eprosima::fastdds::dds::SampleInfo& info) {
                                  if (!info.valid_data) return;
                                  std::lock_guard<std::mutex> lock(mu);
                                  if (k.mission_id() != mission_id) return;
                                  auto& done = acks[k.agent_id()];
                                  done = std::max<std::uint64_t>(done, k.frame() + 1);
                                  cv.notify_all();
                                });
  dds::Writer<idl::ClockFrame> w(p, std::string(dds::kClockTopic), dds::kProfileClockWriter, dds::ClockWriterQos());

  const auto t0 = Clock::now();
  auto timed_out = [&](Clock::time_point since) {
    return Clock::now() - since > std::chrono::milliseconds(static_cast<std::int64_t>(a.timeout_s * 1e3));
  };
  std::vector<int> ids;
  {
    std::unique_lock<std::mutex> lock(mu);
    while (!mission) {
      if (g_stop.load()) return 1;
      if (timed_out(t0)) {
        std::fprintf(stderr, "swarm_ctl clock: no valid mission on %s within %.0f s%s%s\n",
                     std::string(dds::kMissionTopic).c_str(), a.timeout_s, mission_error.empty() ? "" : ": ",
                     mission_error.c_str());
        return 1;
      }
      cv.wait_for(lock, std::chrono::milliseconds(50));
    }
    ids = mission->mission.AgentIds();
    mission_id = mission->mission_id;
  }
  const double dt = 0.001;  // AgentCore's control period
  const long long steps = std::llround(mission->mission.duration_s / dt);
  const long long frames = a.frames >= 0 ? a.frames : steps / a.period_steps + 1;
  std::printf("clock: mission '%s' (%llu), %zu agents, %lld frames of %u steps\n", mission->mission.name.c_str(),
              static_cast<unsigned long long>(mission_id), ids.size(), frames, a.period_steps);
  std::fflush(stdout);
  // Every agent ready (holds this mission in lockstep mode) before frame 0.
  // Progress once a second while waiting ("ready 734/1000"): a large swarm takes a while.
  const auto t_ready = Clock::now();
  auto next_progress = t_ready + std::chrono::seconds(1);
  for (;;) {
    std::vector<int> missing;
    std::size_t announced = 0, with_mission = 0;
    {
      std::lock_guard<std::mutex> lock(board.mu);
      for (int id : ids) {
        auto it = board.agents.find(id);
        if (it != board.agents.end()) ++announced;
        if (it != board.agents.end() && it->second.mission_id == mission_id) ++with_mission;
        if (it == board.agents.end() || it->second.mission_id != mission_id || !it->second.ready ||
            it->second.mode != dds::Mode::kLockstep) {
          missing.push_back(id);
        }
      }
    }
    if (missing.empty()) break;
    if (Clock::now() >= next_progress) {
      next_progress += std::chrono::seconds(1);
      std::printf("clock: ready %zu/%zu (announced %zu, with the mission %zu) after %.0f s\n",
                  ids.size() - missing.size(), ids.size(), announced, with_mission,
                  std::chrono::duration<double>(Clock::now() - t_ready).count());
      std::fflush(stdout);
    }
    if (g_stop.load()) return 1;
    if (timed_out(t_ready)) {
      std::string s;
      for (int id : missing) s += " " + std::to_string(id);
      std::fprintf(stderr, "swarm_ctl clock: agents not ready in lockstep mode within %.0f s:%s\n", a.timeout_s,
                   s.c_str());
      return 1;
    }
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::milliseconds(50));
  }
  const auto t_run = Clock::now();
  std::printf("clock: all %zu agents ready after %.1f s\n", ids.size(),
              std::chrono::duration<double>(t_run - t_ready).count());
  std::fflush(stdout);
  next_progress = t_run + std::chrono::seconds(5);
  for (long long n = 0; n < frames; ++n) {
    if (Clock::now() >= next_progress) {
      next_progress += std::chrono::seconds(5);
      std::printf("clock: frame %lld/%lld after %.0f s\n", n, frames,
                  std::chrono::duration<double>(Clock::now() - t_run).count());
      std::fflush(stdout);
    }
    idl::ClockFrame f;
    f.mission_id(mission_id);
    f.frame(static_cast<std::uint64_t>(n));
    f.period_steps(a.period_steps);
    if (!w.Write(f)) {
      std::fprintf(stderr, "swarm_ctl clock: cannot write frame %lld\n", n);
      return 1;
    }
    const auto t_frame = Clock::now();
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      const bool all = std::all_of(ids.begin(), ids.end(), [&](int id) {
        auto it = acks.find(id);
        return it != acks.end() && it->second > static_cast<std::uint64_t>(n);
      });
      if (all) break;
      if (g_stop.load()) return 1;
      if (timed_out(t_frame)) {
        std::string s;
        for (int id : ids) {
          if (acks[id] <= static_cast<std::uint64_t>(n)) s += " " + std::to_string(id);
        }
        std::fprintf(stderr, "swarm_ctl clock: frame %lld not acknowledged within %.0f s by:%s\n", n, a.timeout_s,
                     s.c_str());
        return 1;
      }
      cv.wait_for(lock, std::chrono::milliseconds(50));
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t_run).count();
  std::printf("clock: %lld frames in %.2f s (%.0f frames/s, %.1fx real time)\n", frames, wall,
              wall > 0 ? static_cast<double>(frames) / wall : 0.0,
              wall > 0 ? static_cast<double>(frames) * a.period_steps * dt / wall : 0.0);
  return 0;
}

// ---- watch ----

int RunWatch(const Common& c, double duration_s, bool json) {
  dds::Participant p(c.dds);
  AnnounceBoard board;
  std::mutex out_mu;
  auto print = [&](const dds::AgentHealth& h) {
    std::lock_guard<std::mutex> lock(out_mu);
    if (json) {
      nlohmann::json j = {{"agent_id", h.agent_id},
                          {"host", h.host},
                          {"pid", h.pid},
                          {"version", h.version},
                          {"mode", dds::ToString(h.mode)},
                          {"role", core::ToString(h.role)},
                          {"status", core::ToString(h.status)},
                          {"leader_id", h.leader_id},
                          {"mission_id", h.mission_id},
                          {"mission", h.mission_name},
                          {"mission_revision", h.mission_revision},
                          {"controller", h.controller},
                          {"mission_time_s", h.mission_time_s},
                          {"ready", h.ready},
                          {"lockstep_frame", h.lockstep_frame}};
      dds::AddHealthCounters(j, h);
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf(
          "agent %3d %-8s %-8s leader %3d  mission '%s' t=%8.2f s  steps %llu  overruns %llu  deadline misses %llu  "
          "rejected nonfinite/order/implausible/sender %u/%u/%u/%u  losses %u%s%s%s\n",
          h.agent_id, std::string(core::ToString(h.role)).c_str(), std::string(core::ToString(h.status)).c_str(),
          h.leader_id, h.mission_name.c_str(), h.mission_time_s, static_cast<unsigned long long>(h.steps),
          static_cast<unsigned long long>(h.loop_overruns), static_cast<unsigned long long>(h.deadline_misses),
          h.leader_non_finite, h.leader_out_of_order, h.leader_implausible, h.leader_wrong_sender, h.leader_losses,
          h.leader_loss_cause.empty() ? "" : (" (" + h.leader_loss_cause + ")").c_str(),
          h.last_error.empty() ? "" : "  error: ", h.last_error.c_str());
    }
    std::fflush(stdout);
  };
  auto r = WatchAnnounces(p, board, print);
  const auto t0 = Clock::now();
  while (!g_stop.load() && (duration_s <= 0 || std::chrono::duration<double>(Clock::now() - t0).count() < duration_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

void AddCommon(CLI::App* app, Common& c) {
  dds::AddParticipantFlags(*app, c.dds, c.security);
  app->add_option("--log-level", c.log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
}

}  // namespace

int CtlMain(int argc, char** argv) {
  CLI::App app{"swarm_ctl: missions, commands, the lockstep clock and a health watch for swarm agents"};
  app.require_subcommand(1);
  Common common;
  common.dds.name = "swarm_ctl";

  MissionArgs ma;
  auto* mission = app.add_subcommand("mission", "publish a mission (reliable, transient-local) and serve it");
  mission->add_option("file", ma.file, "mission JSON file")->required()->check(CLI::ExistingFile);
  mission->add_option("--start-in", ma.start_in_s, "mission time 0 is this many seconds from now")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  mission->add_option("--mission-id", ma.mission_id, "default: the start time in ns");
  mission->add_flag("--no-validate", ma.no_validate, "send the file as it is (to test the agents' validation)");
  mission->add_flag("--until-acked", ma.until_acked, "exit once every agent of the mission announces it");
  mission->add_option("--timeout-s", ma.timeout_s, "with --until-acked")->check(CLI::Range(0.1, 3600.0));
  AddCommon(mission, common);

  std::string kind, target = "all";
  double cmd_wait_s = 5.0;
  auto* command = app.add_subcommand("command", "send abort, land, hover or promote");
  command->add_option("kind", kind, "abort | land | hover | promote")
      ->required()
      ->check(CLI::IsMember({"abort", "land", "hover", "promote"}));
  command->add_option("--target", target, "agent id, or all (promote: the new leader)")->capture_default_str();
  command
      ->add_option("--wait-s", cmd_wait_s,
                   "how long to wait for every announced agent's command reader to match, "
                   "then for their acknowledgements")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 60.0));
  AddCommon(command, common);

  ClockArgs ca;
  auto* clock = app.add_subcommand("clock", "drive lockstep agents frame by frame through the current mission");
  clock->add_option("--frames", ca.frames, "frames to run (default: the whole mission)")
      ->check(CLI::Range(0LL, 1LL << 40));
  clock->add_option("--period-steps", ca.period_steps, "control steps per frame = publish period")
      ->check(CLI::Range(1U, 100000U))
      ->capture_default_str();
  clock->add_option("--timeout-s", ca.timeout_s, "max wait for the mission, readiness, or one frame's acks")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  AddCommon(clock, common);

  double watch_s = 0.0;
  bool watch_json = false;
  auto* watch = app.add_subcommand("watch", "print agents' announce/health as it arrives");
  watch->add_option("--duration-s", watch_s, "stop after this long (default: Ctrl-C)");
  watch->add_flag("--json", watch_json, "one JSON object per line");
  AddCommon(watch, common);

  std::string ids_file;
  bool ids_duration = false;
  auto* ids = app.add_subcommand("ids", "print a mission's agent ids (leader first, then slot order); no DDS");
  ids->add_option("file", ids_file, "mission JSON file")->required()->check(CLI::ExistingFile);
  ids->add_flag("--duration", ids_duration, "print the mission duration [s] instead");

  if (auto rc = dds::ParseCommandLine(app, argc, argv)) return *rc;
  spdlog::set_level(spdlog::level::from_str(common.log_level));
  dds::ApplySecurityFlags(common.security, common.dds);
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  try {
    if (*ids) {
      const core::Mission m = core::ParseMissionText(ReadFile(ids_file));
      if (ids_duration) {
        std::printf("%g\n", m.duration_s);
      } else {
        std::string line;
        for (int id : m.AgentIds()) line += (line.empty() ? "" : " ") + std::to_string(id);
        std::printf("%s\n", line.c_str());
      }
      return 0;
    }
    if (*mission) return RunMission(common, ma);
    if (*command) return RunCommand(common, kind, target, cmd_wait_s);
    if (*clock) return RunClock(common, ca);
    if (*watch) return RunWatch(common, watch_s, watch_json);
  } catch (const core::MissionError& e) {
    std::fprintf(stderr, "swarm_ctl: %s\n", e.what());
    return 1;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "swarm_ctl: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swarm_ctl: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace swarm

int main(int argc, char** argv) { return swarm::CtlMain(argc, argv); }
