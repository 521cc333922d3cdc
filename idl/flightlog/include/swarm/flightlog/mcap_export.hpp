// A flight log as MCAP (https://mcap.dev), for Foxglove, Lichtblick and every other MCAP
// reader. Message encoding and schema encoding "protobuf" (MCAP's well-known profile: each
// schema is a binary google.protobuf.FileDescriptorSet of its file and its dependencies).
// Channels, per agent <id> in the header's order:
//   /agent/<id>/state  swarm.flightlog.pb.StateSample, every state record of the agent
//   /agent/<id>/tf     foxglove.FrameTransform, frame "agent_<id>" under "world" (position,
//                      attitude as a quaternion of the ZYX Euler angles, MATH.md §1)
// and for the swarm:
//   /events            swarm.flightlog.pb.Event, every event of the log
//   /scene             foxglove.SceneUpdate, once at the first record: a box and a label per
//                      quadrotor (locked to its frame) and the leader's reference path
// Log time = publish time = start_unix_ns + t_s (ns), so logs of one clock line up. The
// mission JSON is the attachment "mission.json" (application/json); the log header is the
// metadata record "swarm.flightlog", the events also the metadata record "swarm.events".
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "swarm/flightlog/mcap_records.hpp"

namespace swarm::flightlog {

struct McapExportOptions {
  /// CLOCK_REALTIME of mission time 0 [ns]; unset: the log header's start_unix_ns.
  std::optional<std::int64_t> start_unix_ns;
  /// More metadata records, written after the log's own (e.g. the server's mission record).
  std::vector<mcap::MetadataRecord> metadata;
  std::size_t chunk_bytes = std::size_t{1} << 20;
  std::string library = "swarm_flightlog";
};

struct McapExportResult {
  std::uint64_t state_records = 0;
  std::uint64_t events = 0;
  std::uint64_t messages = 0;  ///< MCAP messages written (all channels)
  bool truncated = false;      ///< the log ended in a truncated message (a crash mid-write)
};

/// Writes the MCAP of the flight log file `log` to `out` (the log is read twice: once for the
/// scene, once for the messages). A log cut short ends the MCAP there (result.truncated).
/// Throws FlightLogError for a missing, empty or corrupt log (nothing useful was written
/// then), std::runtime_error if `out` fails.
McapExportResult WriteMcap(const std::filesystem::path& log, std::ostream& out, const McapExportOptions& opt = {});

}  // namespace swarm::flightlog
