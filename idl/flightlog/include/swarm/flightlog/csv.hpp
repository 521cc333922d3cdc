// The CSV of agent samples: one column list for every CSV of core::AgentSample rows in the
// project (swarm_sim's telemetry.csv, swarm_agent --record, the server's
// GET /api/v1/missions/{id}/log?format=csv). Unit-suffixed column names; role and status as
// text (core::ToString); numbers in the shortest form that parses back to the same double
// (std::to_chars), so a row reads back bit for bit. A cell that its producer does not know
// (true_error_* outside a simulator, mission_id and stamp_ns outside an agent) is empty.
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/types.hpp"

namespace swarm::flightlog {

/// One CSV row: the sample, and what only some producers know.
struct CsvRow {
  core::AgentSample sample{};
  std::optional<core::Vec3> true_error_m;   ///< error against the true leader (simulator)
  std::optional<std::uint64_t> mission_id;  ///< the DDS mission id (agent record)
  std::optional<std::int64_t> stamp_ns;     ///< CLOCK_REALTIME at publish (agent record)
};

/// The column names, in order (57 of them: the last four, the safety filter's, are absent in
/// files written before them, which ReadCsv reads with the filter's fields false and -1).
const std::vector<std::string>& CsvColumns();
/// The header line: the column names joined by ',' (no newline).
const std::string& CsvHeader();

/// Writes the header at construction, then one line per Write. Buffers internally: the text
/// reaches the stream once more than chunk_bytes are buffered (0: at every row), and at
/// Flush() or destruction. Stream errors are the caller's to check (out.fail()).
class CsvWriter {
 public:
  explicit CsvWriter(std::ostream& out, std::size_t chunk_bytes = std::size_t{1} << 20);
  ~CsvWriter();  ///< hands the buffer to the stream (no stream flush)
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  void Write(const CsvRow& r);
  /// The buffered text to the stream, then out.flush().
  void Flush();

 private:
  void Drain();
  std::ostream& out_;
  std::size_t chunk_bytes_;
  std::string buf_;
};

/// Reads a CSV written by CsvWriter. Throws std::runtime_error naming `name` and the line for
/// a wrong header or a malformed row. A last line without its newline (a writer killed
/// mid-line) is dropped and sets *truncated (if given).
std::vector<CsvRow> ReadCsv(std::istream& in, std::string_view name, bool* truncated = nullptr);

class Reader;  // flightlog.hpp
/// The CSV of a flight log: the header, then a row per state record, in log order (events
/// are skipped). Returns the number of rows. Throws FlightLogError for a corrupt log; a log
/// cut short ends the CSV there (log.truncated() tells).
std::uint64_t WriteCsv(Reader& log, std::ostream& out);

}  // namespace swarm::flightlog
