// Replays a flight log as the same SSE events a live mission streams: batch k (id k) holds
// every agent's latest sample at mission time <= k * period_s, so a client that saw batch
// k live resumes the replay after it with Last-Event-ID: k. The log's mission status events
// become `event: status`, its separation events `event: separation`. Records are reordered
// within a short window (the server writes a follower's sample once its leader's next one
// arrived).
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "swarm/flightlog/flightlog.hpp"
#include "swarm/server/telemetry_hub.hpp"
#include "swarm/server/telemetry_json.hpp"

namespace swarm::server {

struct ReplayOptions {
  double period_s = 0.04;      ///< batch period in mission time (1 / batch rate)
  std::uint64_t after_id = 0;  ///< skip batches up to this id (Last-Event-ID)
  std::string mission_id;      ///< written into every batch
  double stale_s = 0.5;        ///< an agent without a sample for this long is shown "lost"
};

class LogReplayer {
 public:
  /// Opens the log and reads its header; throws flightlog::FlightLogError.
  LogReplayer(const std::filesystem::path& log, ReplayOptions options);
  /// The next event and the mission time it belongs to (for pacing); false at the end.
  /// Throws flightlog::FlightLogError for a corrupt log (a truncated end just ends it).
  bool Next(SseEvent& out, double& t_s);
  [[nodiscard]] const flightlog::Header& header() const { return header_; }
  [[nodiscard]] bool truncated() const { return reader_.truncated(); }

 private:
  void Fill();
  void BuildNext();

  ReplayOptions opt_;
  flightlog::Reader reader_;
  flightlog::Header header_;
  bool eof_ = false;
  double max_t_read_ = -1e300;
  std::multimap<double, flightlog::Record> pending_;
  std::map<int, BatchAgent> latest_;
  std::uint64_t k_ = 0;  ///< last batch built
  std::deque<std::pair<SseEvent, double>> out_;
};

}  // namespace swarm::server
