// Result files of a simulated (or recorded) flight: telemetry CSV and SVG plots of the
// paper's figure types. The flight log codec lives in swarm::flightlog (idl/flightlog).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/metrics.hpp"
#include "swarm/flightlog/mcap_export.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {

/// One row per record in swarm::flightlog's CSV of agent samples (flightlog::CsvColumns():
/// t_s, agent_id, role, status, position, velocity, attitude, commands, surfaces, reference,
/// error, true error; mission_id and stamp_ns empty). Written atomically (temporary file +
/// rename).
void WriteTelemetryCsv(const FlightRecording& rec, const std::filesystem::path& file);

/// The flight log of rec (swarm::flightlog format, mission_json = core::ToJson(mission)), with
/// a "status_change" event (detail {"agent_id", "from", "to"}) wherever an agent's status
/// changes between its records. Written atomically (temporary file + rename).
void WriteFlightLogFile(const FlightRecording& rec, const std::filesystem::path& file,
                        std::string_view producer = "swarm_sim 0.1");

/// The MCAP of the flight log file `log` (flightlog::WriteMcap: per agent its state and its
/// frame, the events, Foxglove's scene), written atomically (temporary file + rename) to
/// `file`. Throws flightlog::FlightLogError for a corrupt log, leaving no file behind.
flightlog::McapExportResult WriteMcapFile(const std::filesystem::path& log, const std::filesystem::path& file);

/// Reads a flight log back into a recording (events are skipped). The mission comes from the
/// header's mission_json (throws core::MissionError if it does not parse); a state record
/// without a true error gets the agent's own error estimate error_m. A log cut short by a
/// crash yields the records before the cut, and sets *truncated (if given). Throws
/// flightlog::FlightLogError for a corrupt log.
FlightRecording ReadRecording(const std::filesystem::path& file, bool* truncated = nullptr);

/// Writes the plots into dir and returns the file names written:
/// trajectories_3d.svg (3-D view with formation snapshots), position.svg and attitude.svg
/// (against reference), formation_error.svg, controls.svg, surfaces.svg.
/// Creates dir if needed; each file is written atomically and is byte-identical for identical
/// input. Series are decimated to at most 2000 points (per-bucket min/max, peaks kept).
std::vector<std::string> WritePlots(const FlightRecording& rec, const std::filesystem::path& dir);

}  // namespace swarm::sim
