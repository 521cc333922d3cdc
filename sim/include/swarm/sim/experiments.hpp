// The paper's experiments: controller comparison on the single-quadrotor spiral and the
// gain-sensitivity sweep of Tables 3-8 (MATH.md §6, §9).
#pragma once

#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "swarm/core/controller.hpp"
#include "swarm/core/metrics.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::sim {

/// The single-quadrotor tracking mission: the leader's initial condition on the spiral,
/// T = 20 s, steady window from 10 s (MATH.md §8-9), drag wind.
core::Mission SingleQuadSpiral(const core::ControllerConfig& cfg, double duration_s = 20.0,
                               double steady_from_s = 10.0);

struct ExperimentRow {
  core::ControllerConfig controller{};
  core::AgentMetrics metrics{};
};

using Progress = std::function<void(double)>;

/// Every controller x switching function on the spiral.
std::vector<ExperimentRow> RunCompare(core::GainSet gains, const Progress& progress = {});
/// Every controller at gain scales (default 1, 1.5, 2, 2.5).
std::vector<ExperimentRow> RunSweep(core::Switching switching, core::GainSet gains,
                                    const std::vector<double>& scales = {1.0, 1.5, 2.0, 2.5},
                                    const Progress& progress = {});

/// A Markdown table (also readable on a terminal).
std::string FormatTable(const std::vector<ExperimentRow>& rows, bool show_scale);
std::string FormatCsv(const std::vector<ExperimentRow>& rows);
nlohmann::json ToJson(const std::vector<ExperimentRow>& rows);

}  // namespace swarm::sim
