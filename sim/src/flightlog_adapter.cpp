// A recording to and from a swarm::flightlog file (WriteFlightLogFile, ReadRecording), and a
// flight log file as MCAP (WriteMcapFile).
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "swarm/core/mission.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/util/atomic_file.hpp"

namespace swarm::sim {

namespace fs = std::filesystem;

void WriteFlightLogFile(const FlightRecording& rec, const fs::path& file, std::string_view producer) {
  util::ReplaceAtomically(file, [&](const fs::path& tmp) {
    flightlog::Writer w(tmp);
    flightlog::Header h;
    h.mission_json = core::ToJson(rec.mission).dump();
    h.dt_s = rec.dt_s;
    h.log_period_s = rec.log_period_s;
    h.agent_ids = rec.agent_ids;
    h.producer = std::string(producer);
    h.start_unix_ns = rec.start_unix_ns;
    w.WriteHeader(h);
    std::map<int, core::AgentStatus> last_status;
    for (const TelemetryRecord& r : rec.records) {
      const auto it = last_status.find(r.s.agent_id);
      if (it != last_status.end() && it->second != r.s.status) {
        const nlohmann::json detail = {
            {"agent_id", r.s.agent_id}, {"from", core::ToString(it->second)}, {"to", core::ToString(r.s.status)}};
        w.WriteEvent(r.s.t_s, "status_change", detail.dump());
      }
      last_status[r.s.agent_id] = r.s.status;
      w.Write(r.s, &r.true_error_m);
    }
    w.Close();
  });
}

flightlog::McapExportResult WriteMcapFile(const fs::path& log, const fs::path& file) {
  flightlog::McapExportResult result;
  util::WriteAtomically(file, [&](std::ostream& out) { result = flightlog::WriteMcap(log, out); });
  return result;
}

FlightRecording ReadRecording(const fs::path& file, bool* truncated) {
  flightlog::Reader reader(file);
  const flightlog::Header& h = reader.ReadHeader();
  FlightRecording rec;
  rec.mission = core::ParseMissionText(h.mission_json);
  rec.dt_s = h.dt_s;
  rec.log_period_s = h.log_period_s;
  rec.agent_ids = h.agent_ids;
  rec.start_unix_ns = h.start_unix_ns;
  flightlog::Record r;
  while (reader.Next(r)) {
    if (r.kind != flightlog::Record::Kind::kState) continue;
    rec.records.push_back({r.state.sample, r.state.true_error_m.value_or(r.state.sample.error_m)});
  }
  if (truncated != nullptr) *truncated = reader.truncated();
  return rec;
}

}  // namespace swarm::sim
