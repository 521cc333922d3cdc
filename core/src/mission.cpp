// Mission format version 1: parsing, validation, presets, effective JSON. docs/missions.md
// documents every key; docs/mission.schema.json is the schema (kept in sync by a test through
// MissionKeys). Bad input throws MissionError naming the JSON path (STYLE.md 6, 8).
#include "swarm/core/mission.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>

namespace swarm::core {

std::string_view ToString(LeaderLossPolicy p) {
  switch (p) {
    case LeaderLossPolicy::kHover:
      return "hover";
    case LeaderLossPolicy::kLand:
      return "land";
    case LeaderLossPolicy::kPromote:
      return "promote";
  }
  return "unknown";
}

std::string_view ToString(FormationLawType f) {
  switch (f) {
    case FormationLawType::kIsmc:
      return "ismc";
    case FormationLawType::kSlot:
      return "slot";
  }
  return "unknown";
}

MissionError::MissionError(std::string path, std::string rule, const std::string& message)
    : std::runtime_error(message), path_(std::move(path)), rule_(std::move(rule)) {}

Vec3 Mission::FollowerStart(const SlotSpec& slot) const {
  if (slot.start_m) return *slot.start_m;
  // MATH.md §8: initial slot (leader start, psi_L = 0) + (-1, -1, 0) m.
  return leader_start_m + Vec3(slot.offset_m.x(), slot.offset_m.y(), slot.dz_m) +
         Vec3(-1.0, -1.0, 0.0);
}

Vec3 Mission::StartOf(int agent_id) const {
  if (agent_id == leader_id) return leader_start_m;
  if (const SlotSpec* s = SlotOf(agent_id)) return FollowerStart(*s);
  throw std::out_of_range("mission \"" + name + "\" has no agent " + std::to_string(agent_id));
}

std::vector<int> Mission::AgentIds() const {
  std::vector<int> ids;
  ids.reserve(slots.size() + 1);
  ids.push_back(leader_id);
  for (const SlotSpec& s : slots) ids.push_back(s.id);
  return ids;
}

const SlotSpec* Mission::SlotOf(int agent_id) const {
  for (const SlotSpec& s : slots) {
    if (s.id == agent_id) return &s;
  }
  return nullptr;
}

namespace {

using nlohmann::json;
using Keys = std::span<const std::string_view>;

constexpr int kMaxId = 65535;
constexpr int kMaxDepth = 64;
constexpr std::size_t kMaxNameBytes = 64;
constexpr std::size_t kMaxDescriptionBytes = 4096;
constexpr double kMaxDuration_s = 3600.0;
constexpr double kMaxSpeed_m_s = 50.0;
constexpr double kMaxAngularRate_rad_s = 20.0;
constexpr double kMinWaypointGap_s = 1e-3;  // one control period
constexpr double kTwoPi = 2.0 * kPi;

// ---- key tables (names match the $defs of docs/mission.schema.json) -------------------------

constexpr std::string_view kMissionKeys[] = {
    "$schema",       "version",     "name",          "description", "duration_s",
    "steady_from_s", "leader",      "trajectory",    "formation",   "controller",
    "wind",          "uncertainty", "on_leader_loss"};
constexpr std::string_view kLeaderKeys[] = {"id", "start_m"};
constexpr std::string_view kSpiralKeys[] = {"type", "center_m", "radius_m", "angular_rate_rad_s",
                                            "climb_rate_m_s"};
constexpr std::string_view kSPathKeys[] = {
    "type", "center_m", "radius_m", "angular_rate_rad_s", "climb_rate_m_s", "forward_rate_m_s"};
constexpr std::string_view kLineKeys[] = {"type", "start_m", "velocity_m_s"};
constexpr std::string_view kCircleKeys[] = {"type", "center_m", "radius_m", "angular_rate_rad_s"};
constexpr std::string_view kHoverKeys[] = {"type", "center_m"};
constexpr std::string_view kWaypointsKeys[] = {"type", "waypoints"};
constexpr std::string_view kWaypointKeys[] = {"t_s", "p_m"};
constexpr std::string_view kFormationSlotsKeys[] = {"law", "gains", "slots"};
constexpr std::string_view kPresetKeys[] = {"law",       "gains",        "preset",
                                            "spacing_m", "follower_ids", "count"};
constexpr std::string_view kPresetAngleKeys[] = {"law",          "gains", "preset",   "spacing_m",
                                                 "follower_ids", "count", "angle_rad"};
constexpr std::string_view kSlotKeys[] = {"id",       "distance_m", "angle_rad",
                                          "offset_m", "dz_m",       "start_m"};
constexpr std::string_view kFormationGainsKeys[] = {"k_f_1_s", "L_m_s", "delta_f",
                                                    "leader_filter_tau_s"};
constexpr std::string_view kControllerKeys[] = {"type", "switching", "gains", "gain_scale"};
constexpr std::string_view kWindKeys[] = {"model",     "amplitude_m_s", "frequency_rad_s",
                                          "phase_rad", "rho_cd_a_kg_m", "gusts"};
constexpr std::string_view kGustsKeys[] = {"stddev_m_s", "tau_s", "seed"};
constexpr std::string_view kUncertaintyKeys[] = {"mass_fraction", "inertia_fraction", "seed"};

struct NamedKeys {
  std::string_view name;
  Keys keys;
};
const std::array<NamedKeys, 21> kObjects = {{
    {"mission", kMissionKeys},
    {"leader", kLeaderKeys},
    {"trajectory_spiral", kSpiralKeys},
    {"trajectory_s_path", kSPathKeys},
    {"trajectory_line", kLineKeys},
    {"trajectory_circle", kCircleKeys},
    {"trajectory_figure_eight", kCircleKeys},
    {"trajectory_hover", kHoverKeys},
    {"trajectory_waypoints", kWaypointsKeys},
    {"waypoint", kWaypointKeys},
    {"formation_slots", kFormationSlotsKeys},
    {"formation_preset_triangle", kPresetKeys},
    {"formation_preset_line", kPresetAngleKeys},
    {"formation_preset_v", kPresetAngleKeys},
    {"formation_preset_ring", kPresetKeys},
    {"slot", kSlotKeys},
    {"formation_gains", kFormationGainsKeys},
    {"controller", kControllerKeys},
    {"wind", kWindKeys},
    {"gusts", kGustsKeys},
    {"uncertainty", kUncertaintyKeys},
}};
const std::array<std::string_view, 21> kObjectNames = [] {
  std::array<std::string_view, 21> n{};
  for (std::size_t i = 0; i < kObjects.size(); ++i) n[i] = kObjects[i].name;
  return n;
}();

// ---- string tables for enums (own tables: ToString(ControllerType) lives elsewhere) ---------

template <typename E>
struct EnumName {
  std::string_view name;
  E value;
};

enum class Preset : std::uint8_t { kTriangle, kLine, kV, kRing };

constexpr EnumName<TrajectoryType> kTrajectoryTypes[] = {
    {"spiral", TrajectoryType::kSpiral},
    {"s_path", TrajectoryType::kSPath},
    {"line", TrajectoryType::kLine},
    {"circle", TrajectoryType::kCircle},
    {"figure_eight", TrajectoryType::kFigureEight},
    {"hover", TrajectoryType::kHover},
    {"waypoints", TrajectoryType::kWaypoints}};
constexpr EnumName<ControllerType> kControllerTypes[] = {{"ntstsmc", ControllerType::kNtst},
                                                         {"stsmc", ControllerType::kSt},
                                                         {"ntsmc", ControllerType::kNtsm},
                                                         {"smc", ControllerType::kSmc}};
constexpr EnumName<Switching> kSwitchings[] = {
    {"sign", Switching::kSign}, {"sat", Switching::kSat}, {"tanh", Switching::kTanh}};
constexpr EnumName<GainSet> kGainSets[] = {{"paper", GainSet::kPaper}, {"tuned", GainSet::kTuned}};
constexpr EnumName<WindMode> kWindModes[] = {{"drag", WindMode::kDrag},
                                             {"velocity", WindMode::kVelocity},
                                             {"accel", WindMode::kAccel},
                                             {"none", WindMode::kNone}};
constexpr EnumName<LeaderLossPolicy> kPolicies[] = {{"hover", LeaderLossPolicy::kHover},
                                                    {"land", LeaderLossPolicy::kLand},
                                                    {"promote", LeaderLossPolicy::kPromote}};
constexpr EnumName<FormationLawType> kLaws[] = {{"ismc", FormationLawType::kIsmc},
                                                {"slot", FormationLawType::kSlot}};
constexpr EnumName<Preset> kPresets[] = {{"triangle", Preset::kTriangle},
                                         {"line", Preset::kLine},
                                         {"v", Preset::kV},
                                         {"ring", Preset::kRing}};

template <typename E, std::size_t N>
std::string_view NameOf(const EnumName<E> (&table)[N], E value) {
  for (const auto& e : table) {
    if (e.value == value) return e.name;
  }
  return "unknown";
}

// ---- messages ----------------------------------------------------------------------------------

// Four significant digits, for computed quantities in messages.
std::string Approx(double x) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.4g", x);
  return buf.data();
}

std::string Quote(std::string_view s) { return "\"" + std::string(s) + "\""; }

std::string Where(const std::string& path) { return path.empty() ? "(root)" : path; }

[[noreturn]] void Fail(const std::string& path, const char* rule, const std::string& detail) {
  throw MissionError(path, rule, "mission " + Where(path) + ": " + detail);
}

// JSON pointer (RFC 6901) of a member / element.
std::string Child(const std::string& path, std::string_view key) {
  std::string out = path + "/";
  for (char ch : key) {
    if (ch == '~') {
      out += "~0";
    } else if (ch == '/') {
      out += "~1";
    } else {
      out += ch;
    }
  }
  return out;
}
std::string Child(const std::string& path, std::size_t index) {
  return path + "/" + std::to_string(index);
}

std::string Short(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

// "a string ("abc")", "an array of 4 elements", ...
std::string Describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array of " + std::to_string(v.size()) + " element" + (v.size() == 1 ? "" : "s");
    case json::value_t::string:
      return "a string (" + Short(v) + ")";
    case json::value_t::boolean:
      return "a boolean (" + Short(v) + ")";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number (" + Short(v) + ")";
    case json::value_t::binary:
    case json::value_t::discarded:
      break;
  }
  return "an unsupported value";
}

std::string Join(Keys keys) {
  std::string out;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (i > 0) out += ", ";
    out += Quote(keys[i]);
  }
  return out;
}

// Shortest text that reads back as x; integral values without ".0".
std::string Num(double x) {
  if (std::isfinite(x) && x == std::floor(x) && std::abs(x) < 1e15) {
    return std::to_string(static_cast<long long>(x));
  }
  return json(x).dump();
}

// ---- typed readers
// -------------------------------------------------------------------------------

struct Range {
  double lo;
  double hi;
  bool lo_open = false;
  bool hi_open = false;
  [[nodiscard]] bool Contains(double x) const {
    return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  [[nodiscard]] std::string Text() const {
    return std::string(lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) + (hi_open ? ")" : "]");
  }
};

constexpr Range kCoordRange{-kMaxCoordinate_m, kMaxCoordinate_m};

double ReadNumber(const json& v, const std::string& path, const Range& r) {
  if (!v.is_number()) Fail(path, "wrong_type", "expected a number, found " + Describe(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected a finite number, found " + Num(x));
  if (!r.Contains(x)) {
    Fail(path, "out_of_range", "expected a number in " + r.Text() + ", found " + Short(v));
  }
  return x;
}

// Integers: JSON integers, or floats with an integral value (2.0), as JSON Schema's "integer".
std::int64_t ReadInteger(const json& v, const std::string& path, std::int64_t lo, std::int64_t hi) {
  const std::string want = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v.is_number()) Fail(path, "wrong_type", "expected " + want + ", found " + Describe(v));
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(hi)) {
      Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    }
    return static_cast<std::int64_t>(u);
  }
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if (i < lo || i > hi) Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    return i;
  }
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected " + want + ", found " + Num(x));
  if (x != std::floor(x)) Fail(path, "wrong_type", "expected " + want + ", found " + Short(v));
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
    Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
  }
  return static_cast<std::int64_t>(x);
}

std::uint64_t ReadSeed(const json& v, const std::string& path) {
  const std::string want = "an integer in [0, 18446744073709551615]";
  if (!v.is_number()) Fail(path, "wrong_type", "expected " + want + ", found " + Describe(v));
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if (i < 0) Fail(path, "out_of_range", "expected " + want + ", found " + Short(v));
    return static_cast<std::uint64_t>(i);
  }
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not_finite", "expected " + want + ", found " + Num(x));
  if (x != std::floor(x)) Fail(path, "wrong_type", "expected " + want + ", found " + Short(v));
  // Floats are exact integers only up to 2^53.
  if (x < 0.0 || x > 9007199254740992.0) {
    Fail(path, "out_of_range",
         "expected " + want + " (above 2^53 write it as an integer, not a float), found " +
             Short(v));
  }
  return static_cast<std::uint64_t>(x);
}

int ReadId(const json& v, const std::string& path) {
  return static_cast<int>(ReadInteger(v, path, 0, kMaxId));
}

const std::string& ReadString(const json& v, const std::string& path) {
  if (!v.is_string()) Fail(path, "wrong_type", "expected a string, found " + Describe(v));
  return v.get_ref<const std::string&>();
}

// An array of exactly 3 coordinates, each in kCoordRange.
Vec3 ReadVec3(const json& v, const std::string& path, const Range& r) {
  if (!v.is_array() || v.size() != 3) {
    Fail(path, "wrong_type", "expected an array of 3 numbers, found " + Describe(v));
  }
  Vec3 out;
  for (std::size_t i = 0; i < 3; ++i) {
    out[static_cast<Eigen::Index>(i)] = ReadNumber(v[i], Child(path, i), r);
  }
  return out;
}

template <typename E, std::size_t N>
E ReadEnum(const json& v, const std::string& path, const EnumName<E> (&table)[N]) {
  std::string allowed;
  for (std::size_t i = 0; i < N; ++i) allowed += (i > 0 ? ", " : "") + Quote(table[i].name);
  if (!v.is_string()) {
    Fail(path, "wrong_type", "expected one of " + allowed + ", found " + Describe(v));
  }
  const auto& s = v.get_ref<const std::string&>();
  for (const auto& e : table) {
    if (e.name == s) return e.value;
  }
  Fail(path, "unknown_value", "unknown value " + Short(v) + "; allowed: " + allowed);
}

// An object whose keys are checked against `allowed` on construction.
class Obj {
 public:
  Obj(const json& j, std::string path, Keys allowed, std::string_view what)
      : j_(j), path_(std::move(path)) {
    if (!j.is_object()) {
      Fail(path_, "wrong_type",
           "expected " + std::string(what) + " (an object), found " + Describe(j));
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end()) {
        Fail(Child(path_, it.key()), "unknown_key",
             "unknown key " + Quote(it.key()) + " in " + std::string(what) +
                 "; allowed keys: " + Join(allowed));
      }
    }
  }

  [[nodiscard]] const json* Get(std::string_view key) const {
    const auto it = j_.find(std::string(key));
    return it == j_.end() ? nullptr : &*it;
  }
  [[nodiscard]] bool Has(std::string_view key) const { return Get(key) != nullptr; }
  [[nodiscard]] std::string PathOf(std::string_view key) const { return Child(path_, key); }
  [[nodiscard]] const std::string& path() const { return path_; }

  const json& Require(std::string_view key, const std::string& what) const {
    const json* v = Get(key);
    if (v == nullptr) {
      Fail(PathOf(key), "missing", "required key " + Quote(key) + " (" + what + ") is missing");
    }
    return *v;
  }

  void Number(std::string_view key, double& out, const Range& r) const {
    if (const json* v = Get(key)) out = ReadNumber(*v, PathOf(key), r);
  }
  void Vector3(std::string_view key, Vec3& out, const Range& r = kCoordRange) const {
    if (const json* v = Get(key)) out = ReadVec3(*v, PathOf(key), r);
  }
  void Seed(std::string_view key, std::uint64_t& out) const {
    if (const json* v = Get(key)) out = ReadSeed(*v, PathOf(key));
  }
  template <typename E, std::size_t N>
  void Enum(std::string_view key, E& out, const EnumName<E> (&table)[N]) const {
    if (const json* v = Get(key)) out = ReadEnum(*v, PathOf(key), table);
  }

 private:
  const json& j_;
  std::string path_;
};

// ---- sections
// -------------------------------------------------------------------------------------

Keys TrajectoryKeys(TrajectoryType t) {
  switch (t) {
    case TrajectoryType::kSpiral:
      return kSpiralKeys;
    case TrajectoryType::kSPath:
      return kSPathKeys;
    case TrajectoryType::kLine:
      return kLineKeys;
    case TrajectoryType::kCircle:
    case TrajectoryType::kFigureEight:
      return kCircleKeys;
    case TrajectoryType::kHover:
      return kHoverKeys;
    case TrajectoryType::kWaypoints:
      return kWaypointsKeys;
  }
  return kHoverKeys;
}

void ParseWaypoints(const Obj& o, TrajectorySpec& spec) {
  const json& arr = o.Require("waypoints", "an array of {\"t_s\", \"p_m\"}");
  const std::string path = o.PathOf("waypoints");
  if (!arr.is_array()) {
    Fail(path, "wrong_type", "expected an array of waypoints, found " + Describe(arr));
  }
  // Sizes first, before any element is looked at.
  if (arr.size() < 2 || arr.size() > static_cast<std::size_t>(kMaxWaypoints)) {
    Fail(path, "out_of_range",
         "expected 2 to " + std::to_string(kMaxWaypoints) + " waypoints, found " +
             std::to_string(arr.size()));
  }
  spec.waypoints.reserve(arr.size());
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const Obj w(arr[i], Child(path, i), kWaypointKeys, "a waypoint");
    Waypoint wp;
    wp.t_s = ReadNumber(w.Require("t_s", "time in s"), w.PathOf("t_s"), {0.0, kMaxDuration_s});
    wp.p_m = ReadVec3(w.Require("p_m", "position [x, y, z] in m"), w.PathOf("p_m"), kCoordRange);
    if (i > 0 && !(wp.t_s >= spec.waypoints.back().t_s + kMinWaypointGap_s)) {
      Fail(w.PathOf("t_s"), "out_of_range",
           "waypoint times must increase strictly, by at least " + Num(kMinWaypointGap_s) +
               " s; found " + Num(wp.t_s) + " after " + Num(spec.waypoints.back().t_s));
    }
    spec.waypoints.push_back(wp);
  }
}

// Largest |coordinate| the reference reaches on [0, T] (bounds, not exact for the periodic
// terms), so an absurd path is rejected at load time.
double TrajectoryExtent(const TrajectorySpec& s, double T) {
  const Vec3& c = s.center_m;
  const double r = s.radius_m;
  switch (s.type) {
    case TrajectoryType::kSpiral:
      return std::max({std::abs(c.x()) + r, std::abs(c.y()) + r, std::abs(c.z()),
                       std::abs(c.z() + s.climb_rate_m_s * T)});
    case TrajectoryType::kSPath:
      return std::max({std::abs(c.x()), std::abs(c.x() + s.forward_rate_m_s * T),
                       std::abs(c.y()) + r, std::abs(c.z()),
                       std::abs(c.z() + s.climb_rate_m_s * T)});
    case TrajectoryType::kLine:
      return std::max(s.start_m.cwiseAbs().maxCoeff(),
                      (s.start_m + s.velocity_m_s * T).cwiseAbs().maxCoeff());
    case TrajectoryType::kCircle:
    case TrajectoryType::kFigureEight:
      return std::max({std::abs(c.x()) + r, std::abs(c.y()) + r, std::abs(c.z())});
    case TrajectoryType::kHover:
    case TrajectoryType::kWaypoints:
      return 0.0;  // every point was range-checked
  }
  return 0.0;
}

TrajectorySpec ParseTrajectory(const json& j, const std::string& path, double duration_s) {
  if (!j.is_object()) {
    Fail(path, "wrong_type", "expected the trajectory (an object), found " + Describe(j));
  }
  TrajectorySpec spec;
  const auto type_it = j.find("type");
  if (type_it == j.end()) {
    std::string allowed;
    for (const auto& e : kTrajectoryTypes) allowed += (allowed.empty() ? "" : ", ") + Quote(e.name);
    Fail(Child(path, "type"), "missing",
         "required key \"type\" (the trajectory type) is missing; allowed: " + allowed);
  }
  spec.type = ReadEnum(*type_it, Child(path, "type"), kTrajectoryTypes);
  const Obj o(j, path, TrajectoryKeys(spec.type),
              "a \"" + std::string(ToString(spec.type)) + "\" trajectory");
  const Range radius{0.0, kMaxCoordinate_m};
  const Range speed{-kMaxSpeed_m_s, kMaxSpeed_m_s};
  const Range rate{-kMaxAngularRate_rad_s, kMaxAngularRate_rad_s};
  o.Vector3("center_m", spec.center_m);
  o.Number("radius_m", spec.radius_m, radius);
  o.Number("angular_rate_rad_s", spec.angular_rate_rad_s, rate);
  o.Number("climb_rate_m_s", spec.climb_rate_m_s, speed);
  o.Number("forward_rate_m_s", spec.forward_rate_m_s, speed);
  o.Vector3("start_m", spec.start_m);
  o.Vector3("velocity_m_s", spec.velocity_m_s, speed);
  if (spec.type == TrajectoryType::kWaypoints) ParseWaypoints(o, spec);
  const double extent = TrajectoryExtent(spec, duration_s);
  if (extent > kMaxCoordinate_m) {
    Fail(path, "out_of_range",
         "the path reaches |coordinate| = " + Approx(extent) + " m within duration_s = " +
             Num(duration_s) + " s; allowed: at most " + Num(kMaxCoordinate_m) + " m");
  }
  return spec;
}

// Slot ids: unique, never the leader's, and at most kMaxAgents agents in total.
class IdSet {
 public:
  explicit IdSet(int leader_id) : leader_id_(leader_id) {}
  void Add(int id, const std::string& path) {
    if (id == leader_id_) {
      Fail(path, "duplicate_id",
           "follower id " + std::to_string(id) + " is the leader's id (/leader/id)");
    }
    const auto [it, inserted] = ids_.emplace(id, path);
    if (!inserted) {
      Fail(path, "duplicate_id", "id " + std::to_string(id) + " is already used at " + it->second);
    }
  }

 private:
  int leader_id_;
  std::map<int, std::string> ids_;
};

void CheckAgentCount(std::size_t followers, const std::string& path) {
  if (followers + 1 > static_cast<std::size_t>(kMaxAgents)) {
    Fail(path, "too_many_agents",
         "the leader and " + std::to_string(followers) + " followers exceed " +
             std::to_string(kMaxAgents) + " agents");
  }
}

SlotSpec ParseSlot(const json& j, const std::string& path, IdSet& ids) {
  const Obj o(j, path, kSlotKeys, "a slot");
  SlotSpec s;
  s.id = ReadId(o.Require("id", "the follower's agent id"), o.PathOf("id"));
  ids.Add(s.id, o.PathOf("id"));
  const bool polar = o.Has("distance_m") || o.Has("angle_rad");
  if (polar && o.Has("offset_m")) {
    Fail(path, "conflicting_keys",
         "give either \"distance_m\" + \"angle_rad\" or \"offset_m\", not both");
  }
  if (polar) {
    const double d = ReadNumber(o.Require("distance_m", "lambda in m"), o.PathOf("distance_m"),
                                {0.0, kMaxCoordinate_m, true, false});
    const double a =
        ReadNumber(o.Require("angle_rad", "phi in rad"), o.PathOf("angle_rad"), {-kTwoPi, kTwoPi});
    s.offset_m = Vec2(d * std::cos(a), d * std::sin(a));  // (7.2)
  } else if (const json* off = o.Get("offset_m")) {
    const std::string p = o.PathOf("offset_m");
    if (!off->is_array() || (off->size() != 2 && off->size() != 3)) {
      Fail(p, "wrong_type",
           "expected an array of 2 or 3 numbers ([x, y] or [x, y, dz]), found " + Describe(*off));
    }
    s.offset_m = Vec2(ReadNumber((*off)[0], Child(p, 0), kCoordRange),
                      ReadNumber((*off)[1], Child(p, 1), kCoordRange));
    if (off->size() == 3) {
      if (o.Has("dz_m")) {
        Fail(path, "conflicting_keys",
             "the height offset is given twice: as offset_m[2] and as \"dz_m\"");
      }
      s.dz_m = ReadNumber((*off)[2], Child(p, 2), kCoordRange);
    }
  } else {
    Fail(o.PathOf("offset_m"), "missing",
         "a slot needs \"offset_m\" or \"distance_m\" + \"angle_rad\"");
  }
  o.Number("dz_m", s.dz_m, kCoordRange);
  if (const json* st = o.Get("start_m"))
    s.start_m = ReadVec3(*st, o.PathOf("start_m"), kCoordRange);
  return s;
}

// Preset geometry, docs/missions.md "Presets". k is 1-based; n followers.
Vec2 PresetOffset(Preset p, int k, int n, double spacing, double angle) {
  const int row = (k + 1) / 2;  // ceil(k / 2)
  switch (p) {
    case Preset::kLine:
      return k * spacing * Vec2(std::cos(angle), std::sin(angle));
    case Preset::kTriangle: {
      const double a = (k % 2 == 1) ? kPi / 3.0 : 2.0 * kPi / 3.0;
      return row * spacing * Vec2(std::cos(a), std::sin(a));
    }
    case Preset::kV: {
      const double side = (k % 2 == 1) ? 1.0 : -1.0;
      return row * spacing * Vec2(-std::cos(angle), side * std::sin(angle));
    }
    case Preset::kRing: {
      const double a = 2.0 * kPi * (k - 1) / n;
      return spacing * Vec2(std::cos(a), std::sin(a));
    }
  }
  return Vec2::Zero();
}

struct FormationResult {
  std::vector<SlotSpec> slots;
  std::vector<std::string> slot_paths;  // where to point errors about each slot
};

FormationResult ParsePresetFormation(const Obj& o, Preset preset, int leader_id) {
  if (o.Has("follower_ids") && o.Has("count")) {
    Fail(o.path(), "conflicting_keys", "give either \"follower_ids\" or \"count\", not both");
  }
  double spacing = 2.0;
  o.Number("spacing_m", spacing, {0.0, kMaxCoordinate_m, true, false});
  double angle = preset == Preset::kV ? kPi / 6.0 : kPi / 3.0;
  if (preset == Preset::kLine) o.Number("angle_rad", angle, {-kTwoPi, kTwoPi});
  if (preset == Preset::kV) o.Number("angle_rad", angle, {0.0, kPi / 2.0, true, false});

  std::vector<int> ids;
  if (const json* f = o.Get("follower_ids")) {
    const std::string p = o.PathOf("follower_ids");
    if (!f->is_array()) Fail(p, "wrong_type", "expected an array of ids, found " + Describe(*f));
    CheckAgentCount(f->size(), p);  // before any element is parsed
    if (f->empty()) Fail(p, "out_of_range", "expected at least 1 follower id, found none");
    IdSet seen(leader_id);
    for (std::size_t i = 0; i < f->size(); ++i) {
      const int id = ReadId((*f)[i], Child(p, i));
      seen.Add(id, Child(p, i));
      ids.push_back(id);
    }
  } else if (const json* c = o.Get("count")) {
    const std::string p = o.PathOf("count");
    // Read as a wide integer so that 10^6 reports too_many_agents, not out_of_range.
    const std::int64_t n = ReadInteger(*c, p, 1, std::numeric_limits<std::int32_t>::max());
    CheckAgentCount(static_cast<std::size_t>(n), p);
    if (leader_id + n > kMaxId) {
      Fail(p, "out_of_range",
           "ids leader_id+1 .. leader_id+count reach " + std::to_string(leader_id + n) +
               ", above " + std::to_string(kMaxId) + "; give \"follower_ids\" instead");
    }
    for (int k = 1; k <= n; ++k) ids.push_back(leader_id + k);
  } else {
    Fail(o.PathOf("count"), "missing", "a preset formation needs \"count\" or \"follower_ids\"");
  }

  FormationResult out;
  const int n = static_cast<int>(ids.size());
  for (int k = 1; k <= n; ++k) {
    SlotSpec s;
    s.id = ids[static_cast<std::size_t>(k - 1)];
    s.offset_m = PresetOffset(preset, k, n, spacing, angle);
    if (s.offset_m.cwiseAbs().maxCoeff() > kMaxCoordinate_m) {
      Fail(o.PathOf("spacing_m"), "out_of_range",
           "follower " + std::to_string(k) + " of the preset would sit " +
               Approx(s.offset_m.norm()) + " m from the leader; offsets must stay within " +
               Num(kMaxCoordinate_m) + " m");
    }
    out.slots.push_back(s);
    out.slot_paths.push_back(o.path());
  }
  return out;
}

FormationResult ParseFormation(const json& j, const std::string& path, int leader_id, Mission& m) {
  if (!j.is_object()) {
    Fail(path, "wrong_type", "expected the formation (an object), found " + Describe(j));
  }
  if (j.contains("preset") && j.contains("slots")) {
    Fail(path, "conflicting_keys", "give either \"preset\" or \"slots\", not both");
  }
  FormationResult out;
  std::optional<Obj> o;
  if (j.contains("preset")) {
    const Preset preset = ReadEnum(j.at("preset"), Child(path, "preset"), kPresets);
    const bool has_angle = preset == Preset::kLine || preset == Preset::kV;
    o.emplace(j, path, has_angle ? Keys(kPresetAngleKeys) : Keys(kPresetKeys),
              "a \"" + std::string(NameOf(kPresets, preset)) + "\" preset formation");
    out = ParsePresetFormation(*o, preset, leader_id);
  } else {
    o.emplace(j, path, kFormationSlotsKeys, "the formation");
    const json& arr = o->Require("slots", "an array of slots, or give \"preset\" instead");
    const std::string p = o->PathOf("slots");
    if (!arr.is_array())
      Fail(p, "wrong_type", "expected an array of slots, found " + Describe(arr));
    CheckAgentCount(arr.size(), p);  // before any element is parsed
    IdSet ids(leader_id);
    for (std::size_t i = 0; i < arr.size(); ++i) {
      out.slots.push_back(ParseSlot(arr[i], Child(p, i), ids));
      out.slot_paths.push_back(Child(p, i));
    }
  }
  o->Enum("law", m.formation_law, kLaws);
  if (const json* g = o->Get("gains")) {
    const Obj go(*g, o->PathOf("gains"), kFormationGainsKeys, "the formation gains");
    FormationGains& fg = m.formation_gains;
    go.Number("k_f_1_s", fg.k_f_1_s, {0.0, 100.0, true, false});
    go.Number("L_m_s", fg.L_m_s, {0.0, 100.0});
    go.Number("delta_f", fg.delta_f, {0.0, 100.0, true, false});
    go.Number("leader_filter_tau_s", fg.leader_filter_tau_s, {0.0, 100.0, true, false});
  }
  return out;
}

// Slots apart from each other and from the leader; all start points apart.
void CheckGeometry(Mission& m, const std::vector<std::string>& slot_paths) {
  auto off3 = [](const SlotSpec& s) { return Vec3(s.offset_m.x(), s.offset_m.y(), s.dz_m); };
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    const Vec3 oi = off3(m.slots[i]);
    if (oi.norm() < kMinSeparation_m) {
      Fail(slot_paths[i], "slots_too_close",
           "the slot of agent " + std::to_string(m.slots[i].id) + " is " + Approx(oi.norm()) +
               " m from the leader; slots must be at least " + Num(kMinSeparation_m) + " m apart");
    }
    for (std::size_t k = 0; k < i; ++k) {
      const double d = (oi - off3(m.slots[k])).norm();
      if (d < kMinSeparation_m) {
        Fail(slot_paths[i], "slots_too_close",
             "the slots of agents " + std::to_string(m.slots[k].id) + " and " +
                 std::to_string(m.slots[i].id) + " are " + Approx(d) +
                 " m apart; slots must be at least " + Num(kMinSeparation_m) + " m apart");
      }
    }
  }
  // Resolve the start points (the effective mission always carries them).
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    const Vec3 start = m.FollowerStart(m.slots[i]);
    if (start.cwiseAbs().maxCoeff() > kMaxCoordinate_m) {
      Fail(slot_paths[i], "out_of_range",
           "the start point of agent " + std::to_string(m.slots[i].id) +
               " leaves |coordinate| <= " + Num(kMaxCoordinate_m) + " m");
    }
    m.slots[i].start_m = start;
  }
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    const Vec3& si = *m.slots[i].start_m;
    const std::string p = slot_paths[i];
    double d = (si - m.leader_start_m).norm();
    int other = m.leader_id;
    for (std::size_t k = 0; k < i && d >= kMinSeparation_m; ++k) {
      d = (si - *m.slots[k].start_m).norm();
      other = m.slots[k].id;
    }
    if (d < kMinSeparation_m) {
      Fail(p, "starts_too_close",
           "agents " + std::to_string(other) + " and " + std::to_string(m.slots[i].id) +
               " would start " + Approx(d) + " m apart; start points must be at least " +
               Num(kMinSeparation_m) + " m apart (set \"start_m\")");
    }
  }
}

bool ValidUtf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::type_error&) {
    return false;
  }
}

}  // namespace

std::span<const std::string_view> MissionKeys(std::string_view object) {
  for (const auto& o : kObjects) {
    if (o.name == object) return o.keys;
  }
  return {};
}

std::span<const std::string_view> MissionObjectNames() { return kObjectNames; }

Mission ParseMission(const json& doc) {
  if (!doc.is_object()) {
    Fail("", "wrong_type", "expected a mission (an object), found " + Describe(doc));
  }
  Mission m;
  // The version first: a newer document would otherwise fail on its new keys.
  {
    const auto it = doc.find("version");
    if (it == doc.end()) Fail("/version", "missing", "required key \"version\" is missing (use 1)");
    const std::int64_t v = ReadInteger(*it, "/version", std::numeric_limits<std::int32_t>::min(),
                                       std::numeric_limits<std::int32_t>::max());
    if (v != 1) {
      Fail("/version", "unsupported_version",
           "mission format version " + std::to_string(v) + " is not supported; allowed: 1");
    }
    m.version = 1;
  }
  const Obj top(doc, "", kMissionKeys, "the mission");
  if (const json* s = top.Get("$schema")) (void)ReadString(*s, "/$schema");
  if (const json* s = top.Get("name")) {
    const std::string& name = ReadString(*s, "/name");
    if (name.empty() || name.size() > kMaxNameBytes) {
      Fail("/name", "out_of_range",
           "expected 1 to " + std::to_string(kMaxNameBytes) + " characters, found " +
               std::to_string(name.size()));
    }
    const bool ok = std::all_of(name.begin(), name.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
             c == '-' || c == '_' || c == '.';
    });
    if (!ok || name.front() == '.') {
      Fail("/name", "invalid_characters",
           "expected letters, digits, '-', '_' and '.' (not first), found " + Short(*s) +
               "; put prose in \"description\"");
    }
    m.name = name;
  }
  if (const json* s = top.Get("description")) {
    const std::string& d = ReadString(*s, "/description");
    if (d.size() > kMaxDescriptionBytes) {
      Fail("/description", "out_of_range",
           "expected at most " + std::to_string(kMaxDescriptionBytes) + " bytes, found " +
               std::to_string(d.size()));
    }
    if (!ValidUtf8(d)) Fail("/description", "invalid_characters", "expected valid UTF-8 text");
    m.description = d;
  }
  m.duration_s = ReadNumber(top.Require("duration_s", "mission length in s"), "/duration_s",
                            {0.0, kMaxDuration_s, true, false});
  m.steady_from_s = m.duration_s / 2.0;
  top.Number("steady_from_s", m.steady_from_s, {0.0, m.duration_s, false, true});

  if (const json* l = top.Get("leader")) {
    const Obj lo(*l, "/leader", kLeaderKeys, "the leader");
    if (const json* id = lo.Get("id")) m.leader_id = ReadId(*id, "/leader/id");
    lo.Vector3("start_m", m.leader_start_m);
  }

  m.trajectory =
      ParseTrajectory(top.Require("trajectory", "the leader's path"), "/trajectory", m.duration_s);

  std::vector<std::string> slot_paths;
  if (const json* f = top.Get("formation")) {
    FormationResult fr = ParseFormation(*f, "/formation", m.leader_id, m);
    m.slots = std::move(fr.slots);
    slot_paths = std::move(fr.slot_paths);
  }

  if (const json* c = top.Get("controller")) {
    const Obj co(*c, "/controller", kControllerKeys, "the controller");
    co.Enum("type", m.controller.type, kControllerTypes);
    co.Enum("switching", m.controller.switching, kSwitchings);
    co.Enum("gains", m.controller.gains, kGainSets);
    co.Number("gain_scale", m.controller.gain_scale, {0.0, 10.0, true, false});
  }
  if (const json* w = top.Get("wind")) {
    const Obj wo(*w, "/wind", kWindKeys, "the wind");
    WindParams& wp = m.wind;
    wo.Enum("model", wp.mode, kWindModes);
    wo.Number("amplitude_m_s", wp.amplitude_m_s, {0.0, kMaxSpeed_m_s});
    wo.Number("frequency_rad_s", wp.frequency_rad_s, {0.0, 100.0});
    wo.Number("phase_rad", wp.phase_rad, {-kTwoPi, kTwoPi});
    wo.Number("rho_cd_a_kg_m", wp.rho_cd_a_kg_m, {0.0, 10.0});
    if (const json* g = wo.Get("gusts")) {
      const Obj go(*g, "/wind/gusts", kGustsKeys, "the gusts");
      go.Number("stddev_m_s", wp.gust_stddev_m_s, {0.0, kMaxSpeed_m_s});
      go.Number("tau_s", wp.gust_tau_s, {0.0, kMaxDuration_s, true, false});
      go.Seed("seed", wp.gust_seed);
    }
  }
  if (const json* u = top.Get("uncertainty")) {
    const Obj uo(*u, "/uncertainty", kUncertaintyKeys, "the uncertainty");
    uo.Number("mass_fraction", m.uncertainty.mass_fraction, {0.0, 0.5});
    uo.Number("inertia_fraction", m.uncertainty.inertia_fraction, {0.0, 0.5});
    uo.Seed("seed", m.uncertainty.seed);
  }
  top.Enum("on_leader_loss", m.on_leader_loss, kPolicies);

  CheckGeometry(m, slot_paths);
  return m;
}

namespace {

// Builds the document from nlohmann's SAX events and checks, in the same single pass, what a
// parsed document can no longer show (repeated keys, number overflow, nesting depth). Linear
// in the text: nlohmann's callback parser (json::parse with a parser_callback_t) scans the
// parent container on every object_end, which made an array of n objects cost O(n^2)
// (40000 slots took 1.4 s, 10^6 would take minutes; a mission from the wire must not stall an
// agent). JSON pointers are built only for an error.
class TextParser {
 public:
  json Take() { return std::move(root_); }

  bool null() { return Put(json(nullptr)); }
  bool boolean(bool b) { return Put(json(b)); }
  bool number_integer(json::number_integer_t v) { return Put(json(v)); }
  bool number_unsigned(json::number_unsigned_t v) { return Put(json(v)); }
  bool number_float(json::number_float_t v, const json::string_t& /*text*/) { return Put(json(v)); }
  bool string(json::string_t& v) { return Put(json(std::move(v))); }
  bool binary(json::binary_t& v) { return Put(json::binary(std::move(v))); }  // not in JSON text
  bool start_object(std::size_t /*size*/) { return Open(json::value_t::object); }
  bool start_array(std::size_t /*size*/) { return Open(json::value_t::array); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }
  bool key(json::string_t& k) {
    Frame& f = stack_.back();
    auto& members = f.value->get_ref<json::object_t&>();
    const auto [it, inserted] = members.emplace(k, nullptr);
    if (!inserted) {
      Fail(Child(PathOf(stack_.size() - 1), k), "duplicate_key",
           "key " + Quote(k) + " appears more than once in the same object");
    }
    f.member = &it->second;
    f.key = &it->first;
    return true;
  }
  bool parse_error(std::size_t /*position*/, const std::string& /*token*/, const json::exception& e) {
    // 406: a number literal overflows a double (e.g. 1e999), i.e. it would be +-inf.
    if (e.id == 406) {
      Fail(NextPath(), "not_finite", std::string("number overflows a double: ") + e.what());
    }
    Fail("", "invalid_json", std::string("not valid JSON: ") + e.what());
  }

 private:
  struct Frame {
    json* value = nullptr;               // the open object or array
    json* member = nullptr;              // object: where the value of the current key goes
    const std::string* key = nullptr;    // object: the current key
    std::size_t index = 0;               // array: index of the next element
  };

  // Stores the next value where it belongs and returns where it is.
  json* Slot(json&& v) {
    if (stack_.size() > static_cast<std::size_t>(kMaxDepth)) {
      Fail(NextPath(), "invalid_json", "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
    }
    if (++values_ > kMaxMissionValues) {
      Fail("", "too_large",
           "more than " + std::to_string(kMaxMissionValues) +
               " JSON values; no valid mission has that many");
    }
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = stack_.back();
    if (f.value->is_array()) {
      auto& elements = f.value->get_ref<json::array_t&>();
      if (elements.size() >= static_cast<std::size_t>(kMaxWaypoints)) TooLong();
      elements.push_back(std::move(v));
      ++f.index;
      return &elements.back();
    }
    *f.member = std::move(v);
    return f.member;
  }
  bool Put(json&& v) {
    (void)Slot(std::move(v));
    return true;
  }
  bool Open(json::value_t type) {
    json* v = Slot(json(type));
    stack_.push_back(Frame{v});
    return true;
  }
  bool Close() {
    stack_.pop_back();
    return true;
  }

  // An array longer than the longest the format has (waypoints): the rule ParseMission would
  // give for the arrays it knows, "too_large" for any other.
  [[noreturn]] void TooLong() const {
    const std::string p = PathOf(stack_.size() - 1);
    const std::string more = "more than " + std::to_string(kMaxWaypoints) + " elements";
    if (p == "/formation/slots" || p == "/formation/follower_ids") {
      Fail(p, "too_many_agents", more + "; at most " + std::to_string(kMaxAgents) + " agents");
    }
    if (p == "/trajectory/waypoints") {
      Fail(p, "out_of_range", more + "; expected 2 to " + std::to_string(kMaxWaypoints) + " waypoints");
    }
    Fail(p, "too_large", "an array of " + more + "; no key of the format takes one");
  }

  // JSON pointer of the container stack_[level].
  std::string PathOf(std::size_t level) const {
    std::string p;
    for (std::size_t i = 0; i < level; ++i) {
      const Frame& f = stack_[i];
      p = f.value->is_array() ? Child(p, f.index - 1) : Child(p, *f.key);
    }
    return p;
  }
  // JSON pointer of the value about to be parsed.
  std::string NextPath() const {
    if (stack_.empty()) return "";
    const Frame& f = stack_.back();
    const std::string p = PathOf(stack_.size() - 1);
    if (f.value->is_array()) return Child(p, f.index);
    return f.key != nullptr ? Child(p, *f.key) : p;
  }

  json root_;
  std::vector<Frame> stack_;
  std::size_t values_ = 0;
};

}  // namespace

Mission ParseMissionText(std::string_view text) {
  if (text.size() > kMaxMissionTextBytes) {
    Fail("", "too_large",
         "the mission text has " + std::to_string(text.size()) + " bytes; allowed: at most " +
             std::to_string(kMaxMissionTextBytes));
  }
  TextParser parser;
  (void)json::sax_parse(text.begin(), text.end(), &parser);
  return ParseMission(parser.Take());
}

namespace {

json Vec3Json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

json ToJson(const Mission& m) {
  json j;
  j["version"] = m.version;
  j["name"] = m.name;
  j["description"] = m.description;
  j["duration_s"] = m.duration_s;
  j["steady_from_s"] = m.steady_from_s;
  j["leader"] = {{"id", m.leader_id}, {"start_m", Vec3Json(m.leader_start_m)}};

  const TrajectorySpec& t = m.trajectory;
  json tj;
  tj["type"] = NameOf(kTrajectoryTypes, t.type);
  for (std::string_view key : TrajectoryKeys(t.type)) {
    const std::string k(key);
    if (key == "center_m") tj[k] = Vec3Json(t.center_m);
    if (key == "radius_m") tj[k] = t.radius_m;
    if (key == "angular_rate_rad_s") tj[k] = t.angular_rate_rad_s;
    if (key == "climb_rate_m_s") tj[k] = t.climb_rate_m_s;
    if (key == "forward_rate_m_s") tj[k] = t.forward_rate_m_s;
    if (key == "start_m") tj[k] = Vec3Json(t.start_m);
    if (key == "velocity_m_s") tj[k] = Vec3Json(t.velocity_m_s);
    if (key == "waypoints") {
      tj[k] = json::array();
      for (const Waypoint& w : t.waypoints) {
        tj[k].push_back({{"t_s", w.t_s}, {"p_m", Vec3Json(w.p_m)}});
      }
    }
  }
  j["trajectory"] = tj;

  json slots = json::array();
  for (const SlotSpec& s : m.slots) {
    slots.push_back({{"id", s.id},
                     {"offset_m", json::array({s.offset_m.x(), s.offset_m.y()})},
                     {"dz_m", s.dz_m},
                     {"start_m", Vec3Json(m.FollowerStart(s))}});
  }
  const FormationGains& g = m.formation_gains;
  j["formation"] = {{"law", ToString(m.formation_law)},
                    {"gains",
                     {{"k_f_1_s", g.k_f_1_s},
                      {"L_m_s", g.L_m_s},
                      {"delta_f", g.delta_f},
                      {"leader_filter_tau_s", g.leader_filter_tau_s}}},
                    {"slots", slots}};
  j["controller"] = {{"type", NameOf(kControllerTypes, m.controller.type)},
                     {"switching", NameOf(kSwitchings, m.controller.switching)},
                     {"gains", NameOf(kGainSets, m.controller.gains)},
                     {"gain_scale", m.controller.gain_scale}};
  const WindParams& w = m.wind;
  j["wind"] = {
      {"model", NameOf(kWindModes, w.mode)},
      {"amplitude_m_s", w.amplitude_m_s},
      {"frequency_rad_s", w.frequency_rad_s},
      {"phase_rad", w.phase_rad},
      {"rho_cd_a_kg_m", w.rho_cd_a_kg_m},
      {"gusts",
       {{"stddev_m_s", w.gust_stddev_m_s}, {"tau_s", w.gust_tau_s}, {"seed", w.gust_seed}}}};
  j["uncertainty"] = {{"mass_fraction", m.uncertainty.mass_fraction},
                      {"inertia_fraction", m.uncertainty.inertia_fraction},
                      {"seed", m.uncertainty.seed}};
  j["on_leader_loss"] = ToString(m.on_leader_loss);
  return j;
}

namespace {

bool Same(const TrajectorySpec& a, const TrajectorySpec& b) {
  if (a.type != b.type || a.center_m != b.center_m || a.radius_m != b.radius_m ||
      a.angular_rate_rad_s != b.angular_rate_rad_s || a.climb_rate_m_s != b.climb_rate_m_s ||
      a.forward_rate_m_s != b.forward_rate_m_s || a.start_m != b.start_m ||
      a.velocity_m_s != b.velocity_m_s || a.waypoints.size() != b.waypoints.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.waypoints.size(); ++i) {
    if (a.waypoints[i].t_s != b.waypoints[i].t_s || a.waypoints[i].p_m != b.waypoints[i].p_m) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool operator==(const Mission& a, const Mission& b) {
  if (a.version != b.version || a.name != b.name || a.description != b.description ||
      a.duration_s != b.duration_s || a.steady_from_s != b.steady_from_s ||
      a.leader_id != b.leader_id || a.leader_start_m != b.leader_start_m ||
      !Same(a.trajectory, b.trajectory) || a.slots.size() != b.slots.size() ||
      a.formation_law != b.formation_law || a.on_leader_loss != b.on_leader_loss) {
    return false;
  }
  for (std::size_t i = 0; i < a.slots.size(); ++i) {
    const SlotSpec& x = a.slots[i];
    const SlotSpec& y = b.slots[i];
    if (x.id != y.id || x.offset_m != y.offset_m || x.dz_m != y.dz_m ||
        a.FollowerStart(x) != b.FollowerStart(y)) {
      return false;
    }
  }
  const FormationGains& fa = a.formation_gains;
  const FormationGains& fb = b.formation_gains;
  const ControllerConfig& ca = a.controller;
  const ControllerConfig& cb = b.controller;
  const WindParams& wa = a.wind;
  const WindParams& wb = b.wind;
  const UncertaintySpec& ua = a.uncertainty;
  const UncertaintySpec& ub = b.uncertainty;
  return fa.k_f_1_s == fb.k_f_1_s && fa.L_m_s == fb.L_m_s && fa.delta_f == fb.delta_f &&
         fa.leader_filter_tau_s == fb.leader_filter_tau_s && ca.type == cb.type &&
         ca.switching == cb.switching && ca.gains == cb.gains && ca.gain_scale == cb.gain_scale &&
         wa.mode == wb.mode && wa.amplitude_m_s == wb.amplitude_m_s &&
         wa.frequency_rad_s == wb.frequency_rad_s && wa.phase_rad == wb.phase_rad &&
         wa.rho_cd_a_kg_m == wb.rho_cd_a_kg_m && wa.gust_stddev_m_s == wb.gust_stddev_m_s &&
         wa.gust_tau_s == wb.gust_tau_s && wa.gust_seed == wb.gust_seed &&
         ua.mass_fraction == ub.mass_fraction && ua.inertia_fraction == ub.inertia_fraction &&
         ua.seed == ub.seed;
}

}  // namespace swarm::core
