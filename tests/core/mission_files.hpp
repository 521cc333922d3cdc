// The repository's own files for the mission tests: a file by its path under the source tree,
// a mission of missions/, and the mission JSON Schema (docs/mission.schema.json).
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

#include "swarm/core/mission.hpp"

namespace swarm::core::test_files {

inline std::string ReadFile(const std::string& relative) {
  const std::string path = std::string(SWARM_SOURCE_DIR) + "/" + relative;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline Mission LoadMission(const std::string& file) { return ParseMissionText(ReadFile("missions/" + file)); }

inline nlohmann::json Schema() { return nlohmann::json::parse(ReadFile("docs/mission.schema.json")); }

}  // namespace swarm::core::test_files
