// Fuzzes the MCAP export (idl/flightlog: mcap_export.hpp, mcap_writer.hpp) with fuzzed flight
// logs. Any byte string must convert (to its end or its truncation) or throw FlightLogError;
// what is written must be a whole MCAP file: the magic at both ends, and records that walk
// exactly from the header to the footer. Anything else is a finding.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/mcap_export.hpp"

namespace {

std::uint64_t U64At(const std::string& b, std::size_t at) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 8; ++i) v |= std::uint64_t{static_cast<unsigned char>(b[at + i])} << (8 * i);
  return v;
}

/// The records between the magics: each opcode and length, ending exactly at the footer.
void CheckWholeFile(const std::string& f) {
  const std::string_view magic = swarm::flightlog::mcap::kMagic;
  if (f.size() < 2 * magic.size() || f.compare(0, magic.size(), magic) != 0 ||
      f.compare(f.size() - magic.size(), magic.size(), magic) != 0) {
    std::abort();
  }
  std::size_t at = magic.size();
  int last = 0;
  while (at < f.size() - magic.size()) {
    if (f.size() - magic.size() - at < 9) std::abort();
    last = static_cast<unsigned char>(f[at]);
    const std::uint64_t n = U64At(f, at + 1);
    if (n > f.size() - magic.size() - at - 9) std::abort();
    at += 9 + n;
  }
  if (last != 0x02) std::abort();  // the footer
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const int fd = ::memfd_create("fuzz_mcap", 0);
  if (fd < 0) std::abort();
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) std::abort();
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  std::ostringstream out;
  try {
    swarm::flightlog::WriteMcap(path, out);
  } catch (const swarm::flightlog::FlightLogError&) {
    return 0;
  }
  CheckWholeFile(out.str());
  return 0;
}
