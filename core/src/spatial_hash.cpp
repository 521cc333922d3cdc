// FirstTooClose (spatial_hash.hpp): a spatial hash over cells of the minimum distance.
#include "swarm/core/spatial_hash.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "cell_table.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

using cells::CellTable;
using cells::Key;
using cells::kNone;

std::optional<TooClose> FirstTooClose(std::span<const Vec3> points, double min_distance_m, std::size_t* pairs_tested) {
  // A cell a little larger than the distance: two points closer than min_distance_m differ by
  // less than one cell on every axis even after the rounding of p / cell, so they always lie
  // in neighbouring cells.
  const double cell = min_distance_m * (1.0 + 1e-9);
  const auto index = [cell](double v) { return cells::Index(v, cell); };
  CellTable table(points.size());
  std::vector<std::size_t> next(points.size(), kNone);  // the point put in the same cell before
  std::size_t tested = 0;
  std::optional<TooClose> found;
  for (std::size_t i = 0; i < points.size() && !found; ++i) {
    const std::int64_t cx = index(points[i].x());
    const std::int64_t cy = index(points[i].y());
    const std::int64_t cz = index(points[i].z());
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          for (std::size_t k = table.Last(Key(cx + dx, cy + dy, cz + dz)); k != kNone; k = next[k]) {
            ++tested;
            const double d = (points[i] - points[k]).norm();
            if (d < min_distance_m && (!found || k < found->k)) found = TooClose{i, k, d};
          }
        }
      }
    }
    next[i] = table.Put(Key(cx, cy, cz), i);
  }
  if (pairs_tested != nullptr) *pairs_tested = tested;
  return found;
}

}  // namespace swarm::core
