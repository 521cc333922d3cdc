// Private to sim/src: what the plot files share (records grouped by agent, the agent legend,
// figure titles) and the 3-D figure (plot_3d.cpp).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "plot_figure.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim::detail {

// --- Grouping records by agent ----------------------------------------------------------

struct AgentTrack {
  int id = 0;
  std::vector<const TelemetryRecord*> r;
};

std::vector<LegendEntry> AgentLegend(const FlightRecording& rec, const std::vector<AgentTrack>& tracks);

std::string FigureTitle(const FlightRecording& rec, std::string_view what);

/// The 3-D view of the paths with formation snapshots (trajectories_3d.svg).
std::string Trajectories3dPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks);

}  // namespace swarm::sim::detail
