// Private to mission_server/src: what the files of MissionService share (service.cpp,
// mission_lifecycle.cpp, storage_guard.cpp, telemetry_streams.cpp, mission_requests.cpp,
// json_views.cpp, prometheus_text.cpp, safety_events.cpp): the time helpers and the worker's per-agent and
// per-mission state.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/server/avoidance_watch.hpp"
#include "swarm/server/formation_metrics.hpp"
#include "swarm/server/recorder.hpp"
#include "swarm/server/service.hpp"
#include "swarm/server/telemetry_json.hpp"
#include "swarm/server/time_util.hpp"
#include "swarm/util/version.hpp"

namespace swarm::server {

namespace service_detail {

using nlohmann::json;

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr double kBatchSlack_s = 0.01;      // a batch waits this long past its window for late samples
constexpr double kLastSampleWait_s = 0.25;  // past the duration: how long an agent's last sample is waited for
// An agent announcing an older revision this long after it was published is served it again
// (ServeBehindAgentsLocked), at intervals doubling up to the second constant.
constexpr std::int64_t kServeAgainAfterNs = 1'000'000'000;
constexpr std::int64_t kServeAgainMaxIntervalNs = 16'000'000'000;

inline std::int64_t Ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }
inline double Seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

inline std::string IdList(const std::vector<int>& ids) {
  std::string s;
  for (const int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s;
}

inline json StatusDetail(const std::string& mission_id, MissionStatus st, const std::string& reason, std::int64_t at_ns,
                         double t_s) {
  return {
      {"mission_id", mission_id}, {"status", ToString(st)}, {"reason", reason}, {"at", Iso8601(at_ns)}, {"t_s", t_s}};
}

}  // namespace service_detail

struct MissionService::AgentInfo {
  int id = 0;
  std::optional<dds::AgentHealth> health;
  std::int64_t last_announce_mono = 0;
  std::int64_t last_sample_mono = 0;
  std::int64_t last_seen_real = 0;
  bool gone = false;  ///< announce instance disposed since the last sign of life
  bool watched = false;
  std::optional<core::AgentSample> latest;
  std::int64_t latest_stamp_ns = 0;
  std::uint64_t latest_dds_mission = 0;
  double latest_error_m = 0.0;  ///< |error| of the newest sample (server-measured in a mission)
  double latest_error_t_s = -1e300;
};

struct MissionService::Tracker {
  enum class Phase : std::uint8_t { kDispatched, kRunning, kRecovering };
  MissionRecord rec;
  core::Mission mission;
  dds::MissionMessage msg;
  Phase phase = Phase::kDispatched;
  std::unique_ptr<FormationMetrics> metrics;
  std::unique_ptr<MissionRecorder> recorder;
  std::shared_ptr<TelemetryStream> stream;
  std::map<int, BatchAgent> latest;              ///< per agent, newest processed sample
  std::map<int, core::AgentStatus> last_status;  ///< for status_change events
  std::map<int, double> last_raw_t;              ///< newest received t_s (gap detection)
  std::uint64_t last_batch = 0;
  std::int64_t last_sample_real_ns = 0;
  std::int64_t recover_deadline_real_ns = 0;
  bool got_sample = false;
  std::int64_t revision_published_mono_ns = 0;  ///< when msg.revision was last written
  std::int64_t serve_again_mono_ns = 0;         ///< ServeBehindAgentsLocked: not before then
  std::int64_t serve_again_interval_ns = 0;     ///< and its current interval
  std::vector<ProcessedSample> scratch;
  std::vector<core::SeparationEpisode> episodes;  ///< scratch of PublishSeparation
  AvoidanceWatch avoidance;                       ///< its agents' safety filters (docs/server.md)
  std::vector<AvoidanceEvent> avoidance_events;   ///< scratch of PublishAvoidance

  [[nodiscard]] double MissionTime(std::int64_t real_ns) const {
    return service_detail::Seconds(real_ns - rec.start_ns);
  }
};

}  // namespace swarm::server
