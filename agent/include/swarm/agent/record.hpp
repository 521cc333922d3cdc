// CSV record of the samples an agent published (swarm_agent --record FILE): one line per
// published sample in swarm::flightlog's CSV of agent samples (flightlog/csv.hpp, the
// columns of swarm_sim's telemetry.csv), full precision, so that runs can be compared
// sample for sample (lockstep vs the in-process sim, tests/agent/).
#pragma once

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/flightlog/csv.hpp"

namespace swarm::agent {

struct RecordRow {
  core::AgentSample s{};
  std::uint64_t mission_id = 0;
  std::int64_t stamp_ns = 0;  ///< CLOCK_REALTIME at publish
};

class SampleRecorder {
 public:
  /// Opens (truncates) `path` and writes the header; throws std::runtime_error.
  explicit SampleRecorder(const std::string& path);
  ~SampleRecorder();
  SampleRecorder(const SampleRecorder&) = delete;
  SampleRecorder& operator=(const SampleRecorder&) = delete;
  void Add(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns);
  void Flush();

 private:
  std::ofstream out_;
  std::optional<flightlog::CsvWriter> csv_;
};

/// Reads a record file; throws std::runtime_error naming the line on malformed input. A
/// truncated last line (the agent killed mid-write) is dropped.
std::vector<RecordRow> ReadRecord(const std::string& path);

}  // namespace swarm::agent
