// Mission keys "events" and "safety" (docs/missions.md "Events", "Safety"): assignment, the
// default transition, the transition_conflict rule, the errors for bad events, the serializer's
// round trip and the schema.
#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "mini_schema.hpp"
#include "mission_files.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;
using test::MiniSchema;
using test_files::LoadMission;
using test_files::Schema;

// Two followers at (-2, 1) and (2, 1) on a hover; one event.
json Base() {
  return json::parse(R"({
    "version": 1, "name": "events", "duration_s": 30,
    "trajectory": {"type": "hover", "center_m": [0, 0, 1]},
    "formation": {"slots": [{"id": 1, "offset_m": [-2, 1]}, {"id": 2, "offset_m": [2, 1]}]},
    "events": [{"at_s": 10, "formation": {"slots": [{"id": 1, "offset_m": [-2, -1]}, {"id": 2, "offset_m": [2, -1]}]},
                "transition_s": 4}]})");
}

struct Error {
  std::string rule, path, message;
};

Error ErrorOf(const std::function<void(json&)>& mutate) {
  json d = Base();
  mutate(d);
  try {
    (void)ParseMission(d);
  } catch (const MissionError& e) {
    return {e.rule(), e.path(), e.what()};
  }
  return {"accepted", "", ""};
}

TEST(MissionEvents, BaseIsValidAndSchemaValid) {
  const Mission m = ParseMission(Base());
  ASSERT_EQ(m.events.size(), 1u);
  EXPECT_EQ(m.events[0].assign, FormationAssign::kOptimal);
  EXPECT_EQ(m.events[0].transition_s, 4.0);
  EXPECT_EQ(m.safety.min_separation_m, 0.5);
  EXPECT_EQ(MiniSchema(Schema()).Validate(Base()), "");
}

TEST(MissionEvents, TheShippedMissionAssignsTheRingOptimally) {
  const Mission m = LoadMission("formation_change.json");
  ASSERT_EQ(m.events.size(), 1u);
  const FormationEvent& e = m.events[0];
  EXPECT_EQ(e.at_s, 15.0);
  EXPECT_EQ(e.transition_s, 5.0);
  // Brute force over the 24 assignments of the line's followers 1..4 to the ring's 4 slots.
  std::vector<int> ids = {1, 2, 3, 4};
  auto cost = [&](const std::vector<int>& order) {
    double c = 0.0;
    for (std::size_t j = 0; j < 4; ++j) c += (e.slots[j].offset_m - m.SlotOf(order[j])->offset_m).squaredNorm();
    return c;
  };
  std::vector<int> got;
  for (const SlotSpec& s : e.slots) got.push_back(s.id);
  double best = 1e300;
  do {
    best = std::min(best, cost(ids));
  } while (std::next_permutation(ids.begin(), ids.end()));
  EXPECT_NEAR(cost(got), best, 1e-5);
  EXPECT_EQ(MiniSchema(Schema()).Validate(json::parse(test_files::ReadFile("missions/formation_change.json"))), "");
}

TEST(MissionEvents, TransitionDefaultsToTheShortestWithinAuthority) {
  json d = Base();
  d["events"][0].erase("transition_s");
  const Mission m = ParseMission(d);
  // Each follower travels 2 m: max(1.875 * 2 / 2, sqrt(5.774 * 2 / 1)) = 3.40 s.
  EXPECT_NEAR(m.events[0].transition_s, std::sqrt(kMinJerkPeakAccel * 2.0), 1e-12);
}

TEST(MissionEvents, SwapWithIdsIsATransitionConflict) {
  const Error e = ErrorOf([](json& d) {
    d["events"][0]["formation"]["slots"] =
        json::parse(R"([{"id": 1, "offset_m": [2, 1]}, {"id": 2, "offset_m": [-2, 1]}])");
    d["events"][0]["assign"] = "ids";
  });
  EXPECT_EQ(e.rule, "transition_conflict") << e.message;
  EXPECT_EQ(e.path, "/events/0");
  EXPECT_NE(e.message.find("agents 1 and 2"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("t = 12 s"), std::string::npos) << e.message;  // mid-transition
  EXPECT_NE(e.message.find("/events/0"), std::string::npos) << e.message;
  // The same swap with the default "optimal" keeps each follower in place.
  EXPECT_EQ(ErrorOf([](json& d) {
              d["events"][0]["formation"]["slots"] =
                  json::parse(R"([{"id": 1, "offset_m": [2, 1]}, {"id": 2, "offset_m": [-2, 1]}])");
            }).rule,
            "accepted");
}

TEST(MissionEvents, TheLeaderCountsForTheTransitionCheck) {
  // Follower 1 passes the leader at 1 m (mid-transition, t = 12 s); follower 2 stays.
  auto pass = [](json& d) {
    d["formation"]["slots"] = json::parse(R"([{"id": 1, "offset_m": [-1, 3]}, {"id": 2, "offset_m": [4, 0]}])");
    d["events"][0]["formation"]["slots"] =
        json::parse(R"([{"id": 1, "offset_m": [-1, -3]}, {"id": 2, "offset_m": [4, 0]}])");
  };
  EXPECT_EQ(ErrorOf(pass).rule, "accepted");
  const Error e = ErrorOf([&](json& d) {
    pass(d);
    d["safety"] = {{"min_separation_m", 1.2}};
  });
  EXPECT_EQ(e.rule, "transition_conflict") << e.message;
  EXPECT_NE(e.message.find("agents 0 and 1"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("within 1 m"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("t = 12 s"), std::string::npos) << e.message;
}

struct Bad {
  const char* name;
  std::function<void(json&)> mutate;
  const char* rule;
  const char* path;
};

TEST(MissionEvents, BadEventsAreRejectedWithRuleAndPath) {
  const Bad cases[] = {
      {"unknown key", [](json& d) { d["events"][0]["when"] = 3; }, "unknown_key", "/events/0/when"},
      {"unknown formation key", [](json& d) { d["events"][0]["formation"]["colour"] = 1; }, "unknown_key",
       "/events/0/formation/colour"},
      {"law per event", [](json& d) { d["events"][0]["formation"]["law"] = "slot"; }, "unknown_key",
       "/events/0/formation/law"},
      {"not an array", [](json& d) { d["events"] = json::object(); }, "wrong_type", "/events"},
      {"missing at_s", [](json& d) { d["events"][0].erase("at_s"); }, "missing", "/events/0/at_s"},
      {"missing formation", [](json& d) { d["events"][0].erase("formation"); }, "missing", "/events/0/formation"},
      {"at_s negative", [](json& d) { d["events"][0]["at_s"] = -1; }, "out_of_range", "/events/0/at_s"},
      {"at_s at the end", [](json& d) { d["events"][0]["at_s"] = 30; }, "out_of_range", "/events/0/at_s"},
      {"transition past the end", [](json& d) { d["events"][0]["at_s"] = 28; }, "out_of_range",
       "/events/0/transition_s"},
      {"default transition past the end",
       [](json& d) {
         d["events"][0]["at_s"] = 28;
         d["events"][0].erase("transition_s");
       },
       "out_of_range", "/events/0"},
      {"out of order",
       [](json& d) {
         json back = d["events"][0];
         back["at_s"] = 5;
         back["formation"]["slots"][0]["offset_m"] = {-2, 1};
         back["formation"]["slots"][1]["offset_m"] = {2, 1};
         d["events"].push_back(back);
       },
       "out_of_range", "/events/1/at_s"},
      {"overlapping transitions",
       [](json& d) {
         json next = d["events"][0];
         next["at_s"] = 12;  // the first one ends at 14 s
         d["events"].push_back(next);
       },
       "out_of_range", "/events/1/at_s"},
      {"bad assign", [](json& d) { d["events"][0]["assign"] = "nearest"; }, "unknown_value", "/events/0/assign"},
      {"assign not a string", [](json& d) { d["events"][0]["assign"] = 1; }, "wrong_type", "/events/0/assign"},
      {"negative transition", [](json& d) { d["events"][0]["transition_s"] = -1; }, "out_of_range",
       "/events/0/transition_s"},
      {"one slot short", [](json& d) { d["events"][0]["formation"]["slots"].erase(1); }, "followers_mismatch",
       "/events/0/formation"},
      {"a stranger with ids",
       [](json& d) {
         d["events"][0]["assign"] = "ids";
         d["events"][0]["formation"]["slots"][1]["id"] = 7;
       },
       "followers_mismatch", "/events/0/formation"},
      {"new slots too close",
       [](json& d) {
         d["events"][0]["formation"]["slots"][1]["offset_m"] = {-2, -0.7};
       },
       "slots_too_close", "/events/0/formation"},
      {"preset count differs",
       [](json& d) {
         d["events"][0]["formation"] = {{"preset", "ring"}, {"spacing_m", 3}, {"count", 3}};
       },
       "followers_mismatch", "/events/0/formation"},
      {"safety unknown key",
       [](json& d) {
         d["safety"] = {{"min_distance_m", 1}};
       },
       "unknown_key", "/safety/min_distance_m"},
      {"safety zero",
       [](json& d) {
         d["safety"] = {{"min_separation_m", 0}};
       },
       "out_of_range", "/safety/min_separation_m"},
  };
  for (const Bad& c : cases) {
    const Error e = ErrorOf(c.mutate);
    EXPECT_EQ(e.rule, c.rule) << c.name << ": " << e.message;
    EXPECT_EQ(e.path, c.path) << c.name << ": " << e.message;
  }
}

TEST(MissionEvents, SafetyIsTheSlotAndStartCheck) {
  // Slots 0.4 m apart: rejected at the default 0.5 m, accepted with 0.3 m.
  auto close = [](json& d) {
    d.erase("events");
    d["formation"]["slots"][1]["offset_m"] = {-2, 1.4};
    d["formation"]["slots"][1]["start_m"] = {5, 5, 0};
  };
  EXPECT_EQ(ErrorOf(close).rule, "slots_too_close");
  EXPECT_EQ(ErrorOf([&](json& d) {
              close(d);
              d["safety"] = {{"min_separation_m", 0.3}};
            }).rule,
            "accepted");
}

TEST(MissionEvents, EffectiveMissionRoundTripsEventsAndSafety) {
  for (const Mission& m : {ParseMission(Base()), LoadMission("formation_change.json")}) {
    const json j = ToJson(m);
    ASSERT_TRUE(j.contains("events"));
    EXPECT_EQ(j.at("safety").at("min_separation_m"), m.safety.min_separation_m);
    const Mission back = ParseMission(j);
    EXPECT_TRUE(back == m);
    EXPECT_EQ(ToJson(back), j);
    EXPECT_EQ(MiniSchema(Schema()).Validate(j), "");
  }
  Mission other = ParseMission(Base());
  other.events[0].slots[0].id = 2;
  other.events[0].slots[1].id = 1;
  EXPECT_FALSE(other == ParseMission(Base()));
}

}  // namespace
}  // namespace swarm::core
