// The clocks of the processes (agent, swarm_ctl, server, tests): CLOCK_MONOTONIC and
// CLOCK_REALTIME in integer nanoseconds. Mission start times and sample stamps travel over
// DDS as CLOCK_REALTIME ns (idl MissionSpec.start_time_ns, AgentState.stamp_ns). Not in core:
// core reads no clock (ARCHITECTURE.md).
#pragma once

#include <time.h>

#include <cstdint>

namespace swarm::dds {

inline std::int64_t ClockNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
/// CLOCK_MONOTONIC in ns.
inline std::int64_t MonoNs() { return ClockNs(CLOCK_MONOTONIC); }
/// CLOCK_REALTIME in ns since the Unix epoch.
inline std::int64_t RealNs() { return ClockNs(CLOCK_REALTIME); }

/// CLOCK_REALTIME and CLOCK_MONOTONIC at (nearly) the same instant: the real clock read between
/// two monotonic reads, the monotonic time their midpoint, the tightest of a few tries. Two
/// reads one after the other can straddle a preemption (milliseconds on a loaded machine, or
/// libfaketime's interposed clock_gettime), which would shift a mission clock set from the
/// pair by as much (docs/agents.md "Clocks").
struct ClockPair {
  std::int64_t mono_ns = 0;
  std::int64_t real_ns = 0;
};
inline ClockPair ReadClockPair() {
  ClockPair best;
  std::int64_t best_gap = INT64_MAX;
  for (int i = 0; i < 8 && best_gap > 20'000; ++i) {
    const std::int64_t m1 = MonoNs();
    const std::int64_t r = RealNs();
    const std::int64_t m2 = MonoNs();
    if (m2 - m1 < best_gap) {
      best_gap = m2 - m1;
      best = {m1 + (m2 - m1) / 2, r};
    }
  }
  return best;
}

}  // namespace swarm::dds
