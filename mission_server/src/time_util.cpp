#include "swarm/server/time_util.hpp"

#include <time.h>

#include <array>
#include <cstdio>

namespace swarm::server {

std::string Iso8601(std::int64_t real_ns) {
  if (real_ns <= 0) return "";
  const auto secs = static_cast<time_t>(real_ns / 1'000'000'000);
  const auto ms = static_cast<int>((real_ns / 1'000'000) % 1000);
  tm utc{};
  gmtime_r(&secs, &utc);
  std::array<char, 96> buf{};
  std::snprintf(buf.data(), buf.size(), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900, utc.tm_mon + 1,
                utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, ms);
  return buf.data();
}

}  // namespace swarm::server
