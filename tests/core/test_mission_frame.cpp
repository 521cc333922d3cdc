// The mission key formation.frame (MATH.md §7 "The formation frame"): parsing, defaults, the
// effective JSON round trip, rejection of bad values (parser and schema alike).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

#include "mini_schema.hpp"
#include "mission_files.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;

using test_files::Schema;

json WithSlots(const json& frame) {
  json f = {{"slots", {{{"id", 1}, {"offset_m", {-2, 0}}}}}};
  if (!frame.is_null()) f["frame"] = frame;
  return {{"version", 1}, {"duration_s", 5}, {"trajectory", {{"type", "spiral"}}}, {"formation", f}};
}

json WithPreset(const char* preset, const json& frame) {
  json d = WithSlots(frame);
  d["formation"].erase("slots");
  d["formation"]["preset"] = preset;
  d["formation"]["count"] = 3;
  return d;
}

TEST(MissionFrame, DefaultsToTheLeadersFrame) {
  EXPECT_EQ(ParseMission(WithSlots(nullptr)).formation_frame, FormationFrame::kLeader);
  EXPECT_EQ(ToString(FormationFrame::kLeader), "leader");
  EXPECT_EQ(ToString(FormationFrame::kReference), "reference");
  EXPECT_EQ(ToString(FormationFrame::kWorld), "world");
}

TEST(MissionFrame, EveryValueParsesWithSlotsAndEveryPreset) {
  const test::MiniSchema schema(Schema());
  for (const auto& [name, frame] :
       {std::pair{"leader", FormationFrame::kLeader}, std::pair{"reference", FormationFrame::kReference},
        std::pair{"world", FormationFrame::kWorld}}) {
    SCOPED_TRACE(name);
    EXPECT_EQ(ParseMission(WithSlots(name)).formation_frame, frame);
    EXPECT_EQ(schema.Validate(WithSlots(name)), "");
    for (const char* preset : {"triangle", "line", "v", "ring", "grid", "rings"}) {
      SCOPED_TRACE(preset);
      EXPECT_EQ(ParseMission(WithPreset(preset, name)).formation_frame, frame);
      EXPECT_EQ(schema.Validate(WithPreset(preset, name)), "");
    }
  }
}

TEST(MissionFrame, RoundTripsThroughTheEffectiveJson) {
  for (const char* name : {"leader", "reference", "world"}) {
    SCOPED_TRACE(name);
    const Mission m = ParseMission(WithPreset("v", name));
    const json j = ToJson(m);
    EXPECT_EQ(j.at("formation").at("frame"), name);
    const Mission back = ParseMissionText(j.dump());
    EXPECT_TRUE(back == m);
    EXPECT_EQ(ToJson(back), j);
  }
  // Equality sees the frame.
  EXPECT_FALSE(ParseMission(WithSlots("world")) == ParseMission(WithSlots("reference")));
}

TEST(MissionFrame, BadValuesNameThePathAndTheAllowedValues) {
  const test::MiniSchema schema(Schema());
  for (const json& bad : {json("body"), json("Leader"), json(1), json::array({"world"})}) {
    SCOPED_TRACE(bad.dump());
    for (const json& doc : {WithSlots(bad), WithPreset("line", bad)}) {
      try {
        (void)ParseMission(doc);
        ADD_FAILURE() << "accepted";
      } catch (const MissionError& e) {
        EXPECT_EQ(e.path(), "/formation/frame");
        EXPECT_EQ(e.rule(), bad.is_string() ? "unknown_value" : "wrong_type");
        const std::string what = e.what();
        EXPECT_NE(what.find("/formation/frame"), std::string::npos) << what;
        for (const char* allowed : {"\"leader\"", "\"reference\"", "\"world\""}) {
          EXPECT_NE(what.find(allowed), std::string::npos) << what;
        }
      }
      EXPECT_THROW((void)ParseMissionText(doc.dump()), MissionError);
      EXPECT_NE(schema.Validate(doc), "") << "the schema accepts it";
    }
  }
}

}  // namespace
}  // namespace swarm::core
