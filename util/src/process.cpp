// What a process measures of itself (process.hpp).
#include "swarm/util/process.hpp"

#include <time.h>

namespace swarm::util {

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

}  // namespace swarm::util
