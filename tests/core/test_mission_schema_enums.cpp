// docs/mission.schema.json's enums against core's name tables (the enum headers): the same
// values, and the schema's default is the name of the C++ default. The web UI's lists are
// held to the schema in turn (web/tests/unit/schema.test.ts).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "mission_files.hpp"
#include "swarm/core/controller.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/core/trajectory.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;

template <typename E, std::size_t N>
void ExpectSameEnum(const json& prop, const EnumName<E> (&table)[N], E cpp_default, const std::string& where) {
  ASSERT_TRUE(prop.contains("enum")) << where;
  std::set<std::string> schema_names, cpp_names;
  for (const auto& v : prop.at("enum")) schema_names.insert(v.get<std::string>());
  for (const auto& e : table) cpp_names.insert(std::string(e.name));
  EXPECT_EQ(schema_names, cpp_names) << where;
  if (prop.contains("default")) {
    EXPECT_EQ(prop.at("default").get<std::string>(), NameOf(table, cpp_default)) << where;
  }
}

TEST(MissionSchemaEnums, AreTheNameTablesOfCore) {
  const json s = test_files::Schema();
  const json& d = s.at("$defs");
  const Mission m{};
  ExpectSameEnum(d.at("controller").at("properties").at("type"), kControllerTypeNames, m.controller.type,
                 "controller.type");
  ExpectSameEnum(d.at("controller").at("properties").at("switching"), kSwitchingNames, m.controller.switching,
                 "controller.switching");
  ExpectSameEnum(d.at("controller").at("properties").at("gains"), kGainSetNames, m.controller.gains,
                 "controller.gains");
  ExpectSameEnum(d.at("wind").at("properties").at("model"), kWindModeNames, m.wind.mode, "wind.model");
  ExpectSameEnum(s.at("properties").at("on_leader_loss"), kLeaderLossPolicyNames, m.on_leader_loss, "on_leader_loss");
  ExpectSameEnum(d.at("event").at("properties").at("assign"), kFormationAssignNames, FormationEvent{}.assign,
                 "event.assign");
  ExpectSameEnum(d.at("trajectory").at("properties").at("type"), kTrajectoryTypeNames, TrajectoryType::kSpiral,
                 "trajectory.type");
  // law and frame: in the explicit-slots formation and in every preset.
  int formations = 0;
  for (const auto& [name, def] : d.items()) {
    if (name.rfind("formation_", 0) != 0 || !def.contains("properties") || !def.at("properties").contains("law"))
      continue;
    ++formations;
    ExpectSameEnum(def.at("properties").at("law"), kFormationLawNames, m.formation_law, name + ".law");
    ExpectSameEnum(def.at("properties").at("frame"), kFormationFrameNames, m.formation_frame, name + ".frame");
  }
  EXPECT_EQ(formations, 7);  // formation_slots and the six presets
}

}  // namespace
}  // namespace swarm::core
