// The documents embedded at build time: the mission JSON Schema (docs/mission.schema.json)
// and the OpenAPI description of the HTTP API (docs/openapi.json).
#pragma once

#include <string>
#include <string_view>

namespace swarm::server {

/// The text of docs/mission.schema.json as it was when the server was built.
std::string_view MissionSchemaJson();

/// The text of docs/openapi.json as it was when the server was built.
std::string_view OpenApiSourceJson();

/// The OpenAPI 3.1 document GET /api/v1/openapi.json serves: docs/openapi.json with its
/// reference to the mission schema (components/schemas/Mission: {"$ref": "mission.schema.json"})
/// replaced by that schema, so that the served document stands alone. Throws
/// std::runtime_error naming what is wrong if either embedded document is not as expected.
const std::string& OpenApiJson();

}  // namespace swarm::server
