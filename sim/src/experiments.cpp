#include "swarm/sim/experiments.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "swarm/sim/simulation.hpp"

namespace swarm::sim {

core::Mission SingleQuadSpiral(const core::ControllerConfig& cfg, double duration_s, double steady_from_s) {
  core::Mission m;
  m.name = "single-quad-spiral";
  m.duration_s = duration_s;
  m.steady_from_s = steady_from_s;
  m.leader_id = 0;
  m.trajectory.type = core::TrajectoryType::kSpiral;
  m.controller = cfg;
  return m;
}

namespace {

ExperimentRow RunOne(const core::ControllerConfig& cfg) {
  SimOptions opt;
  opt.record = false;
  Simulation sim(SingleQuadSpiral(cfg), opt);
  SimResult r = sim.Run();
  return {cfg, r.metrics.agents.at(0)};
}

std::vector<ExperimentRow> RunAll(const std::vector<core::ControllerConfig>& cfgs, const Progress& progress) {
  std::vector<ExperimentRow> rows;
  for (std::size_t i = 0; i < cfgs.size(); ++i) {
    rows.push_back(RunOne(cfgs[i]));
    if (progress) progress(static_cast<double>(i + 1) / static_cast<double>(cfgs.size()));
  }
  return rows;
}

constexpr core::ControllerType kTypes[] = {core::ControllerType::kSmc, core::ControllerType::kNtsm,
                                           core::ControllerType::kSt, core::ControllerType::kNtst};

}  // namespace

std::vector<ExperimentRow> RunCompare(core::GainSet gains, const Progress& progress) {
  std::vector<core::ControllerConfig> cfgs;
  for (auto t : kTypes) {
    for (auto sw : {core::Switching::kSign, core::Switching::kSat, core::Switching::kTanh}) {
      cfgs.push_back({t, sw, gains, 1.0});
    }
  }
  return RunAll(cfgs, progress);
}

std::vector<ExperimentRow> RunSweep(core::Switching switching, core::GainSet gains, const std::vector<double>& scales,
                                    const Progress& progress) {
  std::vector<core::ControllerConfig> cfgs;
  for (auto t : kTypes) {
    for (double s : scales) cfgs.push_back({t, switching, gains, s});
  }
  return RunAll(cfgs, progress);
}

std::string FormatTable(const std::vector<ExperimentRow>& rows, bool show_scale) {
  std::ostringstream os;
  os << "| controller | switching | gains |" << (show_scale ? " scale |" : "")
     << " rms [mm] | max [mm] | settle 5cm [s] | overshoot [%] | TV u1 [N/s] | TV u2 [N/s] | TV u3 "
        "[N/s] | TV u4 [N m/s] | rotor sat [%] |\n";
  os << "|---|---|---|" << (show_scale ? "---|" : "") << "---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& r : rows) {
    const auto& m = r.metrics;
    std::snprintf(buf, sizeof buf, "| %s | %s | %s |", std::string(core::ToString(r.controller.type)).c_str(),
                  std::string(core::ToString(r.controller.switching)).c_str(),
                  std::string(core::ToString(r.controller.gains)).c_str());
    os << buf;
    if (show_scale) {
      std::snprintf(buf, sizeof buf, " x%.1f |", r.controller.gain_scale);
      os << buf;
    }
    std::snprintf(buf, sizeof buf, " %.2f | %.2f | %.2f | %.1f | %.3g | %.3g | %.3g | %.3g | %.2f |\n", m.rms_m * 1e3,
                  m.max_m * 1e3, m.settling_time_s, m.overshoot_pct, m.control_tv_per_s[0], m.control_tv_per_s[1],
                  m.control_tv_per_s[2], m.control_tv_per_s[3], m.rotor_saturation_fraction * 100.0);
    os << buf;
  }
  return os.str();
}

std::string FormatCsv(const std::vector<ExperimentRow>& rows) {
  std::ostringstream os;
  os << "controller,switching,gains,gain_scale,rms_m,max_m,settling_time_s,overshoot_pct,"
        "tv_u1_N_s,tv_u2_N_s,tv_u3_N_s,tv_u4_N_m_s,rotor_saturation_fraction\n";
  char buf[512];
  for (const auto& r : rows) {
    const auto& m = r.metrics;
    std::snprintf(buf, sizeof buf, "%s,%s,%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  std::string(core::ToString(r.controller.type)).c_str(),
                  std::string(core::ToString(r.controller.switching)).c_str(),
                  std::string(core::ToString(r.controller.gains)).c_str(), r.controller.gain_scale, m.rms_m, m.max_m,
                  m.settling_time_s, m.overshoot_pct, m.control_tv_per_s[0], m.control_tv_per_s[1],
                  m.control_tv_per_s[2], m.control_tv_per_s[3], m.rotor_saturation_fraction);
    os << buf;
  }
  return os.str();
}

nlohmann::json ToJson(const std::vector<ExperimentRow>& rows) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : rows) {
    nlohmann::json j = core::ToJson(r.metrics);
    j["controller"] = std::string(core::ToString(r.controller.type));
    j["switching"] = std::string(core::ToString(r.controller.switching));
    j["gains"] = std::string(core::ToString(r.controller.gains));
    j["gain_scale"] = r.controller.gain_scale;
    a.push_back(j);
  }
  return a;
}

}  // namespace swarm::sim
