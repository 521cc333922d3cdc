// The telemetry CSV (WriteTelemetryCsv): swarm::flightlog's CSV of agent samples.
#include <filesystem>
#include <ostream>

#include "swarm/flightlog/csv.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/util/atomic_file.hpp"

namespace swarm::sim {

namespace fs = std::filesystem;

void WriteTelemetryCsv(const FlightRecording& rec, const fs::path& file) {
  util::WriteAtomically(file, [&](std::ostream& out) {
    flightlog::CsvWriter w(out);
    flightlog::CsvRow row;
    for (const TelemetryRecord& r : rec.records) {
      row.sample = r.s;
      row.true_error_m = r.true_error_m;
      w.Write(row);
    }
    w.Flush();
  });
}

}  // namespace swarm::sim
