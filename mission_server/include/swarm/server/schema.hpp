// The mission JSON Schema (docs/mission.schema.json), embedded at build time.
#pragma once

#include <string_view>

namespace swarm::server {

/// The text of docs/mission.schema.json as it was when the server was built.
std::string_view MissionSchemaJson();

}  // namespace swarm::server
