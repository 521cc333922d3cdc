// Fuzzes the flight-log reader (idl/flightlog). Any byte string must read to a clean end,
// end as truncated, or throw FlightLogError; anything else is a finding.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <string>

#include "swarm/flightlog/flightlog.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const int fd = ::memfd_create("fuzz_flightlog", 0);
  if (fd < 0) std::abort();
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) std::abort();
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    swarm::flightlog::Reader reader(path);
    swarm::flightlog::Record rec;
    int n = 0;
    while (reader.Next(rec)) {
      if (++n > 1000000) std::abort();  // a reader must always make progress
    }
  } catch (const swarm::flightlog::FlightLogError&) {
  }
  return 0;
}
