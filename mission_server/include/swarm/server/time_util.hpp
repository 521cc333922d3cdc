// Clocks and timestamp formatting of the mission server. Mission start times travel over DDS
// as CLOCK_REALTIME nanoseconds (idl MissionSpec.start_time_ns), so the server keeps its
// mission bookkeeping on the same clock.
#pragma once

#include <cstdint>
#include <string>

#include "swarm/dds/clock.hpp"

namespace swarm::server {

using dds::MonoNs;  // swarm/dds/clock.hpp
using dds::RealNs;
/// "2024-05-01T12:00:00.123Z" (UTC, milliseconds); "" for 0.
std::string Iso8601(std::int64_t real_ns);

}  // namespace swarm::server
