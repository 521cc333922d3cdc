// The plot files (WritePlots): the figures against time, and the 3-D view from plot_3d.cpp.
#include "plots.hpp"

#include <array>
#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "plot_figure.hpp"
#include "svg.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/util/atomic_file.hpp"

namespace swarm::sim {

namespace fs = std::filesystem;

namespace detail {

namespace {

std::string AgentLabel(const FlightRecording& rec, int id) {
  return "agent " + std::to_string(id) + (id == rec.mission.leader_id ? " (leader)" : "");
}

}  // namespace

std::vector<LegendEntry> AgentLegend(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  std::vector<LegendEntry> l;
  for (std::size_t i = 0; i < tracks.size() && i < kMaxLegendAgents; ++i) {
    l.push_back({AgentLabel(rec, tracks[i].id), ColorOf(i), false, false});
  }
  if (tracks.size() > kMaxLegendAgents) {
    l.push_back({"... " + std::to_string(tracks.size() - kMaxLegendAgents) + " more", "", false, false});
  }
  return l;
}

std::string FigureTitle(const FlightRecording& rec, std::string_view what) {
  return std::string(what) + " - mission '" + rec.mission.name + "'";
}

}  // namespace detail

using namespace detail;

namespace {

/// One track per agent, in agent_ids order (ids only seen in records are appended).
std::vector<AgentTrack> Tracks(const FlightRecording& rec) {
  std::vector<AgentTrack> tracks;
  std::map<int, std::size_t> index;
  for (const int id : rec.agent_ids) {
    if (index.emplace(id, tracks.size()).second) tracks.push_back({id, {}});
  }
  for (const TelemetryRecord& t : rec.records) {
    const int id = t.s.agent_id;
    auto it = index.find(id);
    if (it == index.end()) {
      it = index.emplace(id, tracks.size()).first;
      tracks.push_back({id, {}});
    }
    tracks[it->second].r.push_back(&t);
  }
  return tracks;
}

/// One series per agent of f(record) against time.
template <class F>
Series TimeSeries(const AgentTrack& t, std::size_t agent_index, bool dashed, F&& f) {
  Series s;
  s.color = ColorOf(agent_index);
  s.dashed = dashed;
  s.x.reserve(t.r.size());
  s.y.reserve(t.r.size());
  for (const TelemetryRecord* r : t.r) {
    s.x.push_back(r->s.t_s);
    s.y.push_back(f(*r));
  }
  return s;
}

constexpr double kRadToDeg = 180.0 / core::kPi;

std::string PositionPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 3> kAxis{"x", "y", "z"};
  std::vector<Panel> panels;
  for (int k = 0; k < 3; ++k) {
    Panel p;
    p.title = std::string(kAxis[static_cast<std::size_t>(k)]) + " (solid) and reference (dashed)";
    p.x_label = "t [s]";
    p.y_label = std::string(kAxis[static_cast<std::size_t>(k)]) + " [m]";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.p_W[k]; }));
      p.series.push_back(TimeSeries(tracks[i], i, true, [k](const TelemetryRecord& r) { return r.s.p_ref_W[k]; }));
    }
    panels.push_back(std::move(p));
  }
  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"reference", "#555555", true, false});
  return RenderFigure(FigureTitle(rec, "Position"), panels, 1, legend);
}

std::string AttitudePlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 3> kAxis{"phi", "theta", "psi"};
  std::vector<Panel> panels;
  for (int k = 0; k < 3; ++k) {
    const std::string name = kAxis[static_cast<std::size_t>(k)];
    Panel p;
    p.title = name + " (solid) and command (dashed)";
    p.x_label = "t [s]";
    p.y_label = name + " [deg]";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(
          TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.euler_rad[k] * kRadToDeg; }));
      p.series.push_back(
          TimeSeries(tracks[i], i, true, [k](const TelemetryRecord& r) { return r.s.euler_cmd_rad[k] * kRadToDeg; }));
    }
    panels.push_back(std::move(p));
  }
  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"command", "#555555", true, false});
  return RenderFigure(FigureTitle(rec, "Attitude"), panels, 1, legend);
}

std::string FormationErrorPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  Panel p;
  p.title = "|true error|: followers against the actual leader, leader against its reference";
  p.x_label = "t [s]";
  p.y_label = "|e| [m]";
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    p.series.push_back(TimeSeries(tracks[i], i, false, [](const TelemetryRecord& r) { return r.true_error_m.norm(); }));
  }
  return RenderFigure(FigureTitle(rec, "Formation error"), {p}, 1, AgentLegend(rec, tracks));
}

std::string ControlsPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 4> kLabel{"U1 [N]", "u2 [N]", "u3 [N]", "u4 [N m]"};
  static constexpr std::array<const char*, 4> kTitle{"total thrust U1", "roll input u2", "pitch input u3",
                                                     "yaw input u4"};
  std::vector<Panel> panels;
  for (int k = 0; k < 4; ++k) {
    Panel p;
    p.title = kTitle[static_cast<std::size_t>(k)];
    p.x_label = "t [s]";
    p.y_label = kLabel[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.u[k]; }));
    }
    panels.push_back(std::move(p));
  }
  return RenderFigure(FigureTitle(rec, "Control inputs"), panels, 1, AgentLegend(rec, tracks));
}

std::string SurfacesPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  // Row-major in a 2-column grid: translation on the left, rotation on the right.
  static constexpr std::array<std::size_t, 6> kOrder{0, 3, 1, 4, 2, 5};
  static constexpr std::array<const char*, 6> kName{"s_x", "s_y", "s_z", "s_phi", "s_theta", "s_psi"};
  std::vector<Panel> panels;
  for (const std::size_t k : kOrder) {
    Panel p;
    p.title = std::string("sliding surface ") + kName[k];
    p.x_label = "t [s]";
    p.y_label = std::string(kName[k]) + " (controller units)";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.surface[k]; }));
    }
    panels.push_back(std::move(p));
  }
  return RenderFigure(FigureTitle(rec, "Sliding surfaces"), panels, 2, AgentLegend(rec, tracks));
}

}  // namespace

std::vector<std::string> WritePlots(const FlightRecording& rec, const fs::path& dir) {
  fs::create_directories(dir);
  const std::vector<AgentTrack> tracks = Tracks(rec);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"trajectories_3d.svg", Trajectories3dPlot(rec, tracks)},
      {"position.svg", PositionPlot(rec, tracks)},
      {"attitude.svg", AttitudePlot(rec, tracks)},
      {"formation_error.svg", FormationErrorPlot(rec, tracks)},
      {"controls.svg", ControlsPlot(rec, tracks)},
      {"surfaces.svg", SurfacesPlot(rec, tracks)},
  };
  std::vector<std::string> names;
  for (const auto& [name, text] : files) {
    util::WriteAtomically(
        dir / name, [&](std::ostream& out) { out.write(text.data(), static_cast<std::streamsize>(text.size())); });
    names.push_back(name);
  }
  return names;
}

}  // namespace swarm::sim
