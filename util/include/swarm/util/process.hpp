// What a process measures of itself.
#pragma once

namespace swarm::util {

/// CPU time of this process, user and system, all threads, in seconds
/// (CLOCK_PROCESS_CPUTIME_ID).
double ProcessCpuSeconds();

}  // namespace swarm::util
