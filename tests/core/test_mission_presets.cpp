// The presets for large formations (`grid`, `rings`; MATH.md §7 "Presets for large
// formations"), the 1024-agent limit, and that parsing and the geometry checks stay linear in
// the number of agents (FirstTooClose's spatial hash against the double loop it replaces).
#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "mini_schema.hpp"
#include "mission_files.hpp"
#include "swarm/core/formation_presets.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/spatial_hash.hpp"

namespace swarm::core {
namespace {

using nlohmann::json;
using test_files::Schema;

json Doc(const json& formation) {
  return {{"version", 1}, {"duration_s", 30}, {"trajectory", {{"type", "hover"}}}, {"formation", formation}};
}

std::vector<Vec2> Offsets(const Mission& m) {
  std::vector<Vec2> out;
  for (const SlotSpec& s : m.slots) out.push_back(s.offset_m);
  return out;
}

// Smallest distance between two of the points or a point and the leader (brute force).
double MinSpacing(const std::vector<Vec2>& p) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.size(); ++i) {
    d = std::min(d, p[i].norm());
    for (std::size_t k = 0; k < i; ++k) d = std::min(d, (p[i] - p[k]).norm());
  }
  return d;
}

// ---- grid ------------------------------------------------------------------------------------

TEST(GridPreset, DefaultColumnsAreCeilSqrt) {
  EXPECT_EQ(GridDefaultColumns(1), 1);
  EXPECT_EQ(GridDefaultColumns(2), 2);
  EXPECT_EQ(GridDefaultColumns(4), 2);
  EXPECT_EQ(GridDefaultColumns(5), 3);
  EXPECT_EQ(GridDefaultColumns(199), 15);
  EXPECT_EQ(GridDefaultColumns(225), 15);
  EXPECT_EQ(GridDefaultColumns(1023), 32);
}

TEST(GridPreset, RowsBehindTheLeaderCentredLeftToRight) {
  // 5 followers, ceil(sqrt 5) = 3 columns: a row of 3 at x = -s, then a row of 2 at x = -2 s.
  const Mission m = ParseMission(Doc({{"preset", "grid"}, {"spacing_m", 1.5}, {"count", 5}}));
  const std::vector<Vec2> want = {Vec2(-1.5, 1.5), Vec2(-1.5, 0), Vec2(-1.5, -1.5), Vec2(-3, 0.75), Vec2(-3, -0.75)};
  ASSERT_EQ(m.slots.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR((m.slots[i].offset_m - want[i]).norm(), 0.0, 1e-15) << i;
    EXPECT_EQ(m.slots[i].id, static_cast<int>(i) + 1);
    EXPECT_EQ(m.slots[i].dz_m, 0.0);
  }
  // Explicit columns; more columns than followers is one centred row.
  const Mission two = ParseMission(Doc({{"preset", "grid"}, {"spacing_m", 2}, {"count", 4}, {"columns", 1}}));
  EXPECT_EQ(Offsets(two), (std::vector<Vec2>{Vec2(-2, 0), Vec2(-4, 0), Vec2(-6, 0), Vec2(-8, 0)}));
  const Mission wide = ParseMission(Doc({{"preset", "grid"}, {"spacing_m", 1}, {"count", 2}, {"columns", 9}}));
  EXPECT_EQ(Offsets(wide), (std::vector<Vec2>{Vec2(-1, 0.5), Vec2(-1, -0.5)}));
}

TEST(GridPreset, NeighboursAreExactlyOneSpacingApart) {
  for (int n : {1, 2, 7, 16, 199, 1023}) {
    SCOPED_TRACE(n);
    const std::vector<Vec2> p = GridOffsets(n, 1.25, GridDefaultColumns(n));
    ASSERT_EQ(p.size(), static_cast<std::size_t>(n));
    EXPECT_NEAR(MinSpacing(p), 1.25, 1e-12);  // row and column spacing, and the leader to row 1
    for (const Vec2& o : p) EXPECT_LE(o.x(), -1.25);
  }
}

// ---- rings -----------------------------------------------------------------------------------

TEST(RingsPreset, CapacityKeepsTheChordAtLeastTheSpacing) {
  EXPECT_EQ(RingCapacity(1), 6);
  EXPECT_EQ(RingCapacity(2), 12);
  EXPECT_EQ(RingCapacity(3), 18);
  EXPECT_EQ(RingCapacity(4), 25);
  EXPECT_EQ(RingCapacity(18), 113);
  for (int k = 1; k <= 2000; ++k) {
    const int m = RingCapacity(k);
    // Chord between neighbours on ring k (radius k s, m equally spaced), in units of s.
    const double chord = 2.0 * k * std::sin(kPi / m);
    // >= s; ring 1 is the regular hexagon, chord exactly s (1e-15: rounding of sin(pi/6)).
    EXPECT_GE(chord, 1.0 - 1e-15) << "ring " << k;
    // ... and it is the most: one more follower on the ring would bring neighbours closer than s.
    EXPECT_LT(2.0 * k * std::sin(kPi / (m + 1)), 1.0) << "ring " << k;
  }
}

TEST(RingsPreset, FillsInnerRingsFirstAndSpreadsTheLastOne) {
  // 6 on ring 1, 12 on ring 2, then 2 on ring 3 opposite each other.
  const Mission m = ParseMission(Doc({{"preset", "rings"}, {"spacing_m", 2}, {"count", 20}}));
  const std::vector<Vec2> p = Offsets(m);
  ASSERT_EQ(p.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    const double r = i < 6 ? 2.0 : i < 18 ? 4.0 : 6.0;
    EXPECT_NEAR(p[i].norm(), r, 1e-12) << i;
  }
  EXPECT_NEAR((p[0] - Vec2(2, 0)).norm(), 0.0, 1e-15);  // the first of each ring straight ahead
  EXPECT_NEAR((p[6] - Vec2(4, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((p[7] - 4.0 * Vec2(std::cos(kPi / 6), std::sin(kPi / 6))).norm(), 0.0, 1e-14);
  EXPECT_NEAR((p[18] - Vec2(6, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((p[19] - Vec2(-6, 0)).norm(), 0.0, 1e-14);
}

TEST(RingsPreset, EveryPairIsAtLeastOneSpacingApart) {
  for (int n : {1, 6, 7, 61, 200, 1023}) {
    SCOPED_TRACE(n);
    const std::vector<Vec2> p = RingsOffsets(n, 1.0);
    ASSERT_EQ(p.size(), static_cast<std::size_t>(n));
    EXPECT_GE(MinSpacing(p), 1.0 - 1e-12);
  }
  // 1023 followers need 18 rings: 952 on rings 1-17, 71 on ring 18.
  const std::vector<Vec2> p = RingsOffsets(1023, 1.0);
  EXPECT_NEAR(p[951].norm(), 17.0, 1e-12);
  EXPECT_NEAR(p[952].norm(), 18.0, 1e-12);
  EXPECT_NEAR(p.back().norm(), 18.0, 1e-12);
}

// The default starts (slot + (-1, -1, 0), MATH.md §8) shift every follower alike, so only the
// leader's start can clash: with a slot closer than d = kMinSeparation_m to (1, 1) m. A ring
// of radius q s misses that point whenever |q s - sqrt 2| >= d for every q: always for
// s >= sqrt 2 + d (docs/missions.md "Presets"); the band [0.86, 1.11] that also works at
// d = 0.3 m is checked when the default d allows it.
// The grid never clashes (every slot has x <= -s).
bool RingsMissTheLeadersStart(double s) {
  for (int q = 1; q * s < 3.0; ++q) {
    if (std::abs(q * s - std::sqrt(2.0)) < kMinSeparation_m) return false;
  }
  return true;
}

TEST(RingsPreset, DefaultStartsAreApartForTheDocumentedSpacings) {
  std::vector<double> spacings = {std::sqrt(2.0) + kMinSeparation_m, 2.0, 5.0};
  for (double s : {0.86, 1.0, 1.11}) {
    if (RingsMissTheLeadersStart(s)) spacings.push_back(s);
  }
  for (double s : spacings) {
    ASSERT_TRUE(RingsMissTheLeadersStart(s)) << s;
    for (int n = 1; n <= 1023; n += (n < 130 ? 1 : 37)) {
      EXPECT_NO_THROW((void)ParseMission(Doc({{"preset", "rings"}, {"spacing_m", s}, {"count", n}})))
          << "spacing " << s << ", " << n << " followers";
    }
  }
  try {  // ring 3 (1.53 m) passes (1, 1) at 40 deg, 0.17 m away
    (void)ParseMission(Doc({{"preset", "rings"}, {"spacing_m", 0.51}, {"count", 40}}));
    ADD_FAILURE() << "accepted";
  } catch (const MissionError& e) {
    EXPECT_EQ(e.rule(), "starts_too_close") << e.what();
  }
}

// ---- the new presets in the format -----------------------------------------------------------

TEST(LargePresets, ParseConformToTheSchemaAndRoundTrip) {
  const test::MiniSchema schema(Schema());
  for (const json& f : {json{{"preset", "grid"}, {"count", 199}, {"spacing_m", 1}},
                        json{{"preset", "grid"}, {"follower_ids", {4, 9, 2}}, {"columns", 2}, {"frame", "world"}},
                        json{{"preset", "rings"}, {"count", 1023}, {"spacing_m", 1}},
                        json{{"preset", "rings"}, {"follower_ids", {7, 8}}, {"law", "slot"}}}) {
    SCOPED_TRACE(f.dump());
    const Mission m = ParseMission(Doc(f));
    EXPECT_EQ(schema.Validate(Doc(f)), "");
    const json j = ToJson(m);
    EXPECT_FALSE(j["formation"].contains("preset"));  // written back as explicit slots
    EXPECT_TRUE(ParseMissionText(j.dump()) == m);
    EXPECT_EQ(ToJson(ParseMission(j)), j);
  }
}

// missions/grid_200.json is what its description and docs/simulator.md say.
TEST(LargePresets, TheShippedGridMissionHasTwoHundredAgents) {
  const Mission m = test_files::LoadMission("grid_200.json");
  ASSERT_EQ(m.slots.size(), 199u);
  EXPECT_EQ(m.leader_id, 0);
  EXPECT_EQ(m.formation_frame, FormationFrame::kReference);
  EXPECT_EQ(m.trajectory.type, TrajectoryType::kSpiral);
  for (std::size_t i = 0; i < m.slots.size(); ++i) EXPECT_EQ(m.slots[i].id, static_cast<int>(i) + 1);
  EXPECT_EQ(m.slots[0].offset_m, Vec2(-1.5, 10.5));      // row 1, 15 columns 1.5 m apart
  EXPECT_EQ(m.slots[194].offset_m, Vec2(-19.5, -10.5));  // the farthest, 22.2 m away
  EXPECT_EQ(m.slots[198].offset_m, Vec2(-21, -2.25));    // row 14 holds the last 4
  std::vector<Vec2> p = Offsets(m);
  EXPECT_NEAR(MinSpacing(p), 1.5, 1e-12);
}

// ---- the agent limit and linear parsing ----------------------------------------------------

// A hover mission with n followers as explicit slots on a grid 1 m apart (ids 1..n).
std::string SlotsMissionText(int n) {
  json doc = Doc({{"slots", json::array()}});
  json& slots = doc["formation"]["slots"];
  for (const Vec2& o : GridOffsets(n, 1.0, GridDefaultColumns(n))) {
    slots.push_back({{"id", slots.size() + 1}, {"offset_m", {o.x(), o.y()}}});
  }
  return doc.dump();
}

std::string GridMissionText(int n) { return Doc({{"preset", "grid"}, {"spacing_m", 1}, {"count", n}}).dump(); }

TEST(MissionLimits, ThousandTwentyFourAgentsParseAsSlotsAndAsPresets) {
  ASSERT_EQ(kMaxAgents, 1024);
  const Mission slots = ParseMissionText(SlotsMissionText(kMaxAgents - 1));
  EXPECT_EQ(slots.AgentIds().size(), 1024u);
  const Mission grid = ParseMissionText(GridMissionText(kMaxAgents - 1));
  EXPECT_EQ(grid.AgentIds().size(), 1024u);
  EXPECT_TRUE(slots == grid);  // the same layout written out
  EXPECT_EQ(ParseMissionText(Doc({{"preset", "rings"}, {"count", 1023}}).dump()).AgentIds().size(), 1024u);
  // High ids stay allowed.
  const Mission high = ParseMission(Doc({{"preset", "grid"}, {"follower_ids", {65535, 65534}}}));
  EXPECT_EQ(high.AgentIds(), (std::vector<int>{0, 65535, 65534}));
}

TEST(MissionLimits, OneAgentOverTheLimitIsRefusedWithTheLimitInTheMessage) {
  for (const json& f : {json{{"preset", "rings"}, {"count", 1024}}, json::parse(SlotsMissionText(1024))["formation"]}) {
    try {
      (void)ParseMission(Doc(f));
      ADD_FAILURE() << "accepted";
    } catch (const MissionError& e) {
      EXPECT_EQ(e.rule(), "too_many_agents");
      EXPECT_NE(std::string(e.what()).find("1024 agents"), std::string::npos) << e.what();
    }
    EXPECT_NE(test::MiniSchema(Schema()).Validate(Doc(f)), "") << "the schema accepts it";
  }
}

// FirstTooClose gives what the double loop it replaced gives: the first i with a closer
// earlier point, and the first such k.
std::optional<TooClose> BruteForce(const std::vector<Vec3>& p, double d_min) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t k = 0; k < i; ++k) {
      const double d = (p[i] - p[k]).norm();
      if (d < d_min) return TooClose{i, k, d};
    }
  }
  return std::nullopt;
}

TEST(Separation, MatchesTheDoubleLoopOnRandomPoints) {
  std::mt19937_64 rng(42);  // seeded: the same point sets every run
  int found = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 2 + trial % 60;
    const double box = 0.3 * (1 + trial % 12);  // from crowded (most sets fail) to sparse
    std::uniform_real_distribution<double> u(-box, box);
    std::vector<Vec3> p;
    for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), trial % 3 == 0 ? 0.0 : u(rng));
    const auto want = BruteForce(p, 0.3);
    const auto got = FirstTooClose(p, 0.3);
    ASSERT_EQ(got.has_value(), want.has_value()) << "trial " << trial;
    if (!want) continue;
    ++found;
    EXPECT_EQ(got->i, want->i) << "trial " << trial;
    EXPECT_EQ(got->k, want->k) << "trial " << trial;
    EXPECT_EQ(got->distance_m, want->distance_m);
  }
  EXPECT_GT(found, 100);  // both outcomes are exercised
  EXPECT_LT(found, 390);
  // Pairs just under and just over the distance, at every position relative to the cells.
  for (int i = -200; i <= 200; ++i) {
    const double x = 0.0137 * i;
    EXPECT_TRUE(FirstTooClose(std::vector<Vec3>{Vec3(x, 1, 2), Vec3(x + 0.29999, 1, 2)}, 0.3)) << x;
    EXPECT_TRUE(FirstTooClose(std::vector<Vec3>{Vec3(1, x, 2), Vec3(1, x - 0.29999, 2)}, 0.3)) << x;
    EXPECT_FALSE(FirstTooClose(std::vector<Vec3>{Vec3(2, 1, x), Vec3(2, 1, x + 0.30001)}, 0.3)) << x;
  }
  EXPECT_TRUE(FirstTooClose(std::vector<Vec3>{Vec3(1e4, -1e4, 5), Vec3(1e4 - 0.2, -1e4 + 0.1, 5)}, 0.3));
}

TEST(Separation, WorkIsLinearInTheNumberOfPoints) {
  // Slots of a 1024-agent grid at the tightest spacing allowed (0.3 m), as CheckGeometry sees
  // them: the leader first. A cell then holds at most a few points, so each point is compared
  // with at most 27 cells' worth; the double loop did n (n - 1) / 2 = 523776 comparisons.
  auto pairs = [](int n, double spacing) {
    std::vector<Vec3> p = {Vec3::Zero()};
    for (const Vec2& o : GridOffsets(n, spacing, GridDefaultColumns(n))) p.emplace_back(o.x(), o.y(), 0.0);
    std::size_t tested = 0;
    // 0.3 m less 1e-12: neighbours 0.3 m apart are 0.3 m less a rounding error.
    EXPECT_FALSE(FirstTooClose(p, 0.3 * (1 - 1e-12), &tested).has_value());
    return tested;
  };
  const std::size_t small = pairs(127, 0.3);
  const std::size_t large = pairs(1023, 0.3);
  RecordProperty("pairs_128", std::to_string(small));
  RecordProperty("pairs_1024", std::to_string(large));
  EXPECT_LE(large, 10u * 1024u) << large;                    // at most 10 per point (8 neighbours in a plane grid)
  EXPECT_LE(large, 9u * small) << small << " -> " << large;  // 8x the points, about 8x the work
  const std::vector<Vec2> rings = RingsOffsets(1023, 0.3);
  std::vector<Vec3> p = {Vec3::Zero()};
  for (const Vec2& o : rings) p.emplace_back(o.x(), o.y(), 0.0);
  std::size_t tested = 0;
  EXPECT_FALSE(FirstTooClose(p, 0.3 * (1 - 1e-12), &tested).has_value());
  EXPECT_LE(tested, 10u * 1024u) << tested;
  RecordProperty("pairs_rings_1024", std::to_string(tested));
}

// CPU time of the whole ParseMissionText of an explicit-slots document: 8x the agents (8x the
// text) must cost about 8x (measured 9-10x: the larger document leaves the L1 cache), not the
// 64x of a quadratic term (the double loop did 0.5 M distance evaluations per check at 1024
// agents). The thread's CPU time, not the wall clock: a test that shares the machine (the
// suite runs unit tests at idle priority beside the integration tests) is preempted, and a
// wall-clock ratio of 16.4 was once measured; min of 7 runs, and a bound of 16x. The grid preset's
// text does not grow with the agents, so its per-follower work is counted above instead.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double BestParseSeconds(const std::string& text) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < 7; ++r) {
    const double t0 = ThreadCpuSeconds();
    const Mission m = ParseMissionText(text);
    const double t1 = ThreadCpuSeconds();
    EXPECT_FALSE(m.slots.empty());
    best = std::min(best, t1 - t0);
  }
  return best;
}

TEST(MissionLimits, ParseTimeIsLinearInTheAgents) {
  const double t128 = BestParseSeconds(SlotsMissionText(127));
  const double t1024 = BestParseSeconds(SlotsMissionText(1023));
  RecordProperty("t128_s", std::to_string(t128));
  RecordProperty("t1024_s", std::to_string(t1024));
  EXPECT_LE(t1024, 16.0 * t128) << t128 << " s -> " << t1024 << " s";
}

}  // namespace
}  // namespace swarm::core
