// The telemetry CSV (WriteTelemetryCsv): swarm::flightlog's CSV of agent samples.
#include <ostream>

#include "atomic_write.hpp"
#include "swarm/flightlog/csv.hpp"
#include "swarm/sim/outputs.hpp"

namespace swarm::sim {

using namespace detail;

void WriteTelemetryCsv(const FlightRecording& rec, const fs::path& file) {
  WriteAtomically(file, [&](std::ostream& out) {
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
