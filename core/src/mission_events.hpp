// Private to core/src: the mission's "safety" and "events" sections (mission_events.cpp), used
// by ParseMission (mission_parse.cpp).
#pragma once

#include "mission_json_reader.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core::mission_detail {

inline constexpr int kMaxEvents = 1000;

// "safety": {"min_separation_m"}; before the geometry checks, which use it.
void ParseSafety(const Obj& top, Mission& m);

// "events": timed formation changes, assigned and checked for conflicts (MATH.md §7
// "Formation changes"); after the formation and the geometry checks.
void ParseEvents(const Obj& top, Mission& m);

}  // namespace swarm::core::mission_detail
