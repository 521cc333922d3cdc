// The served OpenAPI document: docs/openapi.json with the mission JSON Schema inlined.
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "swarm/server/schema.hpp"

namespace swarm::server {

namespace {

constexpr std::string_view kMissionRef = "mission.schema.json";

std::string BuildOpenApi() {
  using nlohmann::json;
  json doc;
  json mission;
  try {
    doc = json::parse(OpenApiSourceJson());
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("the embedded docs/openapi.json is not JSON: ") + e.what());
  }
  try {
    mission = json::parse(MissionSchemaJson());
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("the embedded docs/mission.schema.json is not JSON: ") + e.what());
  }
  const json::json_pointer where("/components/schemas/Mission");
  if (!doc.contains(where) || doc.at(where) != json{{"$ref", kMissionRef}}) {
    throw std::runtime_error("docs/openapi.json: components/schemas/Mission must be {\"$ref\": \"" +
                             std::string(kMissionRef) + "\"}");
  }
  doc[where] = mission;
  return doc.dump(2) + "\n";
}

}  // namespace

const std::string& OpenApiJson() {
  static const std::string kDoc = BuildOpenApi();
  return kDoc;
}

}  // namespace swarm::server
