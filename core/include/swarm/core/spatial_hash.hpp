// The first pair of points closer than a distance, found in about linear time with a
// spatial hash (the mission's slot and start-point checks, docs/missions.md "Geometry checks").
#pragma once

#include <cstddef>
#include <optional>
#include <span>

#include "swarm/core/types.hpp"

namespace swarm::core {

/// Points i and k < i closer than the limit.
struct TooClose {
  std::size_t i = 0;
  std::size_t k = 0;
  double distance_m = 0.0;
};

/// The pair a double loop `for i: for k < i: if |p_i - p_k| < min_distance_m` meets first:
/// the smallest such i, and for it the smallest k. min_distance_m > 0. Cells of (slightly
/// more than) min_distance_m, so each point is compared only with the earlier points of its
/// 27 neighbouring cells; until a pair is found a cell holds at most a few points, so the
/// work is O(n) expected. `pairs_tested`, if given, receives the number of distances
/// evaluated (for tests of that bound).
[[nodiscard]] std::optional<TooClose> FirstTooClose(std::span<const Vec3> points, double min_distance_m,
                                                    std::size_t* pairs_tested = nullptr);

}  // namespace swarm::core
