// Agent id lists on the command line: "0,5,10-19" (swarm_agent --ids, docs/agents.md "Agent hosts").
#pragma once

#include <string>
#include <vector>

namespace swarm::agent {

/// Parses a comma-separated list of ids and inclusive ranges ("0,5,10-19") into ascending,
/// unique ids in [0, 65535]. Throws std::invalid_argument naming the bad part: an empty item,
/// a non-number, an id out of range, a range whose end is below its start, an id given twice,
/// or more than `max_ids` ids.
std::vector<int> ParseIdList(const std::string& text, std::size_t max_ids);

/// The shortest text ParseIdList reads back as `ids` (ascending, unique): "0-49", "0,5,10-19".
std::string IdListText(const std::vector<int>& ids);

}  // namespace swarm::agent
