// CSV record of the samples an agent published (swarm_agent --record FILE): one line per
// published sample, full double precision, so that runs can be compared sample for sample
// (lockstep vs the in-process sim, tests/agent/).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "swarm/core/agent_sample.hpp"

namespace swarm::dds {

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
  std::FILE* f_ = nullptr;
};

/// The CSV header line (without newline).
std::string RecordHeader();
/// Reads a record file; throws std::runtime_error naming the line on malformed input.
std::vector<RecordRow> ReadRecord(const std::string& path);

}  // namespace swarm::dds
