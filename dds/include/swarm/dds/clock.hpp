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

}  // namespace swarm::dds
