// Result files of a simulated (or recorded) flight: telemetry CSV and SVG plots of the
// paper's figure types. The flight log codec lives in swarm::flightlog (idl/flightlog).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "swarm/core/metrics.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {

/// One row per record: t_s, agent_id, role, status, position, velocity, attitude, commands,
/// surfaces, reference, true error (columns named with units). Written atomically
/// (temporary file + rename).
void WriteTelemetryCsv(const FlightRecording& rec, const std::filesystem::path& file);

/// Writes the plots into dir and returns the file names written:
/// trajectories_3d.svg (3-D view with formation snapshots), position.svg and attitude.svg
/// (against reference), formation_error.svg, controls.svg, surfaces.svg.
std::vector<std::string> WritePlots(const FlightRecording& rec, const std::filesystem::path& dir);

}  // namespace swarm::sim
