// swarm_sim: the in-process swarm simulator and the paper's experiments.
//   swarm_sim run MISSION.json --out DIR     fly a mission, write metrics, telemetry, log, plots
//   swarm_sim compare [--out DIR]            the four controllers x three switching functions
//   swarm_sim sweep [--out DIR]              gain sensitivity (Tables 3-8)
//   swarm_sim validate MISSION.json          check a mission file
//   swarm_sim convert LOG --to mcap [-o OUT]  a flight log (.swarmlog) as MCAP
#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "progress.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/sim/experiments.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/sim/simulation.hpp"
#include "swarm/util/atomic_file.hpp"
#include "swarm/util/version.hpp"

namespace fs = std::filesystem;
using namespace swarm;

namespace {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw UsageError("cannot read '" + p.string() + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

core::Mission LoadMission(const fs::path& p) {
  const std::string text = ReadFile(p);
  try {
    return core::ParseMissionText(text);
  } catch (const core::MissionError& e) {
    throw UsageError(p.string() + ": " + e.what() + " [" + e.rule() + (e.path().empty() ? "" : " at " + e.path()) +
                     "]");
  }
}

void MakeOutDir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw UsageError("cannot create output directory '" + dir.string() + "': " + ec.message());
  }
}

template <typename E>
E ParseEnum(const std::map<std::string, E>& table, const std::string& v, const char* flag) {
  auto it = table.find(v);
  if (it == table.end()) {
    std::string allowed;
    for (auto& [k, _] : table) allowed += (allowed.empty() ? "" : ", ") + k;
    throw UsageError(std::string(flag) + ": unknown value '" + v + "' (allowed: " + allowed + ")");
  }
  return it->second;
}

/// The flag values: core's names (core::ToString, the mission format's) of these values.
template <typename E>
std::map<std::string, E> NamesOf(std::initializer_list<E> values) {
  std::map<std::string, E> m;
  for (const E v : values) m.emplace(std::string(core::ToString(v)), v);
  return m;
}

const auto kGainSets = NamesOf({core::GainSet::kPaper, core::GainSet::kTuned});
const auto kSwitching = NamesOf({core::Switching::kSign, core::Switching::kSat, core::Switching::kTanh});
const auto kFrames =
    NamesOf({core::FormationFrame::kLeader, core::FormationFrame::kReference, core::FormationFrame::kWorld});
const auto kControllers = NamesOf(
    {core::ControllerType::kSmc, core::ControllerType::kNtsm, core::ControllerType::kSt, core::ControllerType::kNtst});

struct RunArgs {
  std::string mission, out, controller, switching, gains, frame;
  double publish_period_s = 0.001, latency_s = 0.0, loss = 0.0, log_rate_hz = 100.0;
  std::uint64_t bus_seed = 1;
  std::int64_t start_unix_ns = -1;  ///< < 0: the wall clock when the flight starts
  std::vector<std::string> kills, restarts;
  bool quiet = false, no_plots = false;
};

sim::KillEvent ParseAgentAt(const std::string& s, const char* flag) {
  const auto at = s.find('@');
  try {
    if (at == std::string::npos) throw std::invalid_argument("no @");
    std::size_t n1 = 0, n2 = 0;
    const int id = std::stoi(s.substr(0, at), &n1);
    const double t = std::stod(s.substr(at + 1), &n2);
    if (n1 != at || n2 != s.size() - at - 1) throw std::invalid_argument("trailing");
    return {id, t};
  } catch (const std::exception&) {
    throw UsageError(std::string(flag) + ": expected ID@SECONDS (e.g. 0@12.5), got '" + s + "'");
  }
}

int CmdRun(const RunArgs& a) {
  core::Mission m = LoadMission(a.mission);
  if (!a.controller.empty()) m.controller.type = ParseEnum(kControllers, a.controller, "--controller");
  if (!a.switching.empty()) m.controller.switching = ParseEnum(kSwitching, a.switching, "--switching");
  if (!a.gains.empty()) m.controller.gains = ParseEnum(kGainSets, a.gains, "--gains");
  if (!a.frame.empty()) m.formation_frame = ParseEnum(kFrames, a.frame, "--formation-frame");

  sim::SimOptions opt;
  opt.delivery = {a.publish_period_s, a.latency_s, a.loss, a.bus_seed};
  if (!(a.log_rate_hz > 0.0)) throw UsageError("--log-rate-hz must be > 0");
  opt.log_period_s = 1.0 / a.log_rate_hz;
  for (const auto& k : a.kills) opt.kills.push_back(ParseAgentAt(k, "--kill"));
  for (const auto& k : a.restarts) opt.restarts.push_back(ParseAgentAt(k, "--restart"));
  try {
    sim::Validate(opt, m);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }

  // Everything is validated before anything is written.
  const fs::path out(a.out);
  MakeOutDir(out);
  sim::Simulation simulation(m, opt);
  sim::SimResult r;
  // Mission time 0 on the wall clock (the logs' start_unix_ns, the MCAP's time base), so that
  // logs of one clock line up.
  const std::int64_t start_unix_ns =
      a.start_unix_ns >= 0
          ? a.start_unix_ns
          : std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
                .count();
  {
    sim::ProgressBar bar("flying " + m.name, !a.quiet);
    r = simulation.Run([&](double f) { bar.Update(f); });
  }
  r.recording.start_unix_ns = start_unix_ns;

  nlohmann::json config = {
      {"producer", std::string("swarm_sim ") + kVersion},
      {"dt_s", opt.agent.dt_s},
      {"integrator", "rk4"},
      {"plant_substeps", opt.agent.plant_substeps},
      {"log_period_s", r.recording.log_period_s},
      {"delivery",
       {{"publish_period_s", opt.delivery.publish_period_s},
        {"latency_s", opt.delivery.latency_s},
        {"loss_probability", opt.delivery.loss_probability},
        {"seed", opt.delivery.seed}}},
      // The age at which a silent leader is lost (LeaderSupervisor: deadline + lease).
      {"leader_timeout_s", opt.agent.supervision.deadline_s + opt.agent.supervision.lease_s},
      {"kills", nlohmann::json::array()},
      {"restarts", nlohmann::json::array()},
  };
  for (const auto& k : opt.kills) config["kills"].push_back({{"agent_id", k.agent_id}, {"t_s", k.t_s}});
  for (const auto& k : opt.restarts) config["restarts"].push_back({{"agent_id", k.agent_id}, {"t_s", k.t_s}});

  util::WriteFileAtomically(out / "mission.json", core::ToJson(m).dump(2) + "\n");
  util::WriteFileAtomically(out / "config.json", config.dump(2) + "\n");
  util::WriteFileAtomically(out / "metrics.json", core::ToJson(r.metrics).dump(2) + "\n");
  sim::WriteTelemetryCsv(r.recording, out / "telemetry.csv");
  sim::WriteFlightLogFile(r.recording, out / "flight.swarmlog");
  sim::WriteMcapFile(out / "flight.swarmlog", out / "flight.mcap");
  std::vector<std::string> plots;
  if (!a.no_plots) {
    MakeOutDir(out / "plots");
    plots = sim::WritePlots(r.recording, out / "plots");
  }

  if (!a.quiet) {
    std::printf("mission '%s': %zu agents, %.1f s simulated in %.2f s (%.2g agent steps/s)\n", m.name.c_str(),
                r.metrics.agents.size(), m.duration_s, r.metrics.wall_time_s, r.metrics.agent_steps_per_s);
    std::printf("  %-4s %-9s %10s %10s %11s %12s\n", "id", "role", "rms [mm]", "max [mm]", "settle [s]",
                "rotor sat>1s");
    for (const auto& ag : r.metrics.agents) {
      std::printf("  %-4d %-9s %10.2f %10.2f %11.2f %11.2f%%\n", ag.id, std::string(core::ToString(ag.role)).c_str(),
                  ag.rms_m * 1e3, ag.max_m * 1e3, ag.settling_time_s, ag.rotor_saturation_after_1s_fraction * 100);
    }
    std::printf(
        "  (leader: tracking error; followers: formation error against the actual leader; "
        "steady window t >= %.1f s)\n",
        m.steady_from_s);
    std::printf("results: %s\n", fs::absolute(out).string().c_str());
    std::printf("  metrics.json telemetry.csv flight.swarmlog flight.mcap mission.json config.json\n");
    if (!plots.empty()) {
      std::printf("  plots/:");
      for (const auto& p : plots) std::printf(" %s", p.c_str());
      std::printf("\n");
    }
  }
  return 0;
}

void WriteExperiment(const std::string& out, const std::string& stem, const std::vector<sim::ExperimentRow>& rows,
                     bool scale) {
  const std::string table = sim::FormatTable(rows, scale);
  std::printf("%s", table.c_str());
  if (out.empty()) return;
  MakeOutDir(out);
  util::WriteFileAtomically(fs::path(out) / (stem + ".md"), table);
  util::WriteFileAtomically(fs::path(out) / (stem + ".csv"), sim::FormatCsv(rows));
  util::WriteFileAtomically(fs::path(out) / (stem + ".json"), sim::ToJson(rows).dump(2) + "\n");
  std::printf("written: %s/%s.{md,csv,json}\n", fs::absolute(out).string().c_str(), stem.c_str());
}

struct ConvertArgs {
  std::string log, to = "mcap", out;
};

int CmdConvert(const ConvertArgs& a) {
  const fs::path in(a.log);
  fs::path out = a.out.empty() ? fs::path(in).replace_extension(".mcap") : fs::path(a.out);
  std::error_code ec;
  if (fs::equivalent(in, out, ec)) throw UsageError("--out: '" + out.string() + "' is the input log itself");
  flightlog::McapExportResult r;
  try {
    r = sim::WriteMcapFile(in, out);
  } catch (const flightlog::FlightLogError& e) {
    std::fprintf(stderr, "swarm_sim: error: %s: not a readable flight log: %s; nothing written\n", in.string().c_str(),
                 e.what());
    return 1;
  }
  if (r.truncated) {
    std::fprintf(stderr,
                 "swarm_sim: warning: %s is cut short (a crash mid-write?); converted the records before the cut\n",
                 in.string().c_str());
  }
  std::printf("%s: %llu state records, %llu events, %llu MCAP messages\n", out.string().c_str(),
              static_cast<unsigned long long>(r.state_records), static_cast<unsigned long long>(r.events),
              static_cast<unsigned long long>(r.messages));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"swarm_sim: in-process quadrotor swarm simulator (NTST-SMC leader-follower formation)"};
  app.set_version_flag("--version", kVersion);
  app.require_subcommand(1);

  RunArgs ra;
  auto* run = app.add_subcommand("run", "fly a mission in one process and write its results");
  run->add_option("mission", ra.mission, "mission file (JSON, version 1)")->required()->check(CLI::ExistingFile);
  run->add_option("--out,-o", ra.out, "output directory")->required();
  run->add_option("--publish-period-s", ra.publish_period_s,
                  "state publish period of the bus [s] (default: every 1 ms step)");
  run->add_option("--latency-s", ra.latency_s, "bus latency [s]; a sample is seen no earlier than the next step");
  run->add_option("--loss", ra.loss, "bus sample loss probability [0, 1)");
  run->add_option("--bus-seed", ra.bus_seed, "seed of the loss process");
  run->add_option("--log-rate-hz", ra.log_rate_hz, "telemetry rate of the recording [Hz]");
  run->add_option("--start-unix-ns", ra.start_unix_ns,
                  "wall-clock time of mission time 0 in the logs [ns since 1970] (default: now)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--kill", ra.kills, "stop agent ID at time T, as ID@T (repeatable)");
  run->add_option("--restart", ra.restarts,
                  "start killed agent ID again at time T, as ID@T: it joins from its start position (repeatable)");
  run->add_option("--controller", ra.controller, "override: smc, ntsmc, stsmc, ntstsmc");
  run->add_option("--switching", ra.switching, "override: sign, sat, tanh");
  run->add_option("--gains", ra.gains, "override: paper, tuned");
  run->add_option("--formation-frame", ra.frame, "override formation.frame: leader, reference, world");
  run->add_flag("--no-plots", ra.no_plots, "skip the SVG plots");
  run->add_flag("--quiet,-q", ra.quiet, "no summary, no progress bar");

  std::string cmp_out, cmp_gains = "tuned";
  auto* compare =
      app.add_subcommand("compare", "the single-quadrotor spiral for each controller and switching function");
  compare->add_option("--out,-o", cmp_out, "also write compare.{md,csv,json} here");
  compare->add_option("--gains", cmp_gains, "gain set: paper or tuned");

  std::string sw_out, sw_gains = "tuned", sw_switching = "sat";
  auto* sweep = app.add_subcommand("sweep", "gain sensitivity: k (or k1, k2) x 1, 1.5, 2, 2.5 (Tables 3-8)");
  sweep->add_option("--out,-o", sw_out, "also write sweep.{md,csv,json} here");
  sweep->add_option("--gains", sw_gains, "gain set: paper or tuned");
  sweep->add_option("--switching", sw_switching, "switching function: sign, sat or tanh");

  std::string val_mission;
  auto* validate = app.add_subcommand("validate", "check a mission file and print its effective form");
  validate->add_option("mission", val_mission, "mission file")->required()->check(CLI::ExistingFile);

  ConvertArgs ca;
  auto* convert = app.add_subcommand("convert", "write a flight log (.swarmlog) in another format");
  convert->add_option("log", ca.log, "flight log (.swarmlog)")->required()->check(CLI::ExistingFile);
  convert->add_option("--to", ca.to, "output format: mcap (the default)")->check(CLI::IsMember({"mcap"}));
  convert->add_option("--out,-o", ca.out, "output file (default: the log's path with the extension .mcap)");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*run) return CmdRun(ra);
    if (*convert) return CmdConvert(ca);
    if (*compare) {
      const auto gains = ParseEnum(kGainSets, cmp_gains, "--gains");
      sim::ProgressBar bar("compare");
      const auto rows = sim::RunCompare(gains, [&](double f) { bar.Update(f); });
      bar.Finish();
      WriteExperiment(cmp_out, "compare", rows, false);
      return 0;
    }
    if (*sweep) {
      const auto gains = ParseEnum(kGainSets, sw_gains, "--gains");
      const auto sw = ParseEnum(kSwitching, sw_switching, "--switching");
      sim::ProgressBar bar("sweep");
      const auto rows = sim::RunSweep(sw, gains, {1.0, 1.5, 2.0, 2.5}, [&](double f) { bar.Update(f); });
      bar.Finish();
      WriteExperiment(sw_out, "sweep", rows, true);
      return 0;
    }
    if (*validate) {
      const core::Mission m = LoadMission(val_mission);
      std::printf("%s\n", core::ToJson(m).dump(2).c_str());
      for (const core::MissionWarning& w : m.warnings) {
        std::fprintf(stderr, "%s: warning: %s [%s at %s]\n", val_mission.c_str(), w.message.c_str(), w.code.c_str(),
                     w.path.c_str());
      }
      std::fprintf(stderr, "%s: valid (%zu agents)\n", val_mission.c_str(), m.AgentIds().size());
      return 0;
    }
  } catch (const UsageError& e) {
    std::fprintf(stderr, "swarm_sim: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swarm_sim: failed: %s\n", e.what());
    return 1;
  }
  return 0;
}
