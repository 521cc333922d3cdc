// The layouts of the formation presets that scale to hundreds of followers (MATH.md §7
// "Presets for large formations"; docs/missions.md "Presets"): `grid` and `rings`. Offsets
// are [x, y] in the formation frame (x forward, y left), in m, follower 1 first.
#pragma once

#include <vector>

#include "swarm/core/types.hpp"

namespace swarm::core {

/// Default column count of a grid of n followers: ceil(sqrt(n)) (1 for n <= 1).
[[nodiscard]] int GridDefaultColumns(int n);

/// `grid`: n followers in rows of `columns` behind the leader. Follower k (1-based, i = k - 1)
/// sits in row r = i / columns + 1 at x = -r * spacing_m and, within its row of m followers
/// (m = columns except in a partial last row), in column j = i % columns at
/// y = ((m - 1) / 2 - j) * spacing_m: every row centred on the leader's track, ranked left to right.
[[nodiscard]] std::vector<Vec2> GridOffsets(int n, double spacing_m, int columns);

/// Followers ring k (1-based) of `rings` holds: floor(2 pi k), the most that keeps the chord
/// 2 k s sin(pi / m) between neighbours >= s (6, 12, 18, 25, 31, ...).
[[nodiscard]] int RingCapacity(int k);

/// `rings`: n followers on concentric circles of radius k * spacing_m, k = 1, 2, ..., filled
/// inner first, RingCapacity(k) on ring k; on a ring of m followers (m < capacity only on the
/// last ring) follower j = 0 .. m - 1 sits at angle 2 pi j / m (the first straight ahead,
/// counter-clockwise).
[[nodiscard]] std::vector<Vec2> RingsOffsets(int n, double spacing_m);

}  // namespace swarm::core
