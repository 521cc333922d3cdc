// Mission format version 1: parsing, validation, presets, effective JSON. docs/missions.md
// documents every key; docs/mission.schema.json is the schema (kept in sync by a test through
// MissionKeys). Bad input throws MissionError naming the JSON path (docs/STYLE.md 6, 8).
// This file: ParseMission, the top level (version, name, description, times, leader,
// controller, wind, uncertainty); the larger sections are in mission_sections.cpp.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mission_events.hpp"
#include "mission_format.hpp"
#include "mission_json_reader.hpp"
#include "mission_sections.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/utf8.hpp"

namespace swarm::core {

using namespace mission_detail;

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
           "expected 1 to " + std::to_string(kMaxNameBytes) + " characters, found " + std::to_string(name.size()));
    }
    const bool ok = std::all_of(name.begin(), name.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
             c == '.';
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
           "expected at most " + std::to_string(kMaxDescriptionBytes) + " bytes, found " + std::to_string(d.size()));
    }
    if (!IsUtf8(d)) Fail("/description", "invalid_characters", "expected valid UTF-8 text");
    m.description = d;
  }
  m.duration_s =
      ReadNumber(top.Require("duration_s", "mission length in s"), "/duration_s", {0.0, kMaxDuration_s, true, false});
  m.steady_from_s = m.duration_s / 2.0;
  top.Number("steady_from_s", m.steady_from_s, {0.0, m.duration_s, false, true});

  if (const json* l = top.Get("leader")) {
    const Obj lo(*l, "/leader", kLeaderKeys, "the leader");
    if (const json* id = lo.Get("id")) m.leader_id = ReadId(*id, "/leader/id");
    lo.Vector3("start_m", m.leader_start_m);
  }

  m.trajectory = ParseTrajectory(top.Require("trajectory", "the leader's path"), "/trajectory", m.duration_s);

  std::vector<std::string> slot_paths;
  if (const json* f = top.Get("formation")) {
    FormationResult fr = ParseFormation(*f, "/formation", m.leader_id, m);
    m.slots = std::move(fr.slots);
    slot_paths = std::move(fr.slot_paths);
  }

  if (const json* c = top.Get("controller")) {
    const Obj co(*c, "/controller", kControllerKeys, "the controller");
    co.Enum("type", m.controller.type, kControllerTypeNames);
    co.Enum("switching", m.controller.switching, kSwitchingNames);
    co.Enum("gains", m.controller.gains, kGainSetNames);
    co.Number("gain_scale", m.controller.gain_scale, {0.0, 10.0, true, false});
  }
  if (const json* w = top.Get("wind")) {
    const Obj wo(*w, "/wind", kWindKeys, "the wind");
    WindParams& wp = m.wind;
    wo.Enum("model", wp.mode, kWindModeNames);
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
  top.Enum("on_leader_loss", m.on_leader_loss, kLeaderLossPolicyNames);

  ParseSafety(top, m);
  CheckGeometry(m, slot_paths);
  ParseEvents(top, m);
  return m;
}

}  // namespace swarm::core
