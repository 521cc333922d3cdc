// Mission format v1: the paper's missions (MATH.md §8), presets, the exact ToJson round trip,
// schema/parser agreement, and a table of invalid documents (each with its rule and path).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mini_schema.hpp"
#include "mission_files.hpp"
#include "mission_text.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/utf8.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;
using test::MiniSchema;

using test_files::LoadMission;
using test_files::ReadFile;
using test_files::Schema;

// Every keyword used anywhere in the schema is one MiniSchema implements.
void CollectKeywords(const json& s, std::set<std::string>& out) {
  if (!s.is_object()) return;
  for (auto it = s.begin(); it != s.end(); ++it) {
    out.insert(it.key());
    const json& v = it.value();
    if (it.key() == "properties" || it.key() == "$defs") {
      for (const auto& sub : v) CollectKeywords(sub, out);
    } else if (it.key() == "oneOf" || it.key() == "anyOf" || it.key() == "allOf") {
      for (const auto& sub : v) CollectKeywords(sub, out);
    } else if (it.key() == "items" || it.key() == "not" || it.key() == "additionalProperties") {
      CollectKeywords(v, out);
    }
  }
}

std::set<std::string> KeySet(std::span<const std::string_view> keys) { return {keys.begin(), keys.end()}; }
std::set<std::string> KeySet(const json& properties) {
  std::set<std::string> out;
  for (auto it = properties.begin(); it != properties.end(); ++it) out.insert(it.key());
  return out;
}

// ---- the paper's missions -----------------------------------------------------------------------

Vec2 Polar(double d, double a) { return Vec2(d * std::cos(a), d * std::sin(a)); }

// MATH.md §8 Table 8: (lambda, phi) per follower.
struct PaperMission {
  const char* file;
  TrajectoryType path;
  std::vector<std::pair<double, double>> followers;
};
const std::vector<PaperMission> kPaper = {
    {"paper_mission1.json", TrajectoryType::kSpiral, {{2, kPi / 3}, {2, 2 * kPi / 3}}},
    {"paper_mission2.json", TrajectoryType::kSPath, {{2, kPi / 3}, {4, kPi / 3}}},
    {"paper_mission3.json", TrajectoryType::kSPath, {{2, kPi / 3}, {4, kPi / 3}, {6, kPi / 3}, {8, kPi / 3}}},
};

TEST(Mission, PaperMissionsMatchTable8) {
  for (const PaperMission& pm : kPaper) {
    SCOPED_TRACE(pm.file);
    const Mission m = LoadMission(pm.file);
    EXPECT_EQ(m.version, 1);
    EXPECT_EQ(m.duration_s, 30.0);
    EXPECT_EQ(m.steady_from_s, 15.0);  // MATH.md §9: missions use t >= 15 s of T = 30 s
    EXPECT_EQ(m.leader_id, 0);
    EXPECT_EQ(m.leader_start_m, Vec3::Zero());
    EXPECT_EQ(m.trajectory.type, pm.path);
    EXPECT_EQ(m.trajectory.center_m, Vec3::Zero());
    EXPECT_EQ(m.trajectory.radius_m, 3.0);
    EXPECT_EQ(m.trajectory.angular_rate_rad_s, 1.0);
    EXPECT_EQ(m.trajectory.climb_rate_m_s, 0.25);
    if (pm.path == TrajectoryType::kSPath) {
      EXPECT_EQ(m.trajectory.forward_rate_m_s, 0.25);
    }
    EXPECT_EQ(m.controller.type, ControllerType::kNtst);
    EXPECT_EQ(m.controller.switching, Switching::kSat);
    EXPECT_EQ(m.controller.gains, GainSet::kTuned);
    EXPECT_EQ(m.wind.mode, WindMode::kDrag);
    EXPECT_EQ(m.wind.phase_rad, -kPi);
    EXPECT_EQ(m.formation_law, FormationLawType::kIsmc);
    ASSERT_EQ(m.slots.size(), pm.followers.size());
    std::vector<int> ids = {0};
    for (std::size_t i = 0; i < m.slots.size(); ++i) {
      const SlotSpec& s = m.slots[i];
      const Vec2 want = Polar(pm.followers[i].first, pm.followers[i].second);
      EXPECT_EQ(s.id, static_cast<int>(i) + 1);
      // 1e-15: the file's angle is pi/3 printed with 17 digits, the same double as kPi / 3.
      EXPECT_NEAR((s.offset_m - want).norm(), 0.0, 1e-15) << "slot " << i;
      EXPECT_EQ(s.dz_m, 0.0);
      // MATH.md §8: initial slot + (-1, -1, 0), at z = 0.
      const Vec3 start(want.x() - 1.0, want.y() - 1.0, 0.0);
      EXPECT_NEAR((m.FollowerStart(s) - start).norm(), 0.0, 1e-15);
      EXPECT_NEAR((m.StartOf(s.id) - start).norm(), 0.0, 1e-15);
      EXPECT_NEAR((m.FollowerStart(s) - m.leader_start_m - Vec3(s.offset_m.x(), s.offset_m.y(), 0)).norm(),
                  std::sqrt(2.0), 1e-12);
      ids.push_back(s.id);
    }
    EXPECT_EQ(m.AgentIds(), ids);
  }
}

TEST(Mission, EveryMissionFileParsesAndConformsToTheSchema) {
  const MiniSchema schema(Schema());
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(SWARM_SOURCE_DIR) + "/missions")) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    const std::string text = ReadFile("missions/" + entry.path().filename().string());
    EXPECT_NO_THROW((void)ParseMissionText(text));
    EXPECT_EQ(schema.Validate(json::parse(text)), "");
  }
  EXPECT_GE(files, 5);
}

// The complete missions shown in docs/missions.md (```json blocks with a "version") are valid.
TEST(Mission, ExamplesInTheDocumentationAreValid) {
  const std::string md = ReadFile("docs/missions.md");
  const std::regex block("```json\\n([\\s\\S]*?)```");
  int missions = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), block); it != std::sregex_iterator(); ++it) {
    const std::string text = (*it)[1].str();
    const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object() || !j.contains("version")) continue;  // a fragment
    ++missions;
    EXPECT_NO_THROW((void)ParseMissionText(text)) << text;
  }
  EXPECT_GE(missions, 3);
}

// ---- presets ---------------------------------------------------------------------------------
// ---------------------------------------------------------------------------------------

Mission WithFormation(const json& formation, int leader_id = 0) {
  json doc = {{"version", 1},
              {"duration_s", 30},
              {"leader", {{"id", leader_id}}},
              {"trajectory", {{"type", "hover"}}},
              {"formation", formation}};
  return ParseMission(doc);
}

void ExpectOffsets(const Mission& m, const std::vector<Vec2>& want) {
  ASSERT_EQ(m.slots.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR((m.slots[i].offset_m - want[i]).norm(), 0.0, 1e-12) << "slot " << i;
  }
}

TEST(Mission, TrianglePresetWithTwoFollowersIsPaperMission1) {
  const Mission preset = WithFormation({{"preset", "triangle"}, {"spacing_m", 2}, {"count", 2}});
  const Mission paper = LoadMission("paper_mission1.json");
  ExpectOffsets(preset, {paper.slots[0].offset_m, paper.slots[1].offset_m});
  EXPECT_EQ(preset.slots[0].id, 1);
  EXPECT_EQ(preset.slots[1].id, 2);
}

TEST(Mission, TrianglePresetGrowsByRows) {
  // spacing 2 m: at 1.5 m the first follower's default start (slot + (-1, -1, 0)) is 0.39 m from
  // the leader's, below the 0.5 m minimum separation.
  const Mission m = WithFormation({{"preset", "triangle"}, {"spacing_m", 2.0}, {"count", 5}});
  ExpectOffsets(m, {Polar(2.0, kPi / 3), Polar(2.0, 2 * kPi / 3), Polar(4.0, kPi / 3), Polar(4.0, 2 * kPi / 3),
                    Polar(6.0, kPi / 3)});
}

TEST(Mission, LinePresetIsPaperMissions2And3) {
  const Mission m2 = WithFormation({{"preset", "line"}, {"spacing_m", 2}, {"count", 2}});
  const Mission m3 = WithFormation({{"preset", "line"}, {"count", 4}});  // spacing default 2
  const Mission p2 = LoadMission("paper_mission2.json");
  const Mission p3 = LoadMission("paper_mission3.json");
  ExpectOffsets(m2, {p2.slots[0].offset_m, p2.slots[1].offset_m});
  std::vector<Vec2> want3;
  for (const SlotSpec& s : p3.slots) want3.push_back(s.offset_m);
  ExpectOffsets(m3, want3);
  const Mission flat = WithFormation({{"preset", "line"}, {"count", 2}, {"angle_rad", kPi}});
  ExpectOffsets(flat, {Vec2(-2, 0), Vec2(-4, 0)});
}

TEST(Mission, VPresetOpensBehindTheLeader) {
  const double a = kPi / 6;  // default half-angle
  const Mission m = WithFormation({{"preset", "v"}, {"spacing_m", 2}, {"count", 3}});
  ExpectOffsets(m, {Vec2(-2 * std::cos(a), 2 * std::sin(a)), Vec2(-2 * std::cos(a), -2 * std::sin(a)),
                    Vec2(-4 * std::cos(a), 4 * std::sin(a))});
  const Mission wide = WithFormation({{"preset", "v"}, {"spacing_m", 1}, {"count", 2}, {"angle_rad", kPi / 4}});
  ExpectOffsets(wide, {Polar(1, 3 * kPi / 4), Polar(1, -3 * kPi / 4)});
}

TEST(Mission, RingPresetSpreadsFollowersEvenly) {
  const Mission m = WithFormation({{"preset", "ring"}, {"spacing_m", 2.5}, {"count", 4}});
  ExpectOffsets(m, {Vec2(2.5, 0), Vec2(0, 2.5), Vec2(-2.5, 0), Vec2(0, -2.5)});
  const Mission three = WithFormation({{"preset", "ring"}, {"spacing_m", 1}, {"count", 3}});
  ExpectOffsets(three, {Polar(1, 0), Polar(1, 2 * kPi / 3), Polar(1, 4 * kPi / 3)});
}

TEST(Mission, PresetIdsComeFromFollowerIdsOrCount) {
  const Mission listed = WithFormation({{"preset", "line"}, {"follower_ids", {7, 3, 9}}}, /*leader_id=*/5);
  ASSERT_EQ(listed.slots.size(), 3u);
  EXPECT_EQ(listed.AgentIds(), (std::vector<int>{5, 7, 3, 9}));  // preset order = rank
  const Mission counted = WithFormation({{"preset", "ring"}, {"count", 2}}, /*leader_id=*/5);
  EXPECT_EQ(counted.AgentIds(), (std::vector<int>{5, 6, 7}));
}

TEST(Mission, PresetIsWrittenBackAsExplicitSlots) {
  const Mission m = WithFormation({{"preset", "v"}, {"count", 2}});
  const json j = ToJson(m);
  EXPECT_FALSE(j["formation"].contains("preset"));
  ASSERT_EQ(j["formation"]["slots"].size(), 2u);
  for (const auto& s : j["formation"]["slots"]) {
    EXPECT_EQ(KeySet(s), (std::set<std::string>{"id", "offset_m", "dz_m", "start_m"}));
  }
  EXPECT_TRUE(ParseMission(j) == m);
}

// ---- defaults, API
// ----------------------------------------------------------------------------------

TEST(Mission, MinimalDocumentGetsTheDefaults) {
  const Mission m = ParseMissionText(R"({"version": 1, "duration_s": 20,
                                         "trajectory": {"type": "hover"}})");
  EXPECT_EQ(m.name, "mission");
  EXPECT_EQ(m.steady_from_s, 10.0);  // duration / 2
  EXPECT_EQ(m.leader_id, 0);
  EXPECT_TRUE(m.slots.empty());
  EXPECT_EQ(m.AgentIds(), std::vector<int>{0});
  EXPECT_EQ(m.controller.type, ControllerType::kNtst);
  EXPECT_EQ(m.controller.switching, Switching::kSat);
  EXPECT_EQ(m.controller.gains, GainSet::kTuned);
  EXPECT_EQ(m.controller.gain_scale, 1.0);
  EXPECT_EQ(m.wind.mode, WindMode::kDrag);
  EXPECT_EQ(m.wind.gust_stddev_m_s, 0.0);
  EXPECT_EQ(m.uncertainty.mass_fraction, 0.0);
  EXPECT_EQ(m.on_leader_loss, LeaderLossPolicy::kHover);
  EXPECT_EQ(m.formation_law, FormationLawType::kIsmc);
  EXPECT_EQ(m.formation_gains.k_f_1_s, 1.0);
  EXPECT_EQ(m.trajectory.center_m, Vec3::Zero());
}

TEST(Mission, SlotForms) {
  const Mission m = WithFormation({{"slots",
                                    {{{"id", 4}, {"offset_m", {-1, 1.7}}, {"dz_m", 0.5}},
                                     {{"id", 2}, {"offset_m", {1, -2, 1.5}}, {"start_m", {3, 3, 0}}},
                                     {{"id", 9}, {"distance_m", 2}, {"angle_rad", 0}}}}});
  ASSERT_EQ(m.slots.size(), 3u);
  EXPECT_EQ(m.slots[0].offset_m, Vec2(-1, 1.7));
  EXPECT_EQ(m.slots[0].dz_m, 0.5);
  EXPECT_EQ(m.FollowerStart(m.slots[0]), Vec3(-2, 0.7, 0.5));  // z = leader z + dz
  EXPECT_EQ(m.slots[1].dz_m, 1.5);                             // offset_m[2] is dz_m
  EXPECT_EQ(m.StartOf(2), Vec3(3, 3, 0));                      // explicit start_m
  EXPECT_EQ(m.slots[2].offset_m, Vec2(2, 0));
  EXPECT_EQ(m.SlotOf(9), &m.slots[2]);
  EXPECT_EQ(m.SlotOf(0), nullptr);  // the leader has no slot
  EXPECT_EQ(m.SlotOf(5), nullptr);
  EXPECT_EQ(m.StartOf(0), Vec3::Zero());
  EXPECT_THROW((void)m.StartOf(5), std::out_of_range);
  EXPECT_EQ(m.AgentIds(), (std::vector<int>{0, 4, 2, 9}));
}

TEST(Mission, FollowerStartWithoutExplicitStart) {
  Mission m;
  m.leader_start_m = Vec3(1, 2, 3);
  SlotSpec s;
  s.offset_m = Vec2(2, -1);
  s.dz_m = -0.5;
  EXPECT_EQ(m.FollowerStart(s), Vec3(2, 0, 2.5));
  s.start_m = Vec3(9, 9, 9);
  EXPECT_EQ(m.FollowerStart(s), Vec3(9, 9, 9));
}

TEST(Mission, EnumNames) {
  EXPECT_EQ(ToString(LeaderLossPolicy::kHover), "hover");
  EXPECT_EQ(ToString(LeaderLossPolicy::kLand), "land");
  EXPECT_EQ(ToString(LeaderLossPolicy::kPromote), "promote");
  EXPECT_EQ(ToString(FormationLawType::kIsmc), "ismc");
  EXPECT_EQ(ToString(FormationLawType::kSlot), "slot");
  // Mission strings for the controller enums (the parser's own table, MATH.md names).
  const auto c = [](const char* type, const char* sw, const char* gains) {
    return ParseMission({{"version", 1},
                         {"duration_s", 1},
                         {"trajectory", {{"type", "hover"}}},
                         {"controller", {{"type", type}, {"switching", sw}, {"gains", gains}}}})
        .controller;
  };
  EXPECT_EQ(c("ntstsmc", "sat", "tuned").type, ControllerType::kNtst);
  EXPECT_EQ(c("stsmc", "sign", "paper").type, ControllerType::kSt);
  EXPECT_EQ(c("ntsmc", "tanh", "paper").type, ControllerType::kNtsm);
  EXPECT_EQ(c("smc", "sat", "tuned").type, ControllerType::kSmc);
  EXPECT_EQ(c("smc", "sign", "paper").switching, Switching::kSign);
  EXPECT_EQ(c("smc", "tanh", "paper").switching, Switching::kTanh);
  EXPECT_EQ(c("smc", "tanh", "paper").gains, GainSet::kPaper);
}

TEST(Mission, TheAgentLimitIsAllowed) {
  json slots = json::array();
  for (int i = 0; i < kMaxAgents - 1; ++i) {
    slots.push_back({{"id", i + 1}, {"offset_m", {2.0 + i % 16, 2.0 + i / 16}}});
  }
  const Mission m = WithFormation({{"slots", slots}});
  EXPECT_EQ(m.AgentIds().size(), static_cast<std::size_t>(kMaxAgents));
}

TEST(Mission, IntegralFloatsAreIntegers) {
  const Mission m = ParseMissionText(R"({"version": 1.0, "duration_s": 1,
      "leader": {"id": 3.0}, "trajectory": {"type": "hover"},
      "uncertainty": {"seed": 18446744073709551615}})");
  EXPECT_EQ(m.leader_id, 3);
  EXPECT_EQ(m.uncertainty.seed, std::numeric_limits<std::uint64_t>::max());
}

// ---- size limits of mission text (a mission from the wire must not stall an agent) --------
// ParseMissionText is linear in the text and stops at the first over-limit array or value
// count; bench_core's BM_ParseMissionText/slots measures the scaling (docs/benchmarks.md).

using fixtures::SlotsText;

MissionError TextError(const std::string& text) {
  try {
    (void)ParseMissionText(text);
  } catch (const MissionError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted";
  return MissionError("", "", "");
}

TEST(MissionText, HundredThousandSlotsAreRejectedWhileParsing) {
  const std::string text = SlotsText(100000);
  ASSERT_LT(text.size(), kMaxMissionTextBytes);  // the byte limit alone would not stop it
  const MissionError e = TextError(text);
  EXPECT_EQ(e.rule(), "too_many_agents") << e.what();
  EXPECT_EQ(e.path(), "/formation/slots") << e.what();
  // Under the array limit, ParseMission's own check gives the same rule and path.
  const MissionError small = TextError(SlotsText(kMaxAgents + 10));
  EXPECT_EQ(small.rule(), "too_many_agents") << small.what();
  EXPECT_EQ(small.path(), "/formation/slots") << small.what();
}

TEST(MissionText, OverLongArraysNameTheirRuleAndPath) {
  json w = json::array();
  for (int i = 0; i <= kMaxWaypoints; ++i) w.push_back({{"t_s", i * 0.01}, {"p_m", {0, 0, 1}}});
  json doc = {{"version", 1}, {"duration_s", 200}, {"trajectory", {{"type", "waypoints"}}}};
  doc["trajectory"]["waypoints"] = w;
  MissionError e = TextError(doc.dump());
  EXPECT_EQ(e.rule(), "out_of_range") << e.what();
  EXPECT_EQ(e.path(), "/trajectory/waypoints") << e.what();

  json ids = json::array();
  for (int i = 0; i <= kMaxWaypoints; ++i) ids.push_back(i + 1);
  doc = {{"version", 1}, {"duration_s", 10}, {"trajectory", {{"type", "hover"}}}};
  doc["formation"] = {{"preset", "ring"}, {"follower_ids", ids}};
  e = TextError(doc.dump());
  EXPECT_EQ(e.rule(), "too_many_agents") << e.what();
  EXPECT_EQ(e.path(), "/formation/follower_ids") << e.what();

  doc = {{"version", 1}, {"duration_s", 10}, {"trajectory", {{"type", "hover"}}}};
  doc["description"] = json::array();
  doc["description"].get_ref<json::array_t&>().resize(kMaxWaypoints + 1, 0);
  e = TextError(doc.dump());
  EXPECT_EQ(e.rule(), "too_large") << e.what();
  EXPECT_EQ(e.path(), "/description") << e.what();
}

TEST(MissionText, DescriptionMustBeUtf8) {
  // core::IsUtf8, the check the flight log's strings use too.
  EXPECT_TRUE(IsUtf8("d\xc3\xa9j\xc3\xa0 vu \xf0\x9f\x9a\x81"));
  for (const char* bad : {"\xc3\x28", "\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80", "\xe2\x82"}) {
    EXPECT_FALSE(IsUtf8(bad)) << bad;
  }
  json doc = {{"version", 1}, {"duration_s", 10}, {"trajectory", {{"type", "hover"}}}};
  doc["description"] = std::string("\xc0\xaf");
  try {
    (void)ParseMission(doc);
    ADD_FAILURE() << "accepted";
  } catch (const MissionError& e) {
    EXPECT_EQ(e.rule(), "invalid_characters") << e.what();
    EXPECT_EQ(e.path(), "/description");
  }
}

TEST(MissionText, TooManyValuesAreRejectedWhileParsing) {
  json many = json::array();
  for (std::size_t i = 0; i < kMaxMissionValues / 5000; ++i) {
    many.push_back(json::array());
    many.back().get_ref<json::array_t&>().resize(5000, 0);
  }
  json doc = {{"version", 1}, {"duration_s", 10}, {"trajectory", {{"type", "hover"}}}};
  doc["description"] = many;
  const MissionError e = TextError(doc.dump());
  EXPECT_EQ(e.rule(), "too_large") << e.what();
  EXPECT_EQ(e.path(), "") << e.what();
}

TEST(MissionText, TheLargestMissionTheFormatAllowsParses) {
  json w = json::array();
  for (int i = 0; i < kMaxWaypoints; ++i) {
    w.push_back({{"t_s", i * 0.01}, {"p_m", {i % 100, i / 100, 1}}});
  }
  json slots = json::array();
  for (int i = 0; i < kMaxAgents - 1; ++i) {
    slots.push_back({{"id", i + 1}, {"offset_m", {2.0 + i % 16, 2.0 + i / 16}}});
  }
  json doc = {{"version", 1},
              {"duration_s", 100},
              {"description", std::string(4096, 'x')},
              {"trajectory", {{"type", "waypoints"}, {"waypoints", w}}},
              {"formation", {{"slots", slots}}}};
  const Mission m = ParseMissionText(doc.dump());
  EXPECT_EQ(m.trajectory.waypoints.size(), static_cast<std::size_t>(kMaxWaypoints));
  EXPECT_EQ(m.AgentIds().size(), static_cast<std::size_t>(kMaxAgents));
  // Its effective JSON (every default and start point filled in) fits the limits too.
  EXPECT_TRUE(ParseMissionText(ToJson(m).dump()) == m);
}

// ---- round trip
// ---------------------------------------------------------------------------------------

std::uint64_t Bits(double x) { return std::bit_cast<std::uint64_t>(x); }

TEST(Mission, ToJsonRoundTripIsExactForEveryMissionFile) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(std::string(SWARM_SOURCE_DIR) + "/missions")) {
    if (e.path().extension() == ".json") files.push_back(e.path().filename().string());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 9U);
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    const Mission m = LoadMission(f);
    const json j = ToJson(m);
    const Mission back = ParseMission(j);
    EXPECT_TRUE(back == m);
    EXPECT_TRUE(ParseMissionText(j.dump()) == m);
    EXPECT_EQ(ToJson(back), j);
    EXPECT_EQ(ToJson(back).dump(), j.dump());
  }
}

TEST(Mission, ToJsonRoundTripsAwkwardDoublesBitExactly) {
  const double third = 1.0 / 3.0;
  const double tiny = std::numeric_limits<double>::denorm_min();
  const double next = std::nextafter(2.0, 3.0);
  json doc = {{"version", 1},
              {"name", "awkward"},
              {"duration_s", 0.1 + 0.2},
              {"steady_from_s", tiny},
              {"trajectory",
               {{"type", "s_path"},
                {"center_m", {third, -third, 1e-300}},
                {"radius_m", tiny},
                {"angular_rate_rad_s", -next},
                {"climb_rate_m_s", 0.1},
                {"forward_rate_m_s", 2.0 / 3.0}}},
              {"formation",
               {{"gains", {{"L_m_s", 1e-300}}},
                {"slots", {{{"id", 1}, {"distance_m", kPi}, {"angle_rad", -kPi / 7}, {"dz_m", -0.0}}}}}},
              {"wind", {{"phase_rad", std::nextafter(-kPi, 0.0)}}},
              {"controller", {{"gain_scale", 9.999999999999998}}}};
  const Mission m = ParseMission(doc);
  const Mission back = ParseMissionText(ToJson(m).dump());
  EXPECT_TRUE(back == m);
  EXPECT_EQ(Bits(back.duration_s), Bits(0.1 + 0.2));
  EXPECT_EQ(Bits(back.steady_from_s), Bits(tiny));
  EXPECT_EQ(Bits(back.trajectory.center_m.x()), Bits(third));
  EXPECT_EQ(Bits(back.trajectory.radius_m), Bits(tiny));
  EXPECT_EQ(Bits(back.trajectory.angular_rate_rad_s), Bits(-next));
  EXPECT_EQ(Bits(back.slots[0].offset_m.x()), Bits(m.slots[0].offset_m.x()));
  EXPECT_EQ(Bits(back.slots[0].offset_m.y()), Bits(m.slots[0].offset_m.y()));
  EXPECT_EQ(Bits(back.slots[0].dz_m), Bits(-0.0));  // the sign of zero survives
  EXPECT_EQ(Bits(back.formation_gains.L_m_s), Bits(1e-300));
  EXPECT_EQ(Bits(back.wind.phase_rad), Bits(std::nextafter(-kPi, 0.0)));
}

TEST(Mission, DefaultMissionRoundTrips) {
  Mission m;  // built in code: start_m unset, resolved by ToJson
  SlotSpec s;
  s.id = 1;
  s.offset_m = Vec2(2, 0);
  m.slots.push_back(s);
  const Mission back = ParseMission(ToJson(m));
  EXPECT_TRUE(back == m);
  ASSERT_TRUE(back.slots[0].start_m.has_value());  // the parsed mission carries every start
  EXPECT_EQ(*back.slots[0].start_m, Vec3(1, -1, 0));
  Mission other = back;
  other.wind.gust_seed = 2;
  EXPECT_FALSE(other == back);
}

// ---- schema and parser in sync
// ---------------------------------------------------------------------

TEST(MissionSchema, UsesOnlyKeywordsTheTestValidatorImplements) {
  std::set<std::string> used;
  CollectKeywords(Schema(), used);
  for (const std::string& k : used) EXPECT_EQ(MiniSchema::Keywords().count(k), 1u) << k;
}

TEST(MissionSchema, TopLevelPropertiesEqualTheParsersKeys) {
  const json schema = Schema();
  EXPECT_EQ(KeySet(schema.at("properties")), KeySet(MissionKeys("mission")));
  EXPECT_EQ(schema.at("additionalProperties"), false);
  EXPECT_EQ(schema.at("$schema"), "https://json-schema.org/draft/2020-12/schema");
}

// Every closed object of the schema ($defs entry with additionalProperties: false) has the key
// set the parser accepts for it, and the parser knows no object the schema lacks.
TEST(MissionSchema, EveryObjectLevelEqualsTheParsersKeys) {
  const json schema = Schema();
  std::set<std::string> closed = {"mission"};
  for (auto it = schema.at("$defs").begin(); it != schema.at("$defs").end(); ++it) {
    const json& def = it.value();
    if (def.value("additionalProperties", json(true)) != false) continue;
    closed.insert(it.key());
    EXPECT_EQ(KeySet(def.at("properties")), KeySet(MissionKeys(it.key()))) << it.key();
  }
  const auto names = MissionObjectNames();
  EXPECT_EQ(closed, (std::set<std::string>(names.begin(), names.end())));
  EXPECT_TRUE(MissionKeys("no_such_object").empty());
}

}  // namespace
}  // namespace swarm::core
