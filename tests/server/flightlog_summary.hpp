// Summary of a flight log as the crash tests need it (tests/server/test_recovery.cpp,
// tests/faults/test_kill_matrix.cpp): state records (count, time span, per agent), event
// kinds in order, and whether the reader stopped at a torn tail.
#pragma once

#include <algorithm>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "swarm/flightlog/flightlog.hpp"

namespace swarm::servertest {

struct FlightLogSummary {
  std::size_t states = 0;
  double t_min = 1e300, t_max = -1e300;
  bool truncated = false;
  std::vector<double> times;             ///< mission time of every state record, in file order
  std::map<int, std::size_t> per_agent;  ///< state records per agent id
  std::vector<std::string> events;       ///< event kinds, in file order
};

inline FlightLogSummary SummarizeFlightLog(const std::string& path) {
  FlightLogSummary s;
  flightlog::Reader r(path);
  r.ReadHeader();
  flightlog::Record rec;
  while (r.Next(rec)) {
    if (rec.kind == flightlog::Record::Kind::kState) {
      const double t = rec.state.sample.t_s;
      ++s.states;
      ++s.per_agent[rec.state.sample.agent_id];
      s.t_min = std::min(s.t_min, t);
      s.t_max = std::max(s.t_max, t);
      s.times.push_back(t);
    } else {
      s.events.push_back(rec.event.kind);
    }
  }
  s.truncated = r.truncated();
  return s;
}

}  // namespace swarm::servertest
