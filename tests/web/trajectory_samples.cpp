// trajectory_samples: core's trajectories sampled for the UI's copy of them
// (web/src/trajectory.ts), which web/tests/unit/trajectory_core.test.ts compares against
// these samples (ctest web_trajectory_samples, the fixture of web_unit; docs/ui.md "Tests").
//   trajectory_samples OUT.json [MISSION.json ...]
// Every case is a mission parsed by core's mission parser (ParseMissionText, as the server
// does), its trajectory built by core::Trajectory and sampled over [-1 s, duration + 1 s]
// (the waypoint spline's holds on both sides included) at evenly spaced times, at 0 and the
// duration, and at every waypoint time and the midpoints between them. The built-in cases
// below give every trajectory type non-default parameters (and one case per type with the
// defaults only); the missions named on the command line (the ones the UI ships) are added.
// OUT.json: {"types": [core's type names], "cases": [{"name", "type", "duration_s",
// "trajectory" (the mission's trajectory object as written), "effective" (core's ToJson of
// it, every default filled in), "samples": [{"t_s", "p_m", "v_m_s", "a_m_s2"}]}]}. The
// samples are written with 17 significant digits (%.17g), the trajectory objects by
// nlohmann::json (the shortest text of each double): both read back exactly. Exits 1, naming
// the type, if a trajectory type of core has no case.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <exception>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/core/trajectory.hpp"

namespace {

namespace core = swarm::core;
using nlohmann::json;

// One mission per case: only what the trajectory needs (version, name, duration_s, trajectory).
struct BuiltIn {
  const char* name;
  double duration_s;
  const char* trajectory;  // JSON text of the mission's "trajectory"
};

constexpr BuiltIn kBuiltIns[] = {
    {"spiral", 90.0,
     R"({"type": "spiral", "center_m": [1.5, -2.25, 0.5], "radius_m": 4.25, "angular_rate_rad_s": -0.7,
         "climb_rate_m_s": 0.35})"},
    {"s_path", 75.0,
     R"({"type": "s_path", "center_m": [-3, 1.125, 2], "radius_m": 2.5, "angular_rate_rad_s": 1.3,
         "climb_rate_m_s": -0.1, "forward_rate_m_s": 0.6})"},
    {"line", 40.0, R"({"type": "line", "start_m": [1, -2, 3], "velocity_m_s": [0.5, -0.25, 0.125]})"},
    {"circle", 120.0, R"({"type": "circle", "center_m": [2, 3, 4], "radius_m": 5.5, "angular_rate_rad_s": 0.45})"},
    {"figure_eight", 200.0,
     R"({"type": "figure_eight", "center_m": [-1, 0.5, 3], "radius_m": 6, "angular_rate_rad_s": -0.35})"},
    {"hover", 10.0, R"({"type": "hover", "center_m": [3.25, -1.5, 2.75]})"},
    // Uneven gaps (one of 0.4 s), a first waypoint after t = 0 (held before it), every axis moving.
    {"waypoints", 50.0,
     R"({"type": "waypoints", "waypoints": [
         {"t_s": 2.5, "p_m": [0, 0, 1]}, {"t_s": 6, "p_m": [1.5, -0.5, 2.25]}, {"t_s": 6.4, "p_m": [1.75, -0.25, 2.5]},
         {"t_s": 15, "p_m": [7, 3, 2]}, {"t_s": 21.75, "p_m": [4, 8.5, 3.5]}, {"t_s": 33, "p_m": [-2, 5, 1.25]},
         {"t_s": 40, "p_m": [-2.5, -1, 2]}]})"},
    {"waypoints_one_segment", 12.0,
     R"({"type": "waypoints", "waypoints": [{"t_s": 1, "p_m": [-1, 2, 0.5]}, {"t_s": 9, "p_m": [4, -3, 2.5]}]})"},
    // The defaults: the UI's must be core's.
    {"spiral_defaults", 30.0, R"({"type": "spiral"})"},
    {"s_path_defaults", 30.0, R"({"type": "s_path"})"},
    {"line_defaults", 30.0, R"({"type": "line"})"},
    {"circle_defaults", 30.0, R"({"type": "circle"})"},
    {"figure_eight_defaults", 30.0, R"({"type": "figure_eight"})"},
    {"hover_defaults", 30.0, R"({"type": "hover"})"},
};

constexpr int kEvenSamples = 401;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<double> SampleTimes(const core::TrajectorySpec& spec, double duration_s) {
  std::vector<double> t;
  const double t0 = -1.0;
  const double t1 = duration_s + 1.0;
  for (int i = 0; i < kEvenSamples; ++i) t.push_back(t0 + (t1 - t0) * i / (kEvenSamples - 1));
  t.push_back(0.0);
  t.push_back(duration_s);
  const auto& w = spec.waypoints;
  for (std::size_t i = 0; i < w.size(); ++i) {
    t.push_back(w[i].t_s);
    if (i + 1 < w.size()) t.push_back(0.5 * (w[i].t_s + w[i + 1].t_s));
  }
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  return t;
}

// %.17g: 17 significant digits, enough for any double to read back exactly.
std::string Num(double x) {
  if (!std::isfinite(x)) throw std::runtime_error("not finite: " + std::to_string(x));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::string Vec(const core::Vec3& v) { return "[" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) + "]"; }

// One case: the mission's trajectory as written, core's effective one and the samples.
std::string CaseJson(const std::string& name, const std::string& mission_text) {
  const json mission = json::parse(mission_text);
  const core::Mission m = core::ParseMissionText(mission_text);
  const core::Trajectory traj(m.trajectory);
  std::string out = "    {\"name\": " + json(name).dump() +
                    ", \"type\": " + json(std::string(core::ToString(m.trajectory.type))).dump() +
                    ", \"duration_s\": " + Num(m.duration_s) +
                    ",\n     \"trajectory\": " + mission.at("trajectory").dump() +
                    ",\n     \"effective\": " + core::ToJson(m).at("trajectory").dump() + ",\n     \"samples\": [\n";
  const std::vector<double> times = SampleTimes(m.trajectory, m.duration_s);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const core::TrajectoryPoint p = traj.Sample(times[i]);
    out += "      {\"t_s\": " + Num(times[i]) + ", \"p_m\": " + Vec(p.p_W) + ", \"v_m_s\": " + Vec(p.v_W) +
           ", \"a_m_s2\": " + Vec(p.a_W) + "}" + (i + 1 < times.size() ? ",\n" : "\n");
  }
  return out + "    ]}";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: trajectory_samples OUT.json [MISSION.json ...]\n");
    return 2;
  }
  try {
    std::vector<std::string> cases;
    std::set<std::string> covered;
    for (const BuiltIn& b : kBuiltIns) {
      const json mission = {
          {"version", 1}, {"name", b.name}, {"duration_s", b.duration_s}, {"trajectory", json::parse(b.trajectory)}};
      cases.push_back(CaseJson(b.name, mission.dump()));
      covered.insert(mission["trajectory"]["type"].get<std::string>());
    }
    for (int i = 2; i < argc; ++i) {
      const std::string path = argv[i];
      const std::string base = path.substr(path.find_last_of('/') + 1);
      cases.push_back(CaseJson("missions/" + base, ReadText(path)));
    }
    json types = json::array();
    for (const auto& e : core::kTrajectoryTypeNames) {
      const std::string type(e.name);
      types.push_back(type);
      if (covered.count(type) == 0) {
        std::fprintf(stderr, "trajectory_samples: no built-in case for trajectory type \"%s\"; add one\n",
                     type.c_str());
        return 1;
      }
    }
    std::string text = "{\"types\": " + types.dump() + ",\n \"cases\": [\n";
    for (std::size_t i = 0; i < cases.size(); ++i) text += cases[i] + (i + 1 < cases.size() ? ",\n" : "\n");
    text += " ]}\n";
    std::ofstream out(argv[1], std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw std::runtime_error(std::string("cannot write ") + argv[1]);
    std::printf("trajectory_samples: %zu cases, %zu trajectory types, written to %s\n", cases.size(), types.size(),
                argv[1]);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trajectory_samples: %s\n", e.what());
    return 1;
  }
}
