// Fuzzes the mission parser and validator (core/src/mission_*.cpp). Any input must either
// parse into a mission whose effective JSON parses back to the same mission, or be rejected
// with a MissionError; anything else (another exception, a crash, ASan/UBSan report) is a
// finding.
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "swarm/core/mission.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const swarm::core::Mission m = swarm::core::ParseMissionText(text);
    const swarm::core::Mission again = swarm::core::ParseMission(swarm::core::ToJson(m));
    if (!(m == again)) std::abort();  // the effective mission must round-trip exactly
  } catch (const swarm::core::MissionError& e) {
    if (e.rule().empty()) std::abort();  // every rejection names its rule
  }
  return 0;
}
