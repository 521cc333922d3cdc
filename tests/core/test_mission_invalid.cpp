// Invalid mission documents: a table of one-change mutations of a valid base, each rejected by
// the parser (and, where it can tell, by docs/mission.schema.json) with its rule and JSON path.
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "mini_schema.hpp"
#include "mission_files.hpp"
#include "mission_text.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;
using test::MiniSchema;
using test_files::Schema;

// ---- invalid documents
// ----------------------------------------------------------------------------

json Base() {
  return json::parse(R"({
    "version": 1, "name": "base", "duration_s": 30, "steady_from_s": 15,
    "leader": {"id": 0, "start_m": [0, 0, 0]},
    "trajectory": {"type": "spiral", "center_m": [0, 0, 0], "radius_m": 3,
                   "angular_rate_rad_s": 1, "climb_rate_m_s": 0.25},
    "formation": {"law": "ismc", "gains": {"k_f_1_s": 1},
                  "slots": [{"id": 1, "distance_m": 2, "angle_rad": 1.0471975511965976},
                            {"id": 2, "offset_m": [-1, 1.7]}]},
    "controller": {"type": "ntstsmc", "switching": "sat", "gains": "tuned", "gain_scale": 1},
    "wind": {"model": "drag", "gusts": {"stddev_m_s": 0.3, "tau_s": 2, "seed": 7}},
    "uncertainty": {"mass_fraction": 0.1, "inertia_fraction": 0.1, "seed": 3},
    "on_leader_loss": "hover"})");
}

// Base() as text with one literal replaced (for what a json value cannot hold).
std::string BaseTextWith(const std::string& from, const std::string& to) {
  std::string t = Base().dump();
  const auto at = t.find(from);
  if (at == std::string::npos) throw std::runtime_error("no " + from + " in base text");
  return t.replace(at, from.size(), to);
}

json& Slots(json& d) { return d["formation"]["slots"]; }

json Waypoints(std::initializer_list<double> times) {
  json w = json::array();
  double x = 0;
  for (double t : times) w.push_back({{"t_s", t}, {"p_m", {x++, 0, 1}}});
  return json{{"type", "waypoints"}, {"waypoints", w}};
}

enum class SchemaToo : std::uint8_t { kRejects, kCannotTell };

struct Invalid {
  std::string name;
  std::function<void(json&)> mutate;  // applied to Base(); or
  std::function<std::string()> text;  // the text to parse
  std::string rule;
  std::string path;
  SchemaToo schema = SchemaToo::kRejects;  // does docs/mission.schema.json reject it as well?
  bool also_as_text = true;                // ParseMissionText(doc.dump()) gives the same error
};

void PrintTo(const Invalid& c, std::ostream* os) { *os << c.name; }

Invalid J(std::string name, std::function<void(json&)> f, std::string rule, std::string path,
          SchemaToo schema = SchemaToo::kRejects, bool as_text = true) {
  return {std::move(name), std::move(f), nullptr, std::move(rule), std::move(path), schema, as_text};
}
Invalid T(std::string name, std::function<std::string()> f, std::string rule, std::string path,
          SchemaToo schema = SchemaToo::kCannotTell) {
  return {std::move(name), nullptr, std::move(f), std::move(rule), std::move(path), schema, false};
}

constexpr SchemaToo kCannot = SchemaToo::kCannotTell;
const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<Invalid> kInvalid = {
    // unknown keys, at several levels; the message lists the allowed keys
    J(
        "UnknownTopLevelKey", [](json& d) { d["colour"] = "red"; }, "unknown_key", "/colour"),
    J(
        "UnknownNestedKey", [](json& d) { d["wind"]["gusts"]["speed"] = 1; }, "unknown_key", "/wind/gusts/speed"),
    J(
        "UnknownSlotKey", [](json& d) { Slots(d)[0]["yaw_rad"] = 0; }, "unknown_key", "/formation/slots/0/yaw_rad"),
    J(
        "KeyOfAnotherTrajectoryType",
        [](json& d) {
          d["trajectory"] = {{"type", "circle"}, {"climb_rate_m_s", 1}};
        },
        "unknown_key", "/trajectory/climb_rate_m_s"),
    J(
        "AngleForTrianglePreset",
        [](json& d) {
          d["formation"] = {{"preset", "triangle"}, {"count", 2}, {"angle_rad", 1}};
        },
        "unknown_key", "/formation/angle_rad"),
    J(
        "KeyWithSlashIsEscaped", [](json& d) { d["leader"]["a/b"] = 1; }, "unknown_key", "/leader/a~1b"),
    // types
    J(
        "StringForNumber", [](json& d) { d["duration_s"] = "30"; }, "wrong_type", "/duration_s"),
    J(
        "BooleanForNumber", [](json& d) { d["controller"]["gain_scale"] = true; }, "wrong_type",
        "/controller/gain_scale"),
    J(
        "ArrayForObject", [](json& d) { d["leader"] = json::array(); }, "wrong_type", "/leader"),
    J(
        "NumberForEnum", [](json& d) { d["on_leader_loss"] = 1; }, "wrong_type", "/on_leader_loss"),
    J(
        "DocumentIsAnArray", [](json& d) { d = json::array({1}); }, "wrong_type", ""),
    J(
        "NonIntegerId", [](json& d) { Slots(d)[0]["id"] = 1.5; }, "wrong_type", "/formation/slots/0/id"),
    J(
        "StringId", [](json& d) { d["leader"]["id"] = "0"; }, "wrong_type", "/leader/id"),
    J(
        "OffsetOfWrongLength",
        [](json& d) {
          Slots(d)[1]["offset_m"] = {1, 2, 3, 4};
        },
        "wrong_type", "/formation/slots/1/offset_m"),
    J(
        "Vec3OfWrongLength",
        [](json& d) {
          d["leader"]["start_m"] = {0, 0};
        },
        "wrong_type", "/leader/start_m"),
    J(
        "SeedNotInteger", [](json& d) { d["uncertainty"]["seed"] = 3.5; }, "wrong_type", "/uncertainty/seed"),
    // not finite: from text (1e999 overflows to inf) and from json values
    T(
        "InfViaText1e999", [] { return BaseTextWith("\"radius_m\":3", "\"radius_m\":1e999"); }, "not_finite",
        "/trajectory/radius_m"),
    T(
        "NegativeInfInArrayViaText", [] { return BaseTextWith("\"start_m\":[0,0,0]", "\"start_m\":[0,-1e999,0]"); },
        "not_finite", "/leader/start_m/1"),
    J(
        "NaNValue", [](json& d) { d["wind"]["amplitude_m_s"] = kNaN; }, "not_finite", "/wind/amplitude_m_s", kCannot,
        false),
    J(
        "InfInArray", [](json& d) { d["trajectory"]["center_m"][2] = -kInf; }, "not_finite", "/trajectory/center_m/2",
        kCannot, false),
    // ranges
    J(
        "NegativeDuration", [](json& d) { d["duration_s"] = -5; }, "out_of_range", "/duration_s"),
    J(
        "ZeroDuration", [](json& d) { d["duration_s"] = 0; }, "out_of_range", "/duration_s"),
    J(
        "DurationOverAnHour", [](json& d) { d["duration_s"] = 3601; }, "out_of_range", "/duration_s"),
    J(
        "SteadyWindowStartsAtTheEnd", [](json& d) { d["steady_from_s"] = 30; }, "out_of_range", "/steady_from_s",
        kCannot),
    J(
        "GainScaleZero", [](json& d) { d["controller"]["gain_scale"] = 0; }, "out_of_range", "/controller/gain_scale"),
    J(
        "GainScaleOverTen", [](json& d) { d["controller"]["gain_scale"] = 10.5; }, "out_of_range",
        "/controller/gain_scale"),
    J(
        "MassFraction09", [](json& d) { d["uncertainty"]["mass_fraction"] = 0.9; }, "out_of_range",
        "/uncertainty/mass_fraction"),
    J(
        "InertiaFractionNegative", [](json& d) { d["uncertainty"]["inertia_fraction"] = -0.1; }, "out_of_range",
        "/uncertainty/inertia_fraction"),
    J(
        "NegativeRadius", [](json& d) { d["trajectory"]["radius_m"] = -1; }, "out_of_range", "/trajectory/radius_m"),
    J(
        "GustTauZero", [](json& d) { d["wind"]["gusts"]["tau_s"] = 0; }, "out_of_range", "/wind/gusts/tau_s"),
    J(
        "FilterTauNegative", [](json& d) { d["formation"]["gains"]["leader_filter_tau_s"] = -1; }, "out_of_range",
        "/formation/gains/leader_filter_tau_s"),
    J(
        "DistanceZero", [](json& d) { Slots(d)[0]["distance_m"] = 0; }, "out_of_range",
        "/formation/slots/0/distance_m"),
    J(
        "AngleInDegrees", [](json& d) { Slots(d)[0]["angle_rad"] = 60; }, "out_of_range",
        "/formation/slots/0/angle_rad"),
    J(
        "Coordinates1e9",
        [](json& d) {
          d["leader"]["start_m"] = {1e9, 0, 0};
        },
        "out_of_range", "/leader/start_m/0"),
    J(
        "PathLeavesTheWorld",
        [](json& d) {
          d["duration_s"] = 3600;
          d["trajectory"] = {{"type", "line"}, {"velocity_m_s", {10, 0, 0}}};
        },
        "out_of_range", "/trajectory", kCannot),
    J(
        "LeaderIdTooLarge", [](json& d) { d["leader"]["id"] = 70000; }, "out_of_range", "/leader/id"),
    J(
        "NegativeSeed", [](json& d) { d["wind"]["gusts"]["seed"] = -1; }, "out_of_range", "/wind/gusts/seed"),
    J(
        "WaypointTimesNotIncreasing",
        [](json& d) {
          d["trajectory"] = Waypoints({0, 5, 5, 9});
        },
        "out_of_range", "/trajectory/waypoints/2/t_s", kCannot),
    J(
        "WaypointTimesDecreasing",
        [](json& d) {
          d["trajectory"] = Waypoints({0, 5, 4});
        },
        "out_of_range", "/trajectory/waypoints/2/t_s", kCannot),
    J(
        "SingleWaypoint", [](json& d) { d["trajectory"] = Waypoints({0}); }, "out_of_range", "/trajectory/waypoints"),
    J(
        "EmptyName", [](json& d) { d["name"] = ""; }, "out_of_range", "/name"),
    J(
        "NameWithPathCharacters", [](json& d) { d["name"] = "../etc"; }, "invalid_characters", "/name"),
    // enums
    J(
        "UnknownController", [](json& d) { d["controller"]["type"] = "pid"; }, "unknown_value", "/controller/type"),
    J(
        "UnknownSwitching", [](json& d) { d["controller"]["switching"] = "sigmoid"; }, "unknown_value",
        "/controller/switching"),
    J(
        "UnknownGainSet", [](json& d) { d["controller"]["gains"] = "best"; }, "unknown_value", "/controller/gains"),
    J(
        "UnknownTrajectory", [](json& d) { d["trajectory"]["type"] = "helix"; }, "unknown_value", "/trajectory/type"),
    J(
        "UnknownWindModel", [](json& d) { d["wind"]["model"] = "dryden"; }, "unknown_value", "/wind/model"),
    J(
        "UnknownPolicy", [](json& d) { d["on_leader_loss"] = "panic"; }, "unknown_value", "/on_leader_loss"),
    J(
        "UnknownPreset",
        [](json& d) {
          d["formation"] = {{"preset", "diamond"}, {"count", 2}};
        },
        "unknown_value", "/formation/preset"),
    J(
        "UnknownLaw", [](json& d) { d["formation"]["law"] = "consensus"; }, "unknown_value", "/formation/law"),
    // required keys, version
    J(
        "MissingVersion", [](json& d) { d.erase("version"); }, "missing", "/version"),
    J(
        "Version2", [](json& d) { d["version"] = 2; }, "unsupported_version", "/version"),
    J(
        "Version2WithNewKeysStillSaysVersion",
        [](json& d) {
          d["version"] = 2;
          d["obstacles"] = json::array();
        },
        "unsupported_version", "/version"),
    J(
        "MissingDuration", [](json& d) { d.erase("duration_s"); }, "missing", "/duration_s"),
    J(
        "MissingTrajectory", [](json& d) { d.erase("trajectory"); }, "missing", "/trajectory"),
    J(
        "MissingTrajectoryType", [](json& d) { d["trajectory"].erase("type"); }, "missing", "/trajectory/type"),
    J(
        "MissingSlotId", [](json& d) { Slots(d)[1].erase("id"); }, "missing", "/formation/slots/1/id"),
    J(
        "DistanceWithoutAngle", [](json& d) { Slots(d)[0].erase("angle_rad"); }, "missing",
        "/formation/slots/0/angle_rad"),
    J(
        "SlotWithoutOffset", [](json& d) { Slots(d)[1].erase("offset_m"); }, "missing", "/formation/slots/1/offset_m"),
    J(
        "FormationWithoutSlotsOrPreset",
        [](json& d) {
          d["formation"] = {{"law", "slot"}};
        },
        "missing", "/formation/slots"),
    J(
        "PresetWithoutCount",
        [](json& d) {
          d["formation"] = {{"preset", "line"}};
        },
        "missing", "/formation/count"),
    // conflicts
    J(
        "DistanceAndOffset",
        [](json& d) {
          Slots(d)[0]["offset_m"] = {1, 1};
        },
        "conflicting_keys", "/formation/slots/0"),
    J(
        "OffsetZAndDz",
        [](json& d) {
          Slots(d)[1]["offset_m"] = {-1, 1.7, 0.5};
          Slots(d)[1]["dz_m"] = 0.5;
        },
        "conflicting_keys", "/formation/slots/1", kCannot),
    J(
        "PresetAndSlots", [](json& d) { d["formation"]["preset"] = "line"; }, "conflicting_keys", "/formation"),
    J(
        "CountAndFollowerIds",
        [](json& d) {
          d["formation"] = {{"preset", "line"}, {"count", 2}, {"follower_ids", {1, 2}}};
        },
        "conflicting_keys", "/formation"),
    // ids and agent count
    J(
        "DuplicateSlotIds", [](json& d) { Slots(d)[1]["id"] = 1; }, "duplicate_id", "/formation/slots/1/id", kCannot),
    J(
        "SlotIdIsTheLeaders", [](json& d) { d["leader"]["id"] = 2; }, "duplicate_id", "/formation/slots/1/id", kCannot),
    J(
        "DuplicateFollowerIds",
        [](json& d) {
          d["formation"] = {{"preset", "ring"}, {"follower_ids", {4, 5, 4}}};
        },
        "duplicate_id", "/formation/follower_ids/2"),
    J(
        "OneAgentOverTheLimit",
        [](json& d) {
          json s = json::array();
          for (int i = 0; i < kMaxAgents; ++i) s.push_back({{"id", i + 1}, {"offset_m", {i, 1}}});
          Slots(d) = s;
        },
        "too_many_agents", "/formation/slots"),
    // Elements are null: rejecting with too_many_agents proves no element was parsed first.
    J(
        "MillionSlotsFailFast",
        [](json& d) {
          Slots(d) = json::array();
          Slots(d).get_ref<json::array_t&>().resize(1000000);
        },
        "too_many_agents", "/formation/slots", SchemaToo::kRejects, false),
    // From text, 0 is an unsigned integer: the lower bound must hold for it too.
    J(
        "PresetCountZero",
        [](json& d) {
          d["formation"] = {{"preset", "line"}, {"count", 0}};
        },
        "out_of_range", "/formation/count"),
    J(
        "GridColumnsZero",
        [](json& d) {
          d["formation"] = {{"preset", "grid"}, {"count", 4}, {"columns", 0}};
        },
        "out_of_range", "/formation/columns"),
    J(
        "GridColumnsNotInteger",
        [](json& d) {
          d["formation"] = {{"preset", "grid"}, {"count", 4}, {"columns", 2.5}};
        },
        "wrong_type", "/formation/columns"),
    J(
        "ColumnsForRings",
        [](json& d) {
          d["formation"] = {{"preset", "rings"}, {"count", 4}, {"columns", 2}};
        },
        "unknown_key", "/formation/columns"),
    J(
        "AngleForGrid",
        [](json& d) {
          d["formation"] = {{"preset", "grid"}, {"count", 4}, {"angle_rad", 1}};
        },
        "unknown_key", "/formation/angle_rad"),
    J(
        "GridSpacingTooSmall",
        [](json& d) {
          d["formation"] = {{"preset", "grid"}, {"spacing_m", 0.25}, {"count", 4}};
        },
        "slots_too_close", "/formation", kCannot),
    J(
        "PresetCountMillion",
        [](json& d) {
          d["formation"] = {{"preset", "line"}, {"count", 1000000}};
        },
        "too_many_agents", "/formation/count"),
    // geometry
    J(
        "SlotsTooClose",
        [](json& d) {
          Slots(d)[1]["offset_m"] = {1.1, 1.8};
        },
        "slots_too_close", "/formation/slots/1", kCannot),
    J(
        "SlotAtTheLeader",
        [](json& d) {
          Slots(d)[1]["offset_m"] = {0.1, 0.1};
        },
        "slots_too_close", "/formation/slots/1", kCannot),
    J(
        "PresetSpacingTooSmall",
        [](json& d) {
          d["formation"] = {{"preset", "ring"}, {"spacing_m", 0.2}, {"count", 3}};
        },
        "slots_too_close", "/formation", kCannot),
    J(
        "StartOnTheLeader",
        [](json& d) {
          Slots(d)[1]["start_m"] = {0, 0.1, 0};
        },
        "starts_too_close", "/formation/slots/1", kCannot),
    // text-level problems
    T(
        "MalformedJson", [] { return std::string(R"({"version": 1, "duration_s": 30,)"); }, "invalid_json", ""),
    T(
        "NotJsonAtAll", [] { return std::string("version = 1"); }, "invalid_json", ""),
    T(
        "RepeatedKey", [] { return BaseTextWith("\"duration_s\":30", "\"duration_s\":30,\"duration_s\":-1"); },
        "duplicate_key", "/duration_s"),
    T(
        "RepeatedNestedKey", [] { return BaseTextWith("\"id\":2,", "\"id\":2,\"id\":3,"); }, "duplicate_key",
        "/formation/slots/1/id"),
    // The array that opens at depth 65 is reported (its pointer has 65 segments).
    T(
        "TooDeep", [] { return std::string(100, '[') + std::string(100, ']'); }, "invalid_json",
        [] {
          std::string p;
          for (int i = 0; i < 65; ++i) p += "/0";
          return p;
        }()),
    T(
        "TooLarge", [] { return std::string(kMaxMissionTextBytes + 1, ' '); }, "too_large", ""),
};

class InvalidMission : public ::testing::TestWithParam<Invalid> {};

TEST_P(InvalidMission, IsRejectedWithRuleAndPath) {
  const Invalid& c = GetParam();
  json doc;
  std::string text;
  if (c.mutate) {
    doc = Base();
    c.mutate(doc);
  } else {
    text = c.text();
  }
  auto expect_error = [&](const std::function<void()>& parse, const char* how) {
    try {
      parse();
      ADD_FAILURE() << how << ": accepted";
    } catch (const MissionError& e) {
      EXPECT_EQ(e.rule(), c.rule) << how << ": " << e.what();
      EXPECT_EQ(e.path(), c.path) << how << ": " << e.what();
      // The message names the path (or the root).
      EXPECT_NE(std::string(e.what()).find(c.path.empty() ? "(root)" : c.path), std::string::npos) << e.what();
    }
  };
  if (c.mutate) {
    expect_error([&] { (void)ParseMission(doc); }, "ParseMission");
    if (c.also_as_text) {
      expect_error([&] { (void)ParseMissionText(doc.dump()); }, "ParseMissionText");
    }
    if (c.schema == SchemaToo::kRejects) {
      EXPECT_NE(MiniSchema(Schema()).Validate(doc), "") << "the schema accepts it";
    }
  } else {
    expect_error([&] { (void)ParseMissionText(text); }, "ParseMissionText");
  }
}

INSTANTIATE_TEST_SUITE_P(Table, InvalidMission, ::testing::ValuesIn(kInvalid),
                         [](const ::testing::TestParamInfo<Invalid>& i) { return i.param.name; });

TEST(Mission, BaseOfTheInvalidTableIsValid) {
  EXPECT_NO_THROW((void)ParseMission(Base()));
  EXPECT_EQ(MiniSchema(Schema()).Validate(Base()), "");
  EXPECT_GE(kInvalid.size(), 30u);
}

TEST(Mission, MessagesSayWhatWasFoundAndWhatIsAllowed) {
  auto message = [](const std::function<void(json&)>& f) {
    json d = Base();
    f(d);
    try {
      (void)ParseMission(d);
    } catch (const MissionError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string unknown = message([](json& d) { d["wind"]["colour"] = 1; });
  EXPECT_NE(unknown.find("\"colour\""), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("\"amplitude_m_s\""), std::string::npos) << unknown;  // allowed keys
  const std::string type = message([](json& d) { d["duration_s"] = "30"; });
  EXPECT_NE(type.find("a string (\"30\")"), std::string::npos) << type;
  const std::string range = message([](json& d) { d["uncertainty"]["mass_fraction"] = 0.9; });
  EXPECT_NE(range.find("[0, 0.5]"), std::string::npos) << range;
  EXPECT_NE(range.find("0.9"), std::string::npos) << range;
  const std::string value = message([](json& d) { d["controller"]["type"] = "pid"; });
  EXPECT_NE(value.find("\"ntstsmc\""), std::string::npos) << value;
}

}  // namespace
}  // namespace swarm::core
