// The mission format, version 1: parsing and validation (no I/O; the caller reads the file).
// JSON Schema: docs/mission.schema.json. Errors name the JSON path and the rule broken.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/controller.hpp"
#include "swarm/core/enum_names.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/core/trajectory.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

inline constexpr int kMaxAgents = 1024;    ///< leader + followers, per mission
inline constexpr int kMaxAgentId = 65535;  ///< agent ids are 0 .. kMaxAgentId
inline constexpr int kMaxWaypoints = 10000;
inline constexpr double kMaxCoordinate_m = 1e4;  ///< |every position coordinate| limit
/// Default of the mission's safety.min_separation_m: between slots, between start points, and
/// along every planned formation transition (MATH.md §7 "Formation changes").
inline constexpr double kMinSeparation_m = 0.5;
inline constexpr std::size_t kMaxMissionTextBytes = std::size_t{4} << 20;  ///< ParseMissionText
/// ParseMissionText: JSON values (scalars, arrays and objects) in one text. The effective
/// mission (ToJson) with kMaxWaypoints waypoints and kMaxAgents agents has about 70300.
inline constexpr std::size_t kMaxMissionValues = 200000;

enum class LeaderLossPolicy : std::uint8_t { kHover, kLand, kPromote };
/// The names of LeaderLossPolicy in the mission format (docs/missions.md).
inline constexpr EnumName<LeaderLossPolicy> kLeaderLossPolicyNames[] = {
    {"hover", LeaderLossPolicy::kHover}, {"land", LeaderLossPolicy::kLand}, {"promote", LeaderLossPolicy::kPromote}};
enum class FormationLawType : std::uint8_t { kIsmc, kSlot };
/// The names of FormationLawType in the mission format (docs/missions.md).
inline constexpr EnumName<FormationLawType> kFormationLawNames[] = {{"ismc", FormationLawType::kIsmc},
                                                                    {"slot", FormationLawType::kSlot}};
/// The frame the slot offsets are given in (MATH.md §7 "The formation frame"): the leader's
/// measured yaw (the paper, 7.2), the yaw of the mission's reference trajectory, or world axes.
enum class FormationFrame : std::uint8_t { kLeader, kReference, kWorld };
/// The names of FormationFrame in the mission format (docs/missions.md).
inline constexpr EnumName<FormationFrame> kFormationFrameNames[] = {
    {"leader", FormationFrame::kLeader}, {"reference", FormationFrame::kReference}, {"world", FormationFrame::kWorld}};

std::string_view ToString(LeaderLossPolicy p);
std::string_view ToString(FormationLawType f);
/// How a formation event gives its slots to the followers (MATH.md §7 "Formation changes"):
/// minimal sum of squared travel distances, or the ids the new slots name.
enum class FormationAssign : std::uint8_t { kOptimal, kIds };
/// The names of FormationAssign in the mission format (docs/missions.md).
inline constexpr EnumName<FormationAssign> kFormationAssignNames[] = {{"optimal", FormationAssign::kOptimal},
                                                                      {"ids", FormationAssign::kIds}};
std::string_view ToString(FormationFrame f);
std::string_view ToString(FormationAssign a);

/// One follower's place in the formation: an offset in the formation frame (7.2; the leader's
/// yaw frame unless Mission::formation_frame says otherwise).
struct SlotSpec {
  int id = 1;                    ///< agent id flying this slot
  Vec2 offset_m = Vec2::Zero();  ///< lambda^d = [lambda cos phi, lambda sin phi]
  double dz_m = 0.0;             ///< height offset relative to the leader
  std::optional<Vec3> start_m;   ///< default: MATH.md §8 (ParseMission always fills it)
};

/// Formation-law gains, MATH.md §7 (not in the paper).
struct FormationGains {
  double k_f_1_s = 1.0;
  double L_m_s = 0.2;
  double delta_f = 0.05;
  double leader_filter_tau_s = 0.1;  ///< low-pass of the leader's yaw and yaw rate
};

/// Plant parameter uncertainty: each agent's true mass and inertias are scaled by
/// (1 + u), u uniform in [-fraction, fraction], seeded by (seed, agent id). Controllers keep
/// the nominal values.
struct UncertaintySpec {
  double mass_fraction = 0.0;
  double inertia_fraction = 0.0;
  std::uint64_t seed = 1;
};

/// A timed formation change (mission key "events"): from at_s on, every follower's slot moves
/// from its previous offset to the one in `slots` along a minimum-jerk path of transition_s.
/// `slots` carry the resolved ids (after the optimal assignment); start_m is unused.
struct FormationEvent {
  double at_s = 0.0;
  std::vector<SlotSpec> slots;
  double transition_s = 0.0;  ///< always filled in (default: the shortest within authority)
  FormationAssign assign = FormationAssign::kOptimal;
};

/// Mission key "safety.avoidance": the in-flight safety filter (MATH.md §11 "Keeping agents
/// apart"). Off by default: the paper's missions and every mission without it fly unchanged.
struct AvoidanceSpec {
  bool enabled = false;
  double radius_m = 3.0;   ///< neighbours within this distance are constrained against
  int max_neighbors = 12;  ///< the nearest this many (at most SafetyFilter::kMaxNeighbors)
};

/// Mission key "safety.geofence": an axis-aligned box every agent stays inside (the same
/// filter, MATH.md §11 "The geofence"). Present means enabled.
struct GeofenceSpec {
  bool enabled = false;
  Vec3 min_m = Vec3::Zero();
  Vec3 max_m = Vec3::Zero();
};

/// Mission key "safety".
struct SafetySpec {
  double min_separation_m = kMinSeparation_m;  ///< slots, start points and planned transitions
  AvoidanceSpec avoidance{};
  GeofenceSpec geofence{};
  /// Whether agents run the safety filter at all (avoidance or a geofence).
  [[nodiscard]] bool filter_on() const { return avoidance.enabled || geofence.enabled; }
};

/// Something the parser accepted but a user should know (MissionWarning::code): with avoidance
/// on, a planned transition whose straight paths conflict ("transition_conflict") is flown and
/// resolved by the safety filter. Not part of the mission's JSON.
struct MissionWarning {
  std::string path;  ///< JSON pointer of the value concerned
  std::string code;
  std::string message;
};

struct Mission {
  int version = 1;
  std::string name = "mission";
  std::string description;
  double duration_s = 30.0;
  double steady_from_s = 15.0;  ///< start of the steady-state metric window (default duration/2)
  int leader_id = 0;
  Vec3 leader_start_m = Vec3::Zero();
  TrajectorySpec trajectory{};
  std::vector<SlotSpec> slots;  ///< in slot order (the promotion rank)
  FormationLawType formation_law = FormationLawType::kIsmc;
  FormationFrame formation_frame = FormationFrame::kLeader;
  FormationGains formation_gains{};
  ControllerConfig controller{};
  WindParams wind{};
  UncertaintySpec uncertainty{};
  LeaderLossPolicy on_leader_loss = LeaderLossPolicy::kHover;
  SafetySpec safety{};
  std::vector<FormationEvent> events;  ///< in time order, transitions do not overlap
  /// What the parser accepted with a warning (not serialized; ParseMission fills it).
  std::vector<MissionWarning> warnings;

  /// Start position of a follower: explicit start_m, else initial slot + (-1, -1, 0) (MATH §8).
  [[nodiscard]] Vec3 FollowerStart(const SlotSpec& slot) const;
  /// Start position of any agent in the mission; throws std::out_of_range for an unknown id.
  [[nodiscard]] Vec3 StartOf(int agent_id) const;
  /// Leader id followed by the slot ids in slot order.
  [[nodiscard]] std::vector<int> AgentIds() const;
  /// The slot flown by agent_id, or nullptr (the leader has none).
  [[nodiscard]] const SlotSpec* SlotOf(int agent_id) const;
};

/// Bad user input: `path` is a JSON pointer ("/formation/slots/1/id"), `rule` a short
/// machine-readable name ("unknown_key", "wrong_type", "not_finite", "out_of_range",
/// "duplicate_id", "too_many_agents", "unknown_value", "missing", "invalid_json", ...).
class MissionError : public std::runtime_error {
 public:
  MissionError(std::string path, std::string rule, const std::string& message);
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const std::string& rule() const { return rule_; }

 private:
  std::string path_;
  std::string rule_;
};

/// Parses and validates a version-1 mission. Throws MissionError; never returns a partially
/// valid mission. Presets are expanded, steady_from_s and every slot's start_m are filled in.
Mission ParseMission(const nlohmann::json& doc);
/// Same, from JSON text (syntax errors become rule "invalid_json" at path ""). Also rejects
/// what a parsed document can no longer show: repeated keys ("duplicate_key"), numbers that
/// overflow a double ("not_finite"), nesting deeper than 64 ("invalid_json"), and, while
/// parsing (time and memory linear in the text, bounded by these limits): texts over
/// kMaxMissionTextBytes or with more than kMaxMissionValues values ("too_large"), arrays of
/// more than kMaxWaypoints elements (the rule ParseMission gives that array:
/// "too_many_agents" for slots and follower_ids, "out_of_range" for waypoints; else
/// "too_large").
Mission ParseMissionText(std::string_view text);
/// The effective mission with every default filled in; ParseMission(ToJson(m)) == m.
nlohmann::json ToJson(const Mission& m);

/// Exact equality of every field (doubles compared with ==; slot starts compared through
/// FollowerStart, so an unset start_m equals its default). For round-trip tests.
bool operator==(const Mission& a, const Mission& b);

/// The keys the parser accepts in one kind of JSON object. `object` is a name used as a
/// `$defs` entry in docs/mission.schema.json ("mission" is the root object), e.g. "leader",
/// "trajectory_spiral", "formation_preset_line", "slot", "gusts". Empty for an unknown name.
/// Lets tests keep the schema and the parser in sync.
std::span<const std::string_view> MissionKeys(std::string_view object);
/// Every name MissionKeys knows.
std::span<const std::string_view> MissionObjectNames();

}  // namespace swarm::core
