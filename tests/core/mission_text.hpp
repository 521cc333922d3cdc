// Mission texts of a chosen size, shared by the parser's size-limit tests
// (tests/core/test_mission.cpp) and their benchmark (bench/bench_core.cpp).
#pragma once

#include <cstddef>
#include <string>

namespace swarm::core::fixtures {

/// A hover mission with n explicit slots (ids 1..n). More than 1023 followers is refused
/// (too_many_agents) after the whole text is parsed; more than the array limit while parsing.
inline std::string SlotsText(std::size_t n) {
  std::string text = R"({"version":1,"duration_s":10,"trajectory":{"type":"hover"},"formation":{"slots":[)";
  for (std::size_t i = 0; i < n; ++i) {
    text += (i > 0 ? "," : "") + std::string(R"({"id":)") + std::to_string(i + 1) + R"(,"offset_m":[)" +
            std::to_string(i) + ",1]}";
  }
  return text + "]}}";
}

}  // namespace swarm::core::fixtures
