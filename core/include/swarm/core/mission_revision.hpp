// Mission revisions (ARCHITECTURE.md "Missions change in flight"): a formation change requested
// while a mission flies becomes the next revision of the mission, its effective document with
// one more timed event, validated by the mission parser itself. No I/O.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "swarm/core/mission.hpp"

namespace swarm::core {

/// The change request conflicts with the mission's state now (not with its own content): the
/// mission time is past the requested change, or a previous change is still in transition.
/// path and rule as MissionError ("/at_s", "transition_in_progress", "mission_ending").
class RevisionConflict : public MissionError {
 public:
  using MissionError::MissionError;
};

/// The next revision of `running` for a formation change request body (docs/api.md
/// "POST /api/v1/missions/{id}/formation"): {"formation": {...}, "transition_s", "assign",
/// "at_s"}, at_s defaulting to now_s + 1 s (rounded up to the millisecond). The result is
/// `running` with the event appended, parsed by ParseMission, so the event is assigned and
/// checked exactly as a mission's own ("transition_conflict" etc.). Throws MissionError with a
/// path relative to the request body ("/formation/slots/1/id"; "" for the request as a whole),
/// RevisionConflict if at_s is not later than now_s, before the previous transition ends, or
/// not before the end of the mission.
Mission ReviseFormation(const Mission& running, const nlohmann::json& request, double now_s);

/// True if `next` is `current` with events appended (every other field and every event of
/// `current` unchanged): what an agent accepts as a revision of the mission it flies.
bool IsRevisionOf(const Mission& next, const Mission& current);

}  // namespace swarm::core
